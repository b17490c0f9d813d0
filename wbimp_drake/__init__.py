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

__version__ = "0.1.0"

__all__ = [
    "AdmittanceConfig", "AdmittanceSystem", "IdealPlatform", "ImpedanceConfig", "LagPlatform",
    "RobotConfig", "RobotPlants", "Scenario", "WholeBodyImpedanceController", "add_closed_loop",
    "add_robot", "apply_overrides", "build_closed_loop", "closed_loop_poles", "compute_polemap",
    "load_scenario", "preset", "run_scenario", "simulate",
]


def _public_names():
    """Imports every public name (on the first use of one: pydrake loads here)."""
    from wbimp_drake.analysis.polemap import compute_polemap
    from wbimp_drake.analysis.stability import closed_loop_poles
    from wbimp_drake.control.admittance import AdmittanceConfig, AdmittanceSystem
    from wbimp_drake.control.impedance import WholeBodyImpedanceController
    from wbimp_drake.control.impedance_config import ImpedanceConfig
    from wbimp_drake.loop.closed_loop import add_closed_loop, build_closed_loop
    from wbimp_drake.loop.simulation import simulate
    from wbimp_drake.platforms.ideal import IdealPlatform
    from wbimp_drake.platforms.lag import LagPlatform
    from wbimp_drake.robot.config import RobotConfig
    from wbimp_drake.robot.model import RobotPlants, add_robot
    from wbimp_drake.scenario.loading import load_scenario, preset
    from wbimp_drake.scenario.overrides import apply_overrides
    from wbimp_drake.scenario.schema import Scenario
    from wbimp_drake.studies.whole_body_run import run_scenario

    return {
        "AdmittanceConfig": AdmittanceConfig,
        "AdmittanceSystem": AdmittanceSystem,
        "IdealPlatform": IdealPlatform,
        "ImpedanceConfig": ImpedanceConfig,
        "LagPlatform": LagPlatform,
        "RobotConfig": RobotConfig,
        "RobotPlants": RobotPlants,
        "Scenario": Scenario,
        "WholeBodyImpedanceController": WholeBodyImpedanceController,
        "add_closed_loop": add_closed_loop,
        "add_robot": add_robot,
        "apply_overrides": apply_overrides,
        "build_closed_loop": build_closed_loop,
        "closed_loop_poles": closed_loop_poles,
        "compute_polemap": compute_polemap,
        "load_scenario": load_scenario,
        "preset": preset,
        "run_scenario": run_scenario,
        "simulate": simulate,
    }


def __getattr__(name):
    if name not in __all__:
        raise AttributeError(f"module 'wbimp_drake' has no attribute {name!r}")
    globals().update(_public_names())  # once imported, plain attributes
    return globals()[name]


def __dir__():
    return sorted(set(globals()) | set(__all__))
