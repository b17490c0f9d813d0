"""The TCP modes' damping ratios of each impedance.damping_design on Justin at Table 3.

    .venv/bin/python scripts/damping_designs.py [--d-adm 0]

Prints, per design, the zeta of every TCP mode (analysis/modes.py, by kinetic-energy
share; least damped first) at Table 3's admittance with compensation, and the largest
real part of the remaining poles: the numbers of docs/architecture.md, section 7.
"""

import argparse

from wbimp_drake.analysis.modes import tcp_modes
from wbimp_drake.control.damping import DAMPING_DESIGNS
from wbimp_drake.studies.reproduce.damping_design import designed, table3_modes
from wbimp_drake.studies.reproduce.shipped import scenario_file


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--d-adm", type=float, default=None,
                        help="D_adm of the first base axis (Table 3's ratios kept); Table 3's if unset")
    args = parser.parse_args()
    base = scenario_file("justin.yaml")
    if args.d_adm is not None:
        scale = args.d_adm / base.admittance.damping[0]
        base.admittance.damping = [scale * d for d in base.admittance.damping]
    for design in DAMPING_DESIGNS:
        modes = table3_modes(designed(base, design))
        zetas = sorted(mode.zeta for mode in tcp_modes(modes))
        largest = max(mode.pole.real for mode in modes)
        print(f"{design:>10}: TCP modes' zeta {', '.join(f'{z:.2f}' for z in zetas)}; "
              f"max Re {largest:.2f} 1/s")


if __name__ == "__main__":
    main()
