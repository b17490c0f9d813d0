"""Errors in the model the controller uses: its plant's inertias differ from the robot's.

The compensation of eq. (17) needs M_qr and C_qr, and the damping design and the
null-space projection need M_qq: on a real robot they come from identified
parameters, which are never exact (the paper's Sect. 6). ``impedance.model_error``
gives the controller's own MultibodyPlant other spatial inertias than the simulated
plant's (docs/architecture.md, section 9; docs/robustness.md):

- mass: m_i (1 + u_i), the body's density scaled, so its rotational inertia about
  its centre of mass scales alike;
- centre of mass: p_i + d_i, each coordinate of d_i within +/- ``com_shift`` (m);
- rotational inertia about the centre of mass: a further factor (1 + w_i).

``draw: random`` draws u_i and w_i uniformly in +/- eps per link from ``seed``;
``draw: fixed`` uses exactly 1 + eps for every link (and shifts every centre of mass
by ``com_shift`` along the body's x axis): the deterministic error of the 3-DOF
check, where every mass times (1 + eps) makes M_qr (1 + eps).

Drake's RigidBody has no setter for its default inertia; the parameters live in a
context, so the controller's plants (robot/model.py's RobotPlants) make every
context of theirs from one float context that holds them.
"""

import dataclasses

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, RigidBody, RotationalInertia, SpatialInertia
from pydrake.systems.framework import Context

from wbimp_drake.common.errors import ConfigError

DRAWS = ("random", "fixed")


@dataclasses.dataclass
class ModelErrorConfig:
    """How the controller's model differs from the plant (all zero: no error).

    Attributes:
        mass_scale: eps of the link masses (relative; random: in [0, 0.9];
            fixed: in [-0.9, 0.9]).
        com_shift: the largest shift of a centre of mass per coordinate (m).
        inertia_scale: eps of the rotational inertias about the centres of mass
            (relative, as mass_scale).
        seed: of the per-link draw (``draw: random``).
        draw: "random" (per link, uniform in +/- eps) or "fixed" (1 + eps for all).
    """

    mass_scale: float = 0.0
    com_shift: float = 0.0
    inertia_scale: float = 0.0
    seed: int = 0
    draw: str = "random"

    def is_active(self) -> bool:
        """Whether the error changes any inertia (a scale or the shift is nonzero)."""
        return bool(self.mass_scale or self.com_shift or self.inertia_scale)

    def canonical(self) -> "ModelErrorConfig":
        """The config of the same controller model with nothing that cannot matter: an
        inactive error is no error whatever its seed and draw (the controller's plants
        then keep the robot's inertias), so it is the default config."""
        return dataclasses.replace(self) if self.is_active() else ModelErrorConfig()

    def validate(self) -> "ModelErrorConfig":
        """Returns self, or raises a ConfigError naming the first field with a bad value."""
        if self.draw not in DRAWS:
            raise ConfigError(
                f"impedance.model_error.draw must be one of {', '.join(DRAWS)}, got {self.draw!r}"
            )
        low = 0.0 if self.draw == "random" else -0.9
        for name in ("mass_scale", "inertia_scale"):
            value = getattr(self, name)
            if not (np.isfinite(value) and low <= value <= 0.9):
                raise ConfigError(
                    f"impedance.model_error.{name} must be in [{low:g}, 0.9] with "
                    f"draw: {self.draw}, got {value}"
                )
        if not (np.isfinite(self.com_shift) and 0.0 <= self.com_shift <= 1.0):
            raise ConfigError(
                f"impedance.model_error.com_shift must be in [0, 1] m, got {self.com_shift}"
            )
        if int(self.seed) != self.seed or self.seed < 0:
            raise ConfigError(f"impedance.model_error.seed must be an integer >= 0, got {self.seed}")
        return self


@dataclasses.dataclass(frozen=True)
class LinkError:
    """One body's drawn error: mass factor, COM shift (m, body frame), inertia factor."""

    body: str
    mass_factor: float
    com_shift: np.ndarray
    inertia_factor: float


def massive_bodies(plant: MultibodyPlant) -> list[RigidBody]:
    """The plant's bodies with mass, in index order (the world and massless frames out)."""
    bodies = []
    for index in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        if body.default_mass() > 0:
            bodies.append(body)
    return bodies


def draw_link_errors(plant: MultibodyPlant, config: ModelErrorConfig) -> list[LinkError]:
    """Each massive body's error, drawn in body-index order from ``config.seed``."""
    bodies = massive_bodies(plant)
    if config.draw == "fixed":
        unit = np.ones((len(bodies), 5))
        unit[:, 3:] = 0.0
    else:
        unit = np.random.default_rng(int(config.seed)).uniform(-1.0, 1.0, (len(bodies), 5))
    return [
        LinkError(
            body=body.name(),
            mass_factor=1.0 + config.mass_scale * row[0],
            com_shift=config.com_shift * row[2:5],
            inertia_factor=1.0 + config.inertia_scale * row[1],
        )
        for body, row in zip(bodies, unit)
    ]


def perturbed_inertia(body: RigidBody, error: LinkError) -> SpatialInertia:
    """The body's default spatial inertia (about its origin) with ``error`` applied."""
    p_BoBcm = body.default_com()
    central = body.default_spatial_inertia().Shift(p_BoBcm).CalcRotationalInertia()
    mass = body.default_mass() * error.mass_factor
    scaled = RotationalInertia(
        *_moments_and_products(central, error.mass_factor * error.inertia_factor))
    return SpatialInertia.MakeFromCentralInertia(mass, p_BoBcm + error.com_shift, scaled)


def apply_model_error(plant: MultibodyPlant, context: Context,
                      config: ModelErrorConfig) -> list[LinkError]:
    """Writes the drawn inertias into a float ``context`` of ``plant``; returns the errors."""
    errors = draw_link_errors(plant, config)
    for body, error in zip(massive_bodies(plant), errors):
        body.SetSpatialInertiaInBodyFrame(context, perturbed_inertia(body, error))
    return errors


def _moments_and_products(inertia, factor):
    """(Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of ``inertia`` times ``factor``."""
    return tuple(float(v) * factor for v in (*inertia.get_moments(), *inertia.get_products()))
