"""Scenario schemas: a whole-body study (``Scenario``) and a platform study
(``PlatformScenario``), dataclasses validated at load time (scenario/loading.py).

A whole-body scenario describes the robot, the admittance (3), the impedance
(11)-(17), the platform model and the pole-map grid. Every field has a default; the
defaults are the 3-DOF linear robot of Sect. 3.5 (Fig. 4).
"""

import dataclasses

import numpy as np

from pydrake.systems.analysis import SimulatorConfig

from wbimp_drake.control.admittance import AdmittanceConfig
from wbimp_drake.platforms.base_trajectories import KINDS as BASE_TRAJECTORY_KINDS
from wbimp_drake.platforms.base_trajectories import BaseTrajectoryConfig
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.impedance_config import ImpedanceConfig
from wbimp_drake.platforms.registry import PlatformConfig
from wbimp_drake.control.operator_hand import OperatorHandConfig
from wbimp_drake.control.momentum_observer import BasePushConfig, MomentumObserverConfig
from wbimp_drake.control.tcp_commands import PushConfig, TcpMotionConfig
from wbimp_drake.environment.config import EnvironmentConfig
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.scenario.simulation_config import SimulationConfig, same_fields, validate_simulator
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.common.validation import require_count, require_positive

# Admittance grid values beyond these make the loop's matrices (1/m_adm, d_adm/m_adm)
# overflow double precision in Linearize: no map is possible there.
GRID_RANGE = (1e-150, 1e150)
# polemap.marginal_tolerance above this (1/s, a time constant of 1000 s) would call
# plainly unstable loops marginal or stable.
MAX_MARGINAL_TOLERANCE = 1e-3

# "whole_body": robot, admittance and platform together; "platform": the type (1,2)
# base alone, following base_trajectory (wbimp_drake.studies.platform_run).
STUDIES = ("whole_body", "platform")


@dataclasses.dataclass
class GridConfig:
    """Values lo..hi in n steps, evenly spaced or (log) geometrically."""

    lo: float = 0.05
    hi: float = 5.0
    n: int = 41
    log: bool = False

    def validate(self, field: str) -> None:
        lo = require_positive(self.lo, f"{field}.lo")
        hi = require_positive(self.hi, f"{field}.hi")
        if hi < lo:
            raise ConfigError(f"{field}: hi must be >= lo, got lo={self.lo} hi={self.hi}")
        for name, value in (("lo", lo), ("hi", hi)):
            if not GRID_RANGE[0] <= value <= GRID_RANGE[1]:
                raise ConfigError(
                    f"{field}.{name} must be between {GRID_RANGE[0]:g} and {GRID_RANGE[1]:g} "
                    f"(beyond, the loop's matrices overflow double precision), got {value:g}")
        require_count(self.n, f"{field}.n")
        if self.n == 1 and hi != lo:
            raise ConfigError(f"{field}: n = 1 takes one value, but lo={self.lo} and "
                              f"hi={self.hi} differ (set hi = lo, or n >= 2)")

    def values(self) -> np.ndarray:
        if self.log:
            return np.geomspace(self.lo, self.hi, self.n)
        return np.linspace(self.lo, self.hi, self.n)


def parse_grid(text: str, field: str, log: bool = False) -> GridConfig:
    """Parses ``LO:HI:N`` (as on the command line) into a GridConfig."""
    parts = str(text).split(":")
    if len(parts) != 3:
        raise ConfigError(f"{field} must be LO:HI:N, got {text!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ConfigError(f"{field} must be LO:HI:N with numbers, got {text!r}") from None
    grid = GridConfig(lo=lo, hi=hi, n=n, log=log)
    grid.validate(field)
    return grid


@dataclasses.dataclass
class PoleMapConfig:
    """The (m_adm, d_adm) grid of a stability map (Fig. 4).

    For a base with several axes, the grid values are those of the first axis and
    the other axes keep the scenario's ratios to it.

    ``sampled``: the map also gives the verdict of the controller sampled at
    simulation.control_period through a zero-order hold (analysis/sampled.py),
    with ``computation_delay`` its output applied one period late.
    """

    m_adm: GridConfig = dataclasses.field(default_factory=GridConfig)
    d_adm: GridConfig = dataclasses.field(default_factory=GridConfig)
    marginal_tolerance: float = 1e-8
    sampled: bool = False
    computation_delay: bool = False

    def validate(self) -> None:
        self.m_adm.validate("polemap.m_adm")
        self.d_adm.validate("polemap.d_adm")
        tolerance = require_positive(self.marginal_tolerance, "polemap.marginal_tolerance")
        if tolerance > MAX_MARGINAL_TOLERANCE:
            raise ConfigError(
                f"polemap.marginal_tolerance must be at most {MAX_MARGINAL_TOLERANCE:g} 1/s (a "
                f"larger one calls unstable loops marginal), got {self.marginal_tolerance:g}")


@dataclasses.dataclass
class Scenario:
    """One study: robot, controller gains, platform model and analysis settings.

    Every field has a default (the 3-DOF robot of Fig. 3); a YAML file sets any of
    them (``load_scenario``), ``--set`` overrides them (``apply_overrides``).

    Attributes
    ----------
    description : str
        What the study is (free text, the figures' titles).
    extends : str
        A built-in scenario's name or a scenario file this one's fields override;
        empty once resolved.
    study : str
        ``"whole_body"`` (a file with ``study: platform`` is a PlatformScenario).
    robot, admittance, impedance, platform : RobotConfig, AdmittanceConfig, ImpedanceConfig, PlatformConfig
        The robot, the admittance (3), the impedance (11)-(17), the platform model.
    polemap : PoleMapConfig
        The (m_adm, d_adm) grid of a stability map.
    simulation : SimulationConfig
        Duration, control period, integrator of a run.
    tcp_motion, push, operator_hand : TcpMotionConfig, PushConfig, OperatorHandConfig
        What moves or pushes the TCP in a run.
    base_push, momentum_observer : BasePushConfig, MomentumObserverConfig
        A push on the base, and the observer that estimates it for the admittance.
    environment : EnvironmentConfig
        A surface the TCP presses on; absent, free space.

    Examples
    --------
    >>> from wbimp_drake import Scenario
    >>> scenario = Scenario()
    >>> scenario.platform.kind, scenario.polemap.m_adm.n
    ('ideal', 41)
    >>> scenario.polemap.m_adm.lo = -1.0
    >>> scenario.validate()
    Traceback (most recent call last):
    ...
    wbimp_drake.common.errors.ConfigError: polemap.m_adm.lo must be a finite number > 0, got -1.0
    """

    description: str = "3-DOF linear robot of Sect. 3.5 (Fig. 3, Table 1)"
    # A built-in scenario's name or a scenario file that this file's fields override
    # (scenario/extends.py).
    extends: str = ""
    study: str = "whole_body"  # one of STUDIES
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    admittance: AdmittanceConfig = dataclasses.field(default_factory=AdmittanceConfig)
    impedance: ImpedanceConfig = dataclasses.field(default_factory=ImpedanceConfig)
    platform: PlatformConfig = dataclasses.field(default_factory=PlatformConfig)
    polemap: PoleMapConfig = dataclasses.field(default_factory=PoleMapConfig)
    simulation: SimulationConfig = dataclasses.field(default_factory=SimulationConfig)
    tcp_motion: TcpMotionConfig = dataclasses.field(default_factory=TcpMotionConfig)
    push: PushConfig = dataclasses.field(default_factory=PushConfig)
    operator_hand: OperatorHandConfig = dataclasses.field(default_factory=OperatorHandConfig)
    # A push on the base body, and the momentum observer whose estimate of tau_r^ext
    # the admittance receives (control/momentum_observer.py).
    base_push: BasePushConfig = dataclasses.field(default_factory=BasePushConfig)
    momentum_observer: MomentumObserverConfig = dataclasses.field(
        default_factory=MomentumObserverConfig)
    environment: EnvironmentConfig = dataclasses.field(default_factory=EnvironmentConfig)

    def validate(self) -> "Scenario":
        """Checks what can be checked without the robot model (the builder does the rest)."""
        self.admittance.validate(num_axes=None)
        self.impedance.validate(num_upper=None)
        self.platform.validate()
        self.polemap.validate()
        self.simulation.validate()
        self.tcp_motion.validate()
        self.push.validate()
        self.operator_hand.validate()
        if self.push.is_active() and self.operator_hand.is_active():
            raise ConfigError(
                f"operator_hand.stiffness is {self.operator_hand.stiffness} while push.force acts: "
                "a scenario has a push or an operator's hand at the TCP, not both"
            )
        self.base_push.validate()
        self.momentum_observer.validate()
        if self.base_push.is_active() and (self.push.is_active() or self.operator_hand.is_active()):
            raise ConfigError(
                f"base_push.force is {list(self.base_push.force)} while the TCP is pushed: "
                "a scenario pushes the base or the TCP, not both")
        self.environment.validate(
            pushed=self.push.is_active() or self.operator_hand.is_active() or self.base_push.is_active(),
            observed=self.momentum_observer.is_active())
        if self.environment.wipes() and self.tcp_motion.is_active():
            raise ConfigError(
                f"tcp_motion.displacement is {list(self.tcp_motion.displacement)} while "
                "environment.wiping plans the TCP's motion: a scenario wipes or moves the TCP, not both")
        if self.study not in STUDIES:
            raise ConfigError(f"study must be one of {', '.join(STUDIES)}, got {self.study!r}")
        if self.study != "whole_body":
            raise ConfigError(
                f"study {self.study!r} is set in the scenario file, not changed with --set"
            )
        return self


@dataclasses.dataclass
class PlatformSimulationConfig:
    """How a platform study simulates: error-controlled RK3 by default (no sampled
    controller, so no control period), logged every log_period.

    Attributes:
        duration: simulated time (s).
        log_period: spacing of the logged samples (s).
        simulator: Drake's SimulatorConfig, applied with ApplySimulatorConfig.
    """

    duration: float = 5.0
    log_period: float = 0.005
    simulator: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(
            integration_scheme="runge_kutta3", max_step_size=0.1, accuracy=1e-5,
            use_error_control=True,
        )
    )

    __eq__ = same_fields  # SimulatorConfig compares by identity

    @property
    def accuracy(self) -> float:
        return self.simulator.accuracy

    def validate(self) -> None:
        require_positive(self.duration, "simulation.duration")
        require_positive(self.log_period, "simulation.log_period")
        if self.log_period > self.duration:
            raise ConfigError(
                f"simulation.log_period must be at most simulation.duration "
                f"({self.duration} s), got {self.log_period}"
            )
        validate_simulator(self.simulator, "simulation.simulator")


@dataclasses.dataclass
class PlatformStudyPlatformConfig:
    """The platform of a platform study: the type (1,2) base, the only one with wheels."""

    kind: str = "type12"
    type12: Type12Config = dataclasses.field(default_factory=Type12Config)

    def describe(self) -> str:
        return "type12 platform"

    def validate(self) -> None:
        if self.kind != "type12":
            raise ConfigError(
                "platform.kind must be 'type12' for study: platform (it simulates the "
                f"wheels), got {self.kind!r}"
            )
        self.type12.validate("platform.type12")


@dataclasses.dataclass
class PlatformScenario:
    """A platform study (``study: platform``): the type (1,2) base alone following
    base_trajectory (wbimp_drake.studies.platform_run). Its own schema: a field it
    would not read (robot, admittance, a control period...) is an unknown key."""

    description: str = "Type (1,2) platform alone"
    study: str = "platform"
    platform: PlatformStudyPlatformConfig = dataclasses.field(
        default_factory=PlatformStudyPlatformConfig
    )
    simulation: PlatformSimulationConfig = dataclasses.field(
        default_factory=PlatformSimulationConfig
    )
    base_trajectory: BaseTrajectoryConfig = dataclasses.field(default_factory=BaseTrajectoryConfig)

    def validate(self) -> "PlatformScenario":
        if self.study not in STUDIES:
            raise ConfigError(f"study must be one of {', '.join(STUDIES)}, got {self.study!r}")
        if self.study != "platform":
            raise ConfigError(
                f"study {self.study!r} is set in the scenario file, not changed with --set"
            )
        self.platform.validate()
        self.simulation.validate()
        self.base_trajectory.validate()
        if self.base_trajectory.kind == "none":
            kinds = ", ".join(kind for kind in BASE_TRAJECTORY_KINDS if kind != "none")
            raise ConfigError(
                f"base_trajectory.kind must be one of {kinds} for study: platform, got 'none'"
            )
        if self.base_trajectory.settle >= self.simulation.duration:
            raise ConfigError(
                f"base_trajectory.settle must be less than simulation.duration "
                f"({self.simulation.duration} s), got {self.base_trajectory.settle}"
            )
        return self

