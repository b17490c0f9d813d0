"""wbimp-drake: whole-body impedance control of wheeled mobile manipulators in Drake.

Implements Dietrich et al., "Whole-body impedance control of wheeled mobile
manipulators: stability analysis and experiments on the humanoid robot Rollin'
Justin", Autonomous Robots (2016), as Drake systems wired into one Diagram.

The public API, for users who build their own Diagrams (see the README's example):

- systems: ``AdmittanceSystem``, ``WholeBodyImpedanceController``, ``IdealPlatform``,
  ``LagPlatform``;
- the robot: ``RobotConfig``, ``RobotPlants`` (a controller's own plant), ``add_robot``;
- scenarios: ``Scenario``, ``load_scenario``, ``preset``, ``apply_overrides``;
- builders: ``add_closed_loop``, ``build_closed_loop``;
- analysis: ``closed_loop_poles``, ``compute_polemap``;
- simulation: ``simulate``, ``run_scenario``.

Names are imported on first use, so ``import wbimp_drake`` does not load pydrake.
"""

import importlib

__version__ = "0.1.0"

# Public name -> the module that defines it.
_PUBLIC = {
    "AdmittanceSystem": "wbimp_drake.control.admittance",
    "AdmittanceConfig": "wbimp_drake.control.admittance",
    "WholeBodyImpedanceController": "wbimp_drake.control.impedance",
    "ImpedanceConfig": "wbimp_drake.control.impedance_config",
    "IdealPlatform": "wbimp_drake.platforms.ideal",
    "LagPlatform": "wbimp_drake.platforms.lag",
    "RobotConfig": "wbimp_drake.robot.model",
    "RobotPlants": "wbimp_drake.robot.model",
    "add_robot": "wbimp_drake.robot.model",
    "Scenario": "wbimp_drake.scenario.schema",
    "load_scenario": "wbimp_drake.scenario.loading",
    "preset": "wbimp_drake.scenario.loading",
    "apply_overrides": "wbimp_drake.scenario.overrides",
    "add_closed_loop": "wbimp_drake.loop.closed_loop",
    "build_closed_loop": "wbimp_drake.loop.closed_loop",
    "closed_loop_poles": "wbimp_drake.analysis.stability",
    "compute_polemap": "wbimp_drake.analysis.polemap",
    "simulate": "wbimp_drake.loop.simulation",
    "run_scenario": "wbimp_drake.studies.whole_body_run",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name):
    if name not in _PUBLIC:
        raise AttributeError(f"module 'wbimp_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(_PUBLIC[name]), name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))
