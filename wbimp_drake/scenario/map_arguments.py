"""The arguments that name a map command's scenario (``wbimp polemap``, ``margins``,
``tune``), which scenario/command_line.py reads into it. Without pydrake: the parser
is built before any command loads it."""

import argparse


def add_map_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments ``command_line.map_scenario`` reads: the scenario or ``--model``,
    the TCP stiffness, the admittance grid and ``--set``."""
    parser.add_argument("scenario", nargs="?", help="scenario YAML (defaults: the --model preset)")
    parser.add_argument("--model", help="built-in preset: linear3dof (default) or justin")
    parser.add_argument("--stiffness", help="translational TCP stiffness K (N/m)")
    parser.add_argument("--m-adm", help="admittance mass grid LO:HI:N (kg)")
    parser.add_argument("--d-adm", help="admittance damping grid LO:HI:N (kg/s)")
    parser.add_argument("--log", action="store_true", help="geometric instead of even grid spacing")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field, e.g. --set platform.kind=lag")
