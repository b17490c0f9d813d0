"""Scenario files: one dataclass schema, loaded with Drake's yaml tools and validated.

A scenario describes one study: the robot, the admittance (3), the impedance
(11)-(17), the platform model and the pole-map grid. Every field has a default; the
defaults are the 3-DOF linear robot of Sect. 3.5 (Fig. 4).
"""

import dataclasses
import typing
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed

from wbimp_drake.control.admittance import AdmittanceConfig
from wbimp_drake.platforms.base_trajectories import KINDS as BASE_TRAJECTORY_KINDS
from wbimp_drake.platforms.base_trajectories import BaseTrajectoryConfig
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.extends import extended_defaults
from wbimp_drake.control.impedance import ImpedanceConfig
from wbimp_drake.platforms.ideal import IdealPlatformConfig
from wbimp_drake.platforms.lag import LagPlatformConfig
from wbimp_drake.platforms.type12.systems import Type12Config
from wbimp_drake.control.tcp_commands import PushConfig, TcpMotionConfig
from wbimp_drake.robot.model import RobotConfig
from wbimp_drake.loop.simulation import SimulationConfig
from wbimp_drake.common.validation import require_positive

PLATFORM_KINDS = ("ideal", "lag", "type12")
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

    def validate(self, field):
        lo = require_positive(self.lo, f"{field}.lo")
        hi = require_positive(self.hi, f"{field}.hi")
        if hi < lo:
            raise ConfigError(f"{field}: hi must be >= lo, got lo={self.lo} hi={self.hi}")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < 1:
            raise ConfigError(f"{field}.n must be a whole number >= 1, got {self.n!r}")

    def values(self):
        if self.log:
            return np.geomspace(self.lo, self.hi, self.n)
        return np.linspace(self.lo, self.hi, self.n)


def parse_grid(text, field, log=False):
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
    """

    m_adm: GridConfig = dataclasses.field(default_factory=GridConfig)
    d_adm: GridConfig = dataclasses.field(default_factory=GridConfig)
    marginal_tolerance: float = 1e-8

    def validate(self):
        self.m_adm.validate("polemap.m_adm")
        self.d_adm.validate("polemap.d_adm")
        require_positive(self.marginal_tolerance, "polemap.marginal_tolerance")


@dataclasses.dataclass
class PlatformConfig:
    """Which platform model sits between the admittance and the plant (DESIGN 3).

    Attributes:
        kind: "ideal" (rd = rd_des made exact, linearizable), "lag" (rd follows
            rd_des through a low-pass of finite bandwidth, linearizable) or "type12"
            (wheels, feedback linearization and wheel loops; simulated only).
        ideal: gains of the ideal platform's tracking error.
        lag: the lag platform's bandwidth.
        type12: the type (1,2) platform.
    """

    kind: str = "ideal"
    ideal: IdealPlatformConfig = dataclasses.field(default_factory=IdealPlatformConfig)
    lag: LagPlatformConfig = dataclasses.field(default_factory=LagPlatformConfig)
    type12: Type12Config = dataclasses.field(default_factory=Type12Config)

    def describe(self):
        """E.g. "ideal platform" or "lag platform (20 rad/s, 0.1 s delay)"."""
        if self.kind == "lag":
            return f"lag platform ({self.lag.describe()})"
        return f"{self.kind} platform"

    def validate(self):
        if self.kind not in PLATFORM_KINDS:
            raise ConfigError(
                f"platform.kind must be one of {', '.join(PLATFORM_KINDS)}, got {self.kind!r}"
            )
        self.ideal.validate()
        self.lag.validate()
        self.type12.validate("platform.type12")


@dataclasses.dataclass
class Scenario:
    """One study: robot, controller gains, platform model and analysis settings."""

    description: str = "3-DOF linear robot of Sect. 3.5 (Fig. 3, Table 1)"
    preset: str = ""  # a built-in scenario this file's fields override (see PRESETS)
    extends: str = ""  # a scenario file this file's fields override (scenario/extends.py)
    study: str = "whole_body"  # one of STUDIES
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    admittance: AdmittanceConfig = dataclasses.field(default_factory=AdmittanceConfig)
    impedance: ImpedanceConfig = dataclasses.field(default_factory=ImpedanceConfig)
    platform: PlatformConfig = dataclasses.field(default_factory=PlatformConfig)
    polemap: PoleMapConfig = dataclasses.field(default_factory=PoleMapConfig)
    simulation: SimulationConfig = dataclasses.field(default_factory=SimulationConfig)
    tcp_motion: TcpMotionConfig = dataclasses.field(default_factory=TcpMotionConfig)
    push: PushConfig = dataclasses.field(default_factory=PushConfig)
    # The desired base motion of a platform study (unused by whole_body).
    base_trajectory: BaseTrajectoryConfig = dataclasses.field(default_factory=BaseTrajectoryConfig)

    def validate(self):
        """Checks what can be checked without the robot model (the builder does the rest)."""
        self.admittance.validate(num_axes=None)
        self.impedance.validate(num_upper=None)
        self.platform.validate()
        self.polemap.validate()
        self.simulation.validate()
        self.tcp_motion.validate()
        self.push.validate()
        if self.study not in STUDIES:
            raise ConfigError(f"study must be one of {', '.join(STUDIES)}, got {self.study!r}")
        self.base_trajectory.validate()
        if self.study == "platform":
            if self.base_trajectory.kind == "none":
                kinds = ", ".join(kind for kind in BASE_TRAJECTORY_KINDS if kind != "none")
                raise ConfigError(
                    f"base_trajectory.kind must be one of {kinds} for study: platform, got 'none'"
                )
            if self.platform.kind != "type12":
                raise ConfigError(
                    "platform.kind must be 'type12' for study: platform (it simulates the "
                    f"wheels), got {self.platform.kind!r}"
                )
            if self.base_trajectory.settle >= self.simulation.duration:
                raise ConfigError(
                    f"base_trajectory.settle must be less than simulation.duration "
                    f"({self.simulation.duration} s), got {self.base_trajectory.settle}"
                )
        return self


# Built-in scenarios (files in diagrams/), by the names --model and ``preset:`` take.
PRESETS = {
    "linear3dof": "fig4_linear3dof.yaml",
    "justin": "justin.yaml",
}


def preset(name):
    """The built-in scenario of a model name (``--model``, or ``preset:`` in a file)."""
    if name not in PRESETS:
        raise ConfigError(
            f"--model / preset must be one of {', '.join(sorted(PRESETS))}, got {name!r}"
        )
    # Explicit defaults: a preset file's own ``preset:`` is not followed.
    return load_scenario(shipped_scenario(PRESETS[name]), defaults=Scenario())


def shipped_scenario(filename):
    """Path of a scenario file in the installed diagrams/ directory."""
    return Path(str(resources.files("wbimp_drake.diagrams") / filename))


def check_keys(data, schema, path, what="scenario"):
    """Names the first key of ``data`` that ``schema`` does not have, with its path."""
    if not isinstance(data, dict):
        raise ConfigError(f"{path or what} must be a mapping, got {data!r}")
    hints = typing.get_type_hints(schema)
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in hints:
            known = ", ".join(f.name for f in dataclasses.fields(schema))
            raise ConfigError(f"unknown {what} key {where!r} (known: {known})")
        if dataclasses.is_dataclass(hints[key]):
            check_keys(value, hints[key], where, what)


def load_typed_yaml(path, schema, *, defaults=None, what="scenario"):
    """Reads a YAML file into the dataclass ``schema``; any problem is a ConfigError.

    Returns (the raw mapping, the typed object over ``defaults``); unknown keys are
    named with their dotted path.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} file not found: {str(path)!r}")
    try:
        data = yaml_load(filename=str(path))
    except (RuntimeError, yaml.YAMLError) as error:
        raise ConfigError(f"{path}: not valid YAML: {' '.join(str(error).split())}") from None
    data = data or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a {what} file must be a mapping, got {data!r}")
    check_keys(data, schema, "", what)
    try:
        typed = yaml_load_typed(schema=schema, filename=str(path), defaults=defaults)
    except (RuntimeError, ValueError, TypeError, AssertionError) as error:
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ConfigError(f"{path}: a value has the wrong type: {message}") from None
    return data, typed


def load_scenario(path=None, *, defaults=None, _chain=()):
    """Loads a scenario file over ``defaults``.

    With no defaults given, the file's ``preset:`` (if any) names them, else the
    dataclass defaults apply.
    """
    base = defaults if defaults is not None else Scenario()
    if path is None:
        return base.validate()
    data, scenario = load_typed_yaml(path, Scenario, defaults=base)
    extended = None if defaults is not None else extended_defaults(
        path, data, lambda other, chain: load_scenario(other, _chain=chain), _chain
    )
    if extended is not None:
        _, scenario = load_typed_yaml(path, Scenario, defaults=extended)
        scenario.extends = ""  # resolved: the file's path means nothing next to a run's outputs
    elif data.get("preset") and defaults is None:
        # Read again over the preset's values, now that we know which it is.
        _, scenario = load_typed_yaml(path, Scenario, defaults=preset(data["preset"]))
    return scenario.validate()


def dump_scenario(scenario, path):
    """Writes the resolved scenario next to a run's outputs."""
    Path(path).write_text(yaml_dump_typed(scenario))
