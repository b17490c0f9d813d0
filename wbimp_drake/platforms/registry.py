"""The platform kinds, one line each, and the scenario's ``platform:`` section.

Adding a platform kind: write its module (a config dataclass with ``validate(field)``
and ``describe()``, an ``add(builder, *, config, robot_plants, plant)`` returning
PlatformPorts, optionally a FastVariant, and a ``KIND = PlatformKind(...)`` whose
traits say what the rest of the code asks about); then, here, import it and put its
KIND in ``_KINDS``: PlatformConfig gets its settings field from there. Nothing
else lists kinds: the loop builder, the stability analysis and the fast path read
the registry. A kind defined elsewhere (a test, a study of one's own) is added with
``register_platform_kind`` and its settings set on the PlatformConfig by name.
"""

import dataclasses
import functools
import typing

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms import ideal, lag
from wbimp_drake.platforms.disturbance_observer import (
    DisturbanceObserverConfig,
    add_disturbance_observer,
)
from wbimp_drake.platforms.body import add_plant_body
from wbimp_drake.platforms.ports import BodyPorts, PlatformKind, PlatformPorts, PlatformSettings
from wbimp_drake.platforms.type12 import builder as type12
from wbimp_drake.robot.model import RobotPlants, add_robot

_KINDS = {kind.name: kind for kind in (ideal.KIND, lag.KIND, type12.KIND)}

# The values ``platform.kind`` takes in the package, and those whose closed loop
# Linearize handles (the stability study, pole maps); kinds_with() also sees kinds
# registered later.
PLATFORM_KINDS = tuple(_KINDS)
LINEARIZABLE_KINDS = tuple(name for name, kind in _KINDS.items() if kind.traits.linearizable)


def register_platform_kind(kind: PlatformKind) -> None:
    """Adds a kind defined outside the package; its settings go on a PlatformConfig
    as an attribute named as the kind (``setattr(config, kind.name, settings)``)."""
    if kind.name in _KINDS and _KINDS[kind.name] is not kind:
        raise ValueError(f"platform kind {kind.name!r} is registered already")
    _KINDS[kind.name] = kind


def registered_kinds() -> tuple[str, ...]:
    """The values ``platform.kind`` takes, kinds registered later included."""
    return tuple(_KINDS)


def kinds_with(trait: str) -> tuple[str, ...]:
    """The registered kinds whose PlatformTraits have ``trait`` true ("linearizable",
    "observable", ...), or, for "fast", that have a FastVariant."""
    if trait == "fast":
        return tuple(name for name, kind in _KINDS.items() if kind.fast is not None)
    return tuple(name for name, kind in _KINDS.items() if getattr(kind.traits, trait))


def platform_kind(name: str, field: str = "platform.kind") -> PlatformKind:
    """The registered PlatformKind ``name``; a ConfigError listing the kinds if none."""
    if name not in _KINDS:
        raise ConfigError(f"{field} must be one of {', '.join(_KINDS)}, got {name!r}")
    return _KINDS[name]


class _PlatformChoice:
    """Which platform model sits between the admittance and the plant (docs/architecture.md,
    section 3), and the settings of each kind.

    Attributes:
        kind: one of PLATFORM_KINDS: "ideal" (rd = rd_des made exact, linearizable),
            "lag" (rd follows rd_des through a low-pass of finite bandwidth,
            linearizable) or "type12" (wheels, feedback linearization and wheel
            loops; simulated only).
        ideal, lag, type12: the settings of each kind in ``_KINDS``, a field named as
            the kind (its config_type): the ideal platform's tracking-error gains, the
            lag platform's bandwidth and delay, the type (1,2) platform.
        observer: the disturbance observer on the velocity command of the lag and
            type (1,2) platforms (platforms/disturbance_observer.py); bandwidth 0
            for none.
    """

    def registered(self) -> PlatformKind:
        """The PlatformKind of ``kind``."""
        return platform_kind(self.kind)

    def settings(self) -> PlatformSettings:
        """The settings of the chosen kind (e.g. ``self.lag`` for kind "lag"); for a kind
        registered from outside without settings set here, its config's defaults."""
        kind = self.registered()
        settings = getattr(self, kind.name, None)
        return kind.config_type() if settings is None else settings

    def describe(self) -> str:
        """E.g. "ideal platform" or "lag platform (20 rad/s, 0.1 s delay)"."""
        detail = ", ".join(
            part for part in (self.settings().describe(), self.observer.describe()) if part)
        return f"{self.kind} platform" + (f" ({detail})" if detail else "")

    def validate(self) -> None:
        """Checks ``kind`` and every kind's settings (an override may switch kinds)."""
        self.registered()
        for name in _KINDS:
            if hasattr(self, name):
                getattr(self, name).validate(f"platform.{name}")
        self.observer.validate(
            "platform.observer", kind=self.kind, observable_kinds=kinds_with("observable"))

    def fast_unsupported(self, robot_plants: RobotPlants) -> typing.Optional[str]:
        """None if the kind's FastVariant simulates this platform on ``robot_plants``,
        else why not."""
        kind = self.registered()
        if kind.fast is None:
            return f"platform.kind {self.kind!r}"
        if self.observer.is_active():
            return "platform.observer (the disturbance observer is in the Drake loop only)"
        return kind.fast.unsupported(self.settings(), robot_plants)



def _platform_config_type() -> type:
    """PlatformConfig: the dataclass of ``kind``, a field per kind in ``_KINDS`` named as
    the kind, and ``observer``. The kinds' fields are the YAML shape
    (``platform.lag.bandwidth``) and yaml_load_typed reads a dataclass's declared fields
    only, so they follow the registry: a new kind adds no field by hand."""
    settings = [(name, kind.config_type, dataclasses.field(default_factory=kind.config_type))
                for name, kind in _KINDS.items()]
    config = dataclasses.make_dataclass(
        "PlatformConfig",
        [("kind", str, dataclasses.field(default="ideal")), *settings,
         ("observer", DisturbanceObserverConfig,
          dataclasses.field(default_factory=DisturbanceObserverConfig))],
        bases=(_PlatformChoice,), namespace={"__doc__": _PlatformChoice.__doc__})
    config.__module__ = __name__  # where pickle (the Dask backend) finds it
    return config


PlatformConfig = _platform_config_type()

def add_platform(builder: DiagramBuilder, *, config: PlatformConfig, robot_plants: RobotPlants,
                 plant: MultibodyPlant) -> PlatformPorts:
    """Adds the platform ``config.kind`` with its settings; returns its PlatformPorts."""
    kind = config.registered()
    ports = kind.add(builder, config=config.settings(), robot_plants=robot_plants, plant=plant)
    if config.observer.is_active():
        config.observer.validate(
            "platform.observer", kind=config.kind, observable_kinds=kinds_with("observable"))
        ports = add_disturbance_observer(builder, config=config.observer, platform=ports, plant=plant)
    return ports


def add_platform_body(builder: DiagramBuilder, *, config: PlatformConfig, robot_plants: RobotPlants, fast: bool = False,
                      pushed: bool = False, visualized: bool = False,
                      before_platform: typing.Optional[typing.Callable[[], None]] = None,
                      add_geometry: typing.Optional[typing.Callable[[MultibodyPlant], None]] = None,
                      ) -> BodyPorts:
    """The robot on the platform ``config.kind``: the kind's FastVariant with ``fast``
    (where ``config.fast_unsupported`` says it applies), else the Diagram's plant with
    the kind's scalar-convertible systems. ``pushed``: a force on the TCP is wired to
    it; ``visualized``: it needs a SceneGraph (the plant has one anyway);
    ``before_platform``: see add_plant_body (on the fast variant, called first);
    ``add_geometry``: registers more with the plant after the robot, before it is
    finalized (the environment's contact geometry; not on the fast variant)."""
    if fast:
        if before_platform is not None:
            before_platform()
        return config.registered().fast.add(
            builder, config=config.settings(), robot_plants=robot_plants, pushed=pushed,
            visualized=visualized)
    return add_plant_body(
        builder, populate=functools.partial(_add_robot_and, config=robot_plants.config, add_geometry=add_geometry),
        platform=functools.partial(_add_platform_on, builder=builder, config=config,
                                   robot_plants=robot_plants),
        robot=robot_plants.model, before_platform=before_platform)


def _add_robot_and(plant, *, config, add_geometry):
    add_robot(plant, config)
    if add_geometry is not None:
        add_geometry(plant)


def _add_platform_on(plant, *, builder, config, robot_plants):
    return add_platform(builder, config=config, robot_plants=robot_plants, plant=plant)
