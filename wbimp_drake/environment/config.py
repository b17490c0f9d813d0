"""The scenario's ``environment:`` section: a surface the TCP presses on, and how the
base comes to rest while it presses (docs/contact.md)."""

import dataclasses

import numpy as np

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_nonnegative,
    require_nonnegative_vector,
    require_positive,
)

# How the admittance comes to rest while the TCP presses along a base direction
# (docs/contact.md, "The rest state"):
# "none": the paper's admittance as it is (no rest state when the press has a base
#   component; a table top, pressed along gravity, has one);
# "reaction": the contact force's base rows J_r^T F_c are fed to the admittance's
#   tau_ext, as the momentum observer does for forces on the base;
# "base_spring": a posture spring K_b (r_des - r_0) in the admittance;
# "projection": the pressing direction's base component is taken out of tau_virt.
REST_STATES = ("none", "reaction", "base_spring", "projection")

# What exerts the surface's force in a simulated run (docs/contact.md, "Drake's point
# contact"): "surface", SurfaceContact's law applied at the TCP; "point", Drake's
# compliant point contact in the plant between the pane (a box) and the wiper's pad
# (a sphere on the TCP's body). A linearized loop uses SurfaceContact either way:
# MultibodyPlant<AutoDiffXd> does not read contact parameters set from Python.
CONTACT_MODELS = ("surface", "point")


@dataclasses.dataclass
class SurfaceConfig:
    """A flat surface (a wall's pane, a table top) as a spring-damper along its normal.

    The TCP penetrates by delta = n . (p_WT - point) where n is ``normal`` (unit
    length after validation, pointing into the surface: the pressing direction);
    in contact (delta > 0) it feels F = -n max(0, k delta (1 + c delta') + d delta'):
    Kelvin-Voigt with c = 0, Hunt-Crossley (Drake's point contact) with d = 0.

    Attributes:
        point: a point of the surface in the world frame (m).
        normal: the pressing direction, into the surface (world frame, any length > 0).
        stiffness: k (N/m); 0 for no surface.
        damping: d (N s/m).
        dissipation: c, Hunt-Crossley's dissipation (s/m).
        size: [width, height] (m) of the pane, a rectangle centred at ``point``
            (width along ``axes()[0]``, horizontal); empty for an unbounded surface.
    """

    point: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    normal: list[float] = dataclasses.field(default_factory=lambda: [1.0, 0.0, 0.0])
    stiffness: float = 0.0
    damping: float = 0.0
    dissipation: float = 0.0
    size: list[float] = dataclasses.field(default_factory=list)

    def validate(self, field: str = "environment.surface") -> None:
        require_finite_vector(self.point, f"{field}.point", size=3)
        normal = require_finite_vector(self.normal, f"{field}.normal", size=3)
        if not np.linalg.norm(normal) > 0:
            raise ConfigError(f"{field}.normal must be a non-zero vector, got {list(self.normal)}")
        require_nonnegative(self.stiffness, f"{field}.stiffness")
        require_nonnegative(self.damping, f"{field}.damping")
        require_nonnegative(self.dissipation, f"{field}.dissipation")
        size = require_nonnegative_vector(self.size, f"{field}.size")
        if size.size not in (0, 2) or (size.size == 2 and not np.all(size > 0)):
            raise ConfigError(f"{field}.size must be empty or [width, height] > 0, got {list(self.size)}")

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, v): unit axes of the surface, u horizontal (along the floor) where the
        surface is not horizontal, v = n x u."""
        normal = self.unit_normal()
        u = np.cross([0.0, 0.0, 1.0], normal)
        if np.linalg.norm(u) < 1e-9:  # a horizontal surface: width along x
            u = np.cross(normal, [0.0, 1.0, 0.0])
        u = u / np.linalg.norm(u)
        return u, np.cross(normal, u)

    def half_size(self) -> np.ndarray | None:
        """Half the pane's [width, height] (m), or None for an unbounded surface."""
        return 0.5 * np.asarray(self.size, dtype=float) if self.size else None

    def unit_normal(self) -> np.ndarray:
        normal = np.asarray(self.normal, dtype=float)
        return normal / np.linalg.norm(normal)

    def penetration(self, p_WT: np.ndarray) -> float:
        """delta = n . (p_WT - point) (m): > 0 in contact."""
        return float(self.unit_normal() @ (np.asarray(p_WT, dtype=float) - np.asarray(self.point, dtype=float)))


@dataclasses.dataclass
class WipingConfig:
    """``environment.wiping``: the desired TCP wipes the pane (surface.size) in a
    meander of horizontal lanes, planned in the TCP's Cartesian space only: minimum-
    jerk segments between the meander's corners at the start pose's depth behind
    the surface (environment/wiping.py).

    Attributes:
        lanes: how many lanes (strokes along the pane's width); 0 for no wiping.
        wiper_radius: the wiper's radius (m): the lanes and the pane's edges are
            inset by it, and the share wiped counts the pane within it of the path.
        speed: mean speed along each segment (m/s).
        start: when the wiping starts (s).
    """

    lanes: int = 0
    wiper_radius: float = 0.1
    speed: float = 0.3
    start: float = 0.5

    def is_active(self) -> bool:
        return self.lanes > 0

    def validate(self, surface: SurfaceConfig) -> None:
        if not isinstance(self.lanes, int) or self.lanes < 0:
            raise ConfigError(f"environment.wiping.lanes must be an integer >= 0, got {self.lanes!r}")
        require_positive(self.wiper_radius, "environment.wiping.wiper_radius")
        require_positive(self.speed, "environment.wiping.speed")
        require_nonnegative(self.start, "environment.wiping.start")
        if not self.is_active():
            return
        half = surface.half_size()
        if half is None or not np.all(half > self.wiper_radius):
            raise ConfigError(
                f"environment.wiping needs environment.surface.size wider and taller than the "
                f"wiper ({2 * self.wiper_radius} m), got {list(surface.size)}")


@dataclasses.dataclass
class EnvironmentConfig:
    """``environment``: what the TCP touches; absent (stiffness 0), free space.

    Attributes:
        surface: SurfaceConfig.
        rest_state: one of REST_STATES.
        base_stiffness: diagonal of K_b for ``rest_state: base_spring`` (N/m, Nm/rad),
            one entry per base coordinate.
        force_band: [lo, hi] (N): a run's summary says the share of its time with the
            contact force inside; empty for none.
        wiping: WipingConfig (a meander over the pane as the TCP's command).
        contact: one of CONTACT_MODELS.
        pad_radius: the radius (m) of the wiper's pad, a sphere whose front point is
            the TCP, for ``contact: point``.
    """

    surface: SurfaceConfig = dataclasses.field(default_factory=SurfaceConfig)
    rest_state: str = "reaction"
    base_stiffness: list[float] = dataclasses.field(default_factory=list)
    force_band: list[float] = dataclasses.field(default_factory=list)
    wiping: WipingConfig = dataclasses.field(default_factory=WipingConfig)
    contact: str = "surface"
    pad_radius: float = 0.02

    def is_active(self) -> bool:
        return self.surface.stiffness > 0

    def wipes(self) -> bool:
        """Whether the desired TCP follows the wiping meander (environment/wiping.py)."""
        return self.is_active() and self.wiping.is_active()

    def validate(self, *, pushed: bool = False, observed: bool = False) -> None:
        """Checks the section; ``pushed``: a push acts on the robot, ``observed``: a
        momentum observer drives the admittance's tau_ext."""
        self.surface.validate()
        self.wiping.validate(self.surface)
        if self.is_active() and pushed:
            raise ConfigError(
                f"environment.surface.stiffness is {self.surface.stiffness} while a push "
                "acts: a scenario presses on a surface or is pushed, not both")
        if self.is_active() and observed and self.rest_state != "none":
            raise ConfigError(
                f"environment.rest_state is {self.rest_state!r} while the momentum "
                "observer feeds the admittance (it estimates the contact force too): set "
                "environment.rest_state to 'none'")
        if self.contact not in CONTACT_MODELS:
            raise ConfigError(
                f"environment.contact must be one of {', '.join(CONTACT_MODELS)}, got {self.contact!r}")
        require_positive(self.pad_radius, "environment.pad_radius")
        if self.contact == "point" and self.surface.damping > 0:
            raise ConfigError(
                f"environment.surface.damping is {self.surface.damping} with contact 'point': Drake's "
                "point contact dissipates by environment.surface.dissipation (Hunt-Crossley, s/m); set damping to 0")
        if self.rest_state not in REST_STATES:
            raise ConfigError(
                f"environment.rest_state must be one of {', '.join(REST_STATES)}, "
                f"got {self.rest_state!r}")
        band = require_nonnegative_vector(self.force_band, "environment.force_band")
        if band.size not in (0, 2) or (band.size == 2 and band[0] > band[1]):
            raise ConfigError(
                f"environment.force_band must be empty or [lo, hi] with lo <= hi, got {list(self.force_band)}")
        stiffness = require_nonnegative_vector(self.base_stiffness, "environment.base_stiffness")
        if self.rest_state == "base_spring" and not (stiffness.size and np.all(stiffness > 0)):
            raise ConfigError(
                "environment.base_stiffness must have entries > 0 for rest_state "
                f"base_spring, got {list(self.base_stiffness)}")

    def check_robot(self, *, p_base: np.ndarray, p_tcp_des: np.ndarray, num_base: int) -> None:
        """Checks the surface against the robot at its start: the base on the free
        side (along the floor), the desired TCP behind the surface (so that the TCP
        presses on it)."""
        surface = self.surface
        # Along the floor only: a table top (pressed along gravity) is above the base.
        horizontal = surface.unit_normal() * np.array([1.0, 1.0, 0.0])
        behind = horizontal @ (np.asarray(p_base, dtype=float) - np.asarray(surface.point, dtype=float))
        if np.linalg.norm(horizontal) > 1e-9 and behind >= 0:
            raise ConfigError(
                f"environment.surface.point {list(surface.point)} puts the surface behind the "
                f"robot: its base is {behind:.3g} m past it along the normal {list(surface.normal)}")
        if surface.penetration(p_tcp_des) <= 0:
            raise ConfigError(
                f"environment.surface.point {list(surface.point)} is out of the wiper's reach: the "
                f"desired TCP is {-surface.penetration(p_tcp_des):.3g} m in front of the surface")
        if self.rest_state == "base_spring" and len(self.base_stiffness) != num_base:
            raise ConfigError(
                f"environment.base_stiffness must have one entry per base coordinate "
                f"({num_base}), got {list(self.base_stiffness)}")
