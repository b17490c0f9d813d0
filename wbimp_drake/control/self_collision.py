"""Self-collision avoidance, a null-space task (Dietrich et al. 2011b, 2012a).

The bodies that may come close are capsules (a segment swept by a sphere; a sphere
is a capsule of zero length) named in the scenario. For a pair at distance d with
closest points c_a, c_b and unit normal n = (c_a - c_b) / |c_a - c_b|, the
potential V(d) = 1/2 k (d_0 - d)^2 acts below the activation distance d_0 (zero
above, C^1 at d_0) and the damping -d_n(d) d' along n, with
d_n = 2 xi sqrt(k lambda_n) a(d), lambda_n = 1 / (g Mbar^-1 g^T) the task inertia
along n, g = dd/dy = n^T (J_a - J_b) and a(d) = min(1, (d_0 - d) / d_0) the ramp
that makes the damping, too, vanish at d_0: the torque g^T (k (d_0 - d) - d_n d')
is continuous where a pair enters or leaves.

The distance is analytic (segment-segment closest points, in the scalar type), so
Linearize differentiates it; SceneGraph's signed-distance queries give no
AutoDiffXd derivatives for capsules (docs/architecture.md, section 2). The plant
gives each capsule's two end points in the world and their translational Jacobians
(control/impedance_law.py: ``collision_points``); a closest point's Jacobian is the
same convex combination of its ends' Jacobians, exactly, on a rigid body.
"""

import dataclasses
from typing import NamedTuple, Protocol

import numpy as np

from pydrake.multibody.plant import MultibodyPlant

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.jit import jitable
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.common.scalars import float_values, times_sparse, zeros
from wbimp_drake.common.validation import require_finite_vector, require_nonnegative, require_positive
from wbimp_drake.control.nullspace import NullspaceState, nullspace_torque
from wbimp_drake.robot.collision_capsules import fitted_capsules
from wbimp_drake.robot.config import RobotConfig, RobotModel

compiled_from(__file__)

# Squared segment length (m^2) below which a capsule is a sphere, and the relative
# size of a x e - b^2 below which two segments count as parallel.
_POINT_LENGTH = 1e-12
_PARALLEL = 1e-12


@dataclasses.dataclass
class CapsuleConfig:
    """A capsule on a body: the segment from ``a`` to ``b`` (m, in the body's frame)
    swept by a sphere of ``radius`` (m); ``a`` = ``b`` is a sphere.

    Attributes:
        name: how ``pairs`` call it.
        body: a body of the robot with a moving joint to its parent (welded bodies
            are merged into that one in the fast simulation's plant).
        a: one end (m, body frame).
        b: the other end.
        radius: m.
    """

    name: str = ""
    body: str = ""
    a: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    b: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    radius: float = 0.0


@dataclasses.dataclass
class SelfCollisionConfig:
    """Repulsion between pairs of capsules closer than ``activation_distance``.

    Attributes:
        capsules: the bodies' collision capsules.
        pairs: pairs of capsule names that are kept apart.
        gain: k of V = 1/2 k (d_0 - d)^2 (N/m); 0 turns the task off (the capsules
            are still there for reports of their distances).
        activation_distance: d_0 (m): the task acts on pairs closer than this.
        damping_ratio: xi_n of the damping along each pair's normal.
        from_model: the capsules and pairs fitted to the model's own collision
            geometry (robot/collision_capsules.py) instead of ``capsules`` and ``pairs``.
    """

    capsules: list[CapsuleConfig] = dataclasses.field(default_factory=list)
    pairs: list[list[str]] = dataclasses.field(default_factory=list)
    gain: float = 0.0
    activation_distance: float = 0.1
    damping_ratio: float = 0.7
    from_model: bool = False

    def validate(self) -> None:
        if self.from_model and (self.capsules or self.pairs):
            raise ConfigError("nullspace.self_collision: from_model takes the capsules and pairs from "
                              f"the model; got {len(self.capsules)} capsules and {len(self.pairs)} pairs too")
        names = [capsule.name for capsule in self.capsules]
        for i, capsule in enumerate(self.capsules):
            field = f"nullspace.self_collision.capsules[{i}]"
            if not capsule.name or capsule.name in names[:i]:
                raise ConfigError(f"{field}.name must be a unique non-empty name, got {capsule.name!r}")
            if not capsule.body:
                raise ConfigError(f"{field}.body must name a body, got {capsule.body!r}")
            require_finite_vector(capsule.a, f"{field}.a", size=3)
            require_finite_vector(capsule.b, f"{field}.b", size=3)
            require_nonnegative(capsule.radius, f"{field}.radius")
        for i, pair in enumerate(self.pairs):
            if len(pair) != 2 or pair[0] == pair[1] or any(name not in names for name in pair):
                raise ConfigError(f"nullspace.self_collision.pairs[{i}] must name two different "
                                  f"capsules, got {pair!r}")
        require_nonnegative(self.gain, "nullspace.self_collision.gain")
        require_positive(self.activation_distance, "nullspace.self_collision.activation_distance")
        require_positive(self.damping_ratio, "nullspace.self_collision.damping_ratio")


class CollisionSettings(Protocol):
    """What ``SelfCollisionAvoidance.from_config`` reads of impedance_config.NullspaceConfig,
    which imports this module."""

    self_collision: SelfCollisionConfig


# The capsules' body names are an array of this width, not a tuple: numba types a
# tuple by its length, so each count of capsules compiled the law's kernels anew.
BODY_NAME_WIDTH = 128


def body_names(names: list[str]) -> np.ndarray:
    """``names`` as the fixed-width array SelfCollisionAvoidance.bodies holds."""
    for c, name in enumerate(names):
        if len(name) > BODY_NAME_WIDTH:
            raise ConfigError(f"nullspace.self_collision.capsules[{c}].body must be at most "
                              f"{BODY_NAME_WIDTH} characters, got {len(name)}: {name!r}")
    return np.array(names, dtype=f"<U{BODY_NAME_WIDTH}").reshape(-1)


class SelfCollisionAvoidance(NamedTuple):
    """The task's settings; capsule c's ends are points 2c and 2c + 1 of the plant's
    collision points (``NullspaceState.points``)."""

    bodies: np.ndarray  # body name of each capsule (body_names)
    ends: np.ndarray  # (2 x capsules, 3): a then b of each capsule, body frames
    radii: np.ndarray  # per capsule (m)
    first: np.ndarray  # capsule index of each pair's first member
    second: np.ndarray  # and of its second
    gain: float  # k (N/m)
    activation: float  # d_0 (m)
    damping_ratio: float  # xi_n

    @classmethod
    def from_config(cls, model: RobotModel, nullspace: CollisionSettings
                    ) -> "SelfCollisionAvoidance":
        """From a RobotModel and a validated NullspaceConfig (impedance_config.py, which
        imports this module); the plant resolves the body names."""
        config = nullspace.self_collision
        capsules, pairs = resolved_capsules(config, model.config)
        names = [capsule.name for capsule in capsules]
        ends = [end for capsule in capsules for end in (capsule.a, capsule.b)]
        return cls(bodies=body_names([capsule.body for capsule in capsules]),
                   ends=np.array(ends, dtype=float).reshape((-1, 3)),
                   radii=np.array([capsule.radius for capsule in capsules], dtype=float),
                   first=np.array([names.index(pair[0]) for pair in pairs], dtype=int),
                   second=np.array([names.index(pair[1]) for pair in pairs], dtype=int),
                   gain=float(config.gain), activation=float(config.activation_distance),
                   damping_ratio=float(config.damping_ratio))

    def is_active(self) -> bool:
        return self.gain > 0 and self.first.size > 0

    def has_geometry(self) -> bool:
        """Whether there are pairs to measure (with the task on or off)."""
        return self.first.size > 0


def resolved_capsules(config: SelfCollisionConfig, robot: RobotConfig
                      ) -> tuple[list[CapsuleConfig], list[list[str]]]:
    """(capsules, pairs): the scenario's, or those fitted to the model (``from_model``)."""
    if not config.from_model:
        return config.capsules, config.pairs
    capsules, pairs = fitted_capsules(robot)
    return ([CapsuleConfig(c.name, c.body, list(c.a), list(c.b), c.radius) for c in capsules],
            [list(pair) for pair in pairs])


def pair_names(config: SelfCollisionConfig, robot: RobotConfig) -> list[str]:
    """"first-second" of every pair, in the task's order."""
    return [f"{first}-{second}" for first, second in resolved_capsules(config, robot)[1]]


def check_capsule_bodies(plant: MultibodyPlant, task: SelfCollisionAvoidance) -> None:
    """Raises a ConfigError naming a capsule whose body is not one of the plant's
    bodies with a moving joint to its parent."""
    moving = {plant.get_joint(index).child_body().name() for index in plant.GetJointIndices()
              if plant.get_joint(index).num_velocities() > 0}
    for c, name in enumerate(map(str, task.bodies)):
        if name not in moving:
            raise ConfigError(f"nullspace.self_collision.capsules[{c}].body: {name!r} is not a "
                              "body of the robot with a moving joint to its parent")


# A robot without capsules.
NO_COLLISION = SelfCollisionAvoidance(body_names([]), np.zeros((0, 3)), np.zeros(0),
                                      np.zeros(0, dtype=int), np.zeros(0, dtype=int), 0.0, 0.1, 0.7)


@jitable
def jacobians_over_independent(point_jacobians: np.ndarray, S: np.ndarray) -> np.ndarray:
    """The collision points' Jacobians over y from those over the plant's velocities
    (plant velocities = S yd); none without capsules."""
    if point_jacobians.shape[0] == 0:
        return zeros((0, S.shape[1]), point_jacobians)
    return times_sparse(point_jacobians, S)


@jitable
def _dot(u: np.ndarray, v: np.ndarray) -> object:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@jitable
def _unit_interval(value: object) -> object:
    if value < 0.0:
        return 0.0 * value
    if value > 1.0:
        return 0.0 * value + 1.0
    return value


@jitable
def segment_parameters(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray
                       ) -> tuple[object, object]:
    """(s, t) in [0, 1] of the closest points p1 + s (q1 - p1), p2 + t (q2 - p2) of
    two segments (Ericson, Real-Time Collision Detection, 5.1.9), in their scalar
    type; a segment of zero length is its point, parallel segments take s at p1's end."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    zero = 0.0 * a
    if a <= _POINT_LENGTH and e <= _POINT_LENGTH:
        return zero, zero
    if a <= _POINT_LENGTH:
        return zero, _unit_interval(f / e)
    c = _dot(d1, r)
    if e <= _POINT_LENGTH:
        return _unit_interval(-c / a), zero
    b = _dot(d1, d2)
    denominator = a * e - b * b
    s = zero
    if denominator > _PARALLEL * a * e:
        s = _unit_interval((b * f - c * e) / denominator)
    t = (b * s + f) / e
    if t < 0.0:
        return _unit_interval(-c / a), zero
    if t > 1.0:
        return _unit_interval((b - c) / a), zero + 1.0
    return s, t


@jitable
def pair_geometry(task: SelfCollisionAvoidance, points: np.ndarray, pair: int
                  ) -> tuple[object, object, object, np.ndarray]:
    """(d, s, t, c_a - c_b) of pair ``pair``: the distance between the capsules'
    surfaces (negative where they overlap), the closest points' segment parameters
    and the vector between them, from the collision points (world)."""
    i, j = task.first[pair], task.second[pair]
    p1, q1, p2, q2 = points[2 * i], points[2 * i + 1], points[2 * j], points[2 * j + 1]
    s, t = segment_parameters(p1, q1, p2, q2)
    between = (p1 + s * (q1 - p1)) - (p2 + t * (q2 - p2))
    return _dot(between, between) ** 0.5 - task.radii[i] - task.radii[j], s, t, between


@jitable
def pair_distances(task: SelfCollisionAvoidance, points: np.ndarray) -> np.ndarray:
    """The distance of every pair (m; negative: penetration), in the points' type."""
    distances = np.zeros(task.first.size) * points[0, 0]
    for pair in range(task.first.size):
        distances[pair] = pair_geometry(task, points, pair)[0]
    return distances


@jitable
def distance_gradient(task: SelfCollisionAvoidance, point_jacobians: np.ndarray, pair: int,
                      s: object, t: object, normal: np.ndarray) -> np.ndarray:
    """g = dd/dy = n^T (J_a - J_b): J_a = (1 - s) J_a1 + s J_a2 at the closest point of
    the first capsule, J_b likewise (rows 3k..3k+2 of ``point_jacobians`` are point k's)."""
    i, j = task.first[pair], task.second[pair]
    g = 0.0 * point_jacobians[0]
    for axis in range(3):
        row_a = (1.0 - s) * point_jacobians[6 * i + axis] + s * point_jacobians[6 * i + 3 + axis]
        row_b = (1.0 - t) * point_jacobians[6 * j + axis] + t * point_jacobians[6 * j + 3 + axis]
        g = g + normal[axis] * (row_a - row_b)
    return g


@jitable
def normal_inertia(g: np.ndarray, m_adm: np.ndarray, M_qq_inv: np.ndarray) -> float:
    """lambda_n = 1 / (g Mbar^-1 g^T) as a float (its derivatives multiply d', zero at
    rest), Mbar = diag(M_adm, M_qq) of eq. (20)."""
    nr = m_adm.shape[0]
    inner = g[:nr] @ (g[:nr] / m_adm) + g[nr:] @ (M_qq_inv @ g[nr:])
    return 1.0 / float_values(np.array([inner]))[0]


@nullspace_torque(SelfCollisionAvoidance)
def add_collision_torque(task: SelfCollisionAvoidance, state: NullspaceState, tau0: np.ndarray
                         ) -> np.ndarray:
    """g^T (k (d_0 - d) - d_n(d) d') for every pair closer than d_0."""
    if task.gain <= 0.0:
        return tau0
    for pair in range(task.first.size):
        d, s, t, between = pair_geometry(task, state.points, pair)
        if d < task.activation:
            length = _dot(between, between) ** 0.5
            if length > 0.0:  # axes that meet have no normal; measure zero
                g = distance_gradient(task, state.point_jacobians, pair, s, t, between / length)
                ramp = float_values(np.array([(task.activation - d) / task.activation]))[0]
                damping = 2.0 * task.damping_ratio * (
                    task.gain * normal_inertia(g, state.m_adm, state.M_qq_inv)) ** 0.5
                force = task.gain * (task.activation - d) - min(ramp, 1.0) * damping * (g @ state.yd)
                tau0 = tau0 + force * g
    return tau0


def collision_potential(task: SelfCollisionAvoidance, points: np.ndarray) -> float:
    """V = sum over the pairs of 1/2 k (d_0 - d)^2 below d_0 (J), as a float."""
    distances = float_values(pair_distances(task, points))
    inside = np.minimum(distances - task.activation, 0.0)
    return float(0.5 * task.gain * inside @ inside)
