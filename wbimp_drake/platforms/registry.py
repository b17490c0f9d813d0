"""The platform kinds, one line each, and the scenario's ``platform:`` section.

Adding a platform kind: write its module (a config dataclass with ``validate(field)``
and ``describe()``, an ``add(builder, *, config, robot_plants, plant)`` returning
PlatformPorts, and a ``KIND = PlatformKind(...)``), add it to ``_KINDS`` below and
give PlatformConfig a field of its config type named as the kind.
"""

import dataclasses

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms import ideal, lag
from wbimp_drake.platforms.disturbance_observer import (
    DisturbanceObserverConfig,
    add_disturbance_observer,
)
from wbimp_drake.platforms.ideal import IdealPlatformConfig
from wbimp_drake.platforms.lag import LagPlatformConfig
from wbimp_drake.platforms.type12 import builder as type12
from wbimp_drake.platforms.type12.config import Type12Config

_KINDS = {kind.name: kind for kind in (ideal.KIND, lag.KIND, type12.KIND)}

# The values ``platform.kind`` takes, and those whose closed loop Linearize handles
# (the stability study, pole maps).
PLATFORM_KINDS = tuple(_KINDS)
LINEARIZABLE_KINDS = tuple(name for name, kind in _KINDS.items() if kind.traits.linearizable)


def platform_kind(name, field="platform.kind"):
    """The registered PlatformKind ``name``; a ConfigError listing the kinds if none."""
    if name not in _KINDS:
        raise ConfigError(f"{field} must be one of {', '.join(PLATFORM_KINDS)}, got {name!r}")
    return _KINDS[name]


@dataclasses.dataclass
class PlatformConfig:
    """Which platform model sits between the admittance and the plant (docs/architecture.md,
    section 3), and the settings of each kind.

    Every kind's settings have a field of their own, named as the kind: that is the
    YAML shape (``platform.lag.bandwidth``), and yaml_load_typed reads and writes a
    dataclass's declared fields only, so a new kind adds its field here.

    Attributes:
        kind: one of PLATFORM_KINDS: "ideal" (rd = rd_des made exact, linearizable),
            "lag" (rd follows rd_des through a low-pass of finite bandwidth,
            linearizable) or "type12" (wheels, feedback linearization and wheel
            loops; simulated only).
        ideal: gains of the ideal platform's tracking error.
        lag: the lag platform's bandwidth and delay.
        type12: the type (1,2) platform.
        observer: the disturbance observer on the velocity command of the lag and
            type (1,2) platforms (platforms/disturbance_observer.py); bandwidth 0
            for none.
    """

    kind: str = "ideal"
    ideal: IdealPlatformConfig = dataclasses.field(default_factory=IdealPlatformConfig)
    lag: LagPlatformConfig = dataclasses.field(default_factory=LagPlatformConfig)
    type12: Type12Config = dataclasses.field(default_factory=Type12Config)
    observer: DisturbanceObserverConfig = dataclasses.field(
        default_factory=DisturbanceObserverConfig)

    def registered(self):
        """The PlatformKind of ``kind``."""
        return platform_kind(self.kind)

    def settings(self):
        """The settings of the chosen kind (e.g. ``self.lag`` for kind "lag")."""
        return getattr(self, self.registered().name)

    def describe(self):
        """E.g. "ideal platform" or "lag platform (20 rad/s, 0.1 s delay)"."""
        detail = ", ".join(
            part for part in (self.settings().describe(), self.observer.describe()) if part)
        return f"{self.kind} platform" + (f" ({detail})" if detail else "")

    def validate(self):
        """Checks ``kind`` and every kind's settings (an override may switch kinds)."""
        self.registered()
        for name in PLATFORM_KINDS:
            getattr(self, name).validate(f"platform.{name}")
        self.observer.validate("platform.observer", kind=self.kind)


def add_platform(builder, *, config, robot_plants, plant):
    """Adds the platform ``config.kind`` with its settings; returns its PlatformPorts."""
    kind = config.registered()
    ports = kind.add(builder, config=config.settings(), robot_plants=robot_plants, plant=plant)
    if config.observer.is_active():
        config.observer.validate("platform.observer", kind=config.kind)
        ports = add_disturbance_observer(builder, config=config.observer, platform=ports, plant=plant)
    return ports
