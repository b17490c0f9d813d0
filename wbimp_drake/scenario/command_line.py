"""The scenario that a command's arguments name: a file or ``--model``, then ``--set``,
the grid options and ``--stiffness`` (``wbimp polemap``, ``margins``, ``tune``)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_positive

if TYPE_CHECKING:  # the parser is built without pydrake, which the scenario modules load
    from wbimp_drake.scenario.schema import Scenario


def add_map_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments ``map_scenario`` reads: the scenario or ``--model``, the TCP
    stiffness, the admittance grid and ``--set``."""
    parser.add_argument("scenario", nargs="?", help="scenario YAML (defaults: the --model preset)")
    parser.add_argument("--model", help="built-in preset: linear3dof (default) or justin")
    parser.add_argument("--stiffness", help="translational TCP stiffness K (N/m)")
    parser.add_argument("--m-adm", help="admittance mass grid LO:HI:N (kg)")
    parser.add_argument("--d-adm", help="admittance damping grid LO:HI:N (kg/s)")
    parser.add_argument("--log", action="store_true", help="geometric instead of even grid spacing")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field, e.g. --set platform.kind=lag")


def map_scenario(args: argparse.Namespace) -> Scenario:
    """The whole-body scenario a map command maps, validated.

    Reads ``args.scenario`` (or the built-in ``args.model``), then applies
    ``args.set``, ``--m-adm``/``--d-adm`` (with ``--log``), ``--sampled`` /
    ``--computation-delay`` where the command has them, and ``--stiffness``.
    """
    from wbimp_drake.scenario.loading import load_scenario, preset
    from wbimp_drake.scenario.overrides import apply_overrides
    from wbimp_drake.scenario.schema import parse_grid

    if args.scenario is None:
        scenario = preset(args.model or "linear3dof")
    else:
        _refuse_model_beside_extends(args)
        scenario = load_scenario(args.scenario, defaults=preset(args.model) if args.model else None)
    if scenario.study != "whole_body":
        raise ConfigError(f"study: {scenario.study!r} in {args.scenario!r} has no pole map "
                          "(wbimp polemap maps a whole_body scenario)")
    scenario = apply_overrides(scenario, args.set)
    if args.m_adm is not None:
        scenario.polemap.m_adm = parse_grid(args.m_adm, "--m-adm", log=args.log)
    if args.d_adm is not None:
        scenario.polemap.d_adm = parse_grid(args.d_adm, "--d-adm", log=args.log)
    if getattr(args, "sampled", False) or getattr(args, "computation_delay", False):
        scenario.polemap.sampled = True
        scenario.polemap.computation_delay = bool(args.computation_delay)
    if args.log:
        scenario.polemap.m_adm.log = scenario.polemap.d_adm.log = True
    if args.stiffness is not None:
        scenario.impedance.stiffness = _stiffness_with_translation(scenario.impedance, args.stiffness)
    return scenario.validate()


def _refuse_model_beside_extends(args):
    """--model would silently replace the chain a scenario file's ``extends:`` names:
    refuse that, as wbimp sweep refuses a model beside a scenario."""
    from wbimp_drake.scenario.loading import read_yaml_mapping

    data = read_yaml_mapping(args.scenario) if args.model else {}
    if data.get("extends"):
        raise ConfigError(f"--model {args.model!r} and extends: {data['extends']!r} of "
                          f"{args.scenario!r} exclude each other (the file's chain names its "
                          "base); drop --model")


def _stiffness_with_translation(impedance, text):
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--stiffness must be a number, got {text!r}") from None
    value = require_positive(value, "--stiffness")
    n_t = len(impedance.translation_axes)
    return [value] * n_t + list(impedance.stiffness[n_t:])


def map_title(scenario: Scenario) -> str:
    """What a map shows: the scenario, its TCP stiffness and its platform model."""
    stiffness = ", ".join(f"{k:g}" for k in scenario.impedance.stiffness)
    return f"{scenario.description}: K = [{stiffness}], {scenario.platform.describe()}"
