"""Mutation tests: a broken controller must make named claims of the reproduction fail.

Each mutation changes the law the closed loop runs (the pure function of
control/impedance_numerics.py that adds the compensation, or the damping design by its
parameter); the claims are checked on linearizations only, so the file stays short:
Fig. 4's map of the 3-DOF robot on a 5 x 5 grid, and the exact verdicts of Table 3's
and E3's admittances on Justin. The unmutated law is the control: every one holds.

Which claims fail, and why:

- compensation at half strength: half of M_qr rdd stays uncompensated, and the
  3-DOF robot's small admittances are unstable again: fig4_compensated_grid_stable.
- the sign of the M_qr term flipped: the coupling is doubled instead of removed:
  fig4_compensated_grid_stable, e3_admittance_stable_with_compensation.
- constant damping (D_qq = diag(joint_damping)) instead of the double diagonalization:
  E3's admittance is stable without compensation (-0.22 1/s):
  e3_admittance_unstable_without_compensation.
"""

import pytest

from small_manifest import manifest_with
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.control import impedance_numerics
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.reproduce import claims
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file, sweep_variants
from wbimp_drake.studies.reproduce.maps import admittance_verdicts

ORIGINAL = impedance_numerics.UPPER_BODY_TORQUE


class MutatedUpperBodyTorque:
    """UPPER_BODY_TORQUE with the compensation scaled and/or the sign of M_qr flipped
    (the Python path, for floats and AutoDiffXd)."""

    def __init__(self, weight_scale=1.0, flip_coupling=False):
        self.weight_scale, self.flip_coupling = weight_scale, flip_coupling

    def __call__(self, compiled):
        def upper_body_torque(terms, rdd, weight, setup):
            if self.flip_coupling:
                M, nr = terms.M.copy(), setup.nr
                M[nr:, :nr] = -M[nr:, :nr]
                terms = terms._replace(M=M)
            return ORIGINAL.python(terms, rdd, self.weight_scale * weight, setup)

        return upper_body_torque


MUTATIONS = {
    "none": (None, [], set()),
    "half_compensation": (MutatedUpperBodyTorque(weight_scale=0.5), [], {"fig4_compensated_grid_stable"}),
    "flipped_M_qr": (MutatedUpperBodyTorque(flip_coupling=True), [],
                     {"fig4_compensated_grid_stable", "e3_admittance_stable_with_compensation"}),
    "constant_damping": (None, ["impedance.damping=constant"],
                         {"e3_admittance_unstable_without_compensation"}),
}


def _claims(overrides):
    small = manifest_with(quick=True, quick_grid_points=5)
    _, fig4 = sweep_variants(MANIFEST.fig4.sweep, ("K_1",))[0]
    polemap = compute_polemap(small.sized(apply_overrides(fig4, overrides)))
    found = [claim(polemap) for claim in MANIFEST.fig4.claims]
    justin = apply_overrides(scenario_file("justin.yaml"), overrides)
    verdicts = claims.JustinMap(None, admittance_verdicts(justin, MANIFEST.admittance_configs()))
    found += [claims.table3_stable_without_compensation(verdicts),
              claims.e3_admittance_stable_with_compensation(verdicts),
              claims.e3_admittance_unstable_without_compensation(verdicts)]
    return found


@pytest.mark.parametrize("mutation", list(MUTATIONS))
def test_a_mutated_controller_fails_the_named_claims(monkeypatch, mutation):
    kernel, overrides, failing = MUTATIONS[mutation]
    if kernel is not None:
        monkeypatch.setattr(impedance_numerics, "UPPER_BODY_TORQUE", kernel)
    found = _claims(overrides)
    assert len(found) == 5
    assert {claim.name for claim in found if not claim.holds} == failing, [
        (claim.name, claim.ours) for claim in found
    ]
