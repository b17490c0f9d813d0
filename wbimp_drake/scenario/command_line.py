"""The scenario that a command's arguments name: a file or ``--model``, then ``--set``,
the grid options and ``--stiffness`` (``wbimp polemap``, ``margins``, ``tune``), as
scenario/map_arguments.py declares them."""

from __future__ import annotations

import argparse

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_positive
from wbimp_drake.scenario.loading import load_scenario, preset, read_yaml_mapping
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario, parse_grid


def map_scenario(args: argparse.Namespace) -> Scenario:
    """The whole-body scenario a map command maps, validated.

    Reads ``args.scenario`` (or the built-in ``args.model``), then applies
    ``args.set``, ``--m-adm``/``--d-adm`` (with ``--log``), ``--sampled`` /
    ``--computation-delay`` where the command has them, and ``--stiffness``.
    """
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
