"""The whole-body impedance law, eqs. (11)-(17) and (20): plant evaluations and one call protocol.

- **Plant evaluations** (``plant_terms``, ``evaluate_robot``, ``coupling_and_gravity``,
  ``manipulability_gradient``) read a MultibodyPlant at a state held in a plant
  context the caller owns: the TCP pose and Jacobian, M, the bias terms and gravity,
  once per control step.
- **Numerics** (control/impedance_numerics.py) are functions of numpy arrays,
  numbers and NamedTuples only, for float arrays and object arrays of AutoDiffXd
  (Linearize) alike; numba compiles them for the float path from the same source.
- ``evaluate_step`` calls a step kernel (``step_terms`` or ``commands_kernel``) and,
  where the singularity avoidance acts, calls it again with the manipulability
  gradient, which only the plant can give; ``evaluate_step_derivatives`` does so
  for AutoDiffXd arguments through the compiled kernel (common/complex_step.py).

Coordinates are the robot's independent ones, y = (r, q); ``ImpedanceLawSetup``
(control/impedance_config.py) holds the indices and gains fixed by the
configuration. Section numbers refer to the paper; the math map is in
docs/architecture.md.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import numpy as np

from pydrake.multibody.plant import MultibodyPlant, MultibodyPlant_
from pydrake.multibody.tree import Frame_, JacobianWrtVariable
from pydrake.systems.framework import Context, Context_

from wbimp_drake.common import complex_step
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.impedance_numerics import (
    NO_JACOBIANS,
    NO_POINTS,
    Gains,
    PlantTerms,
    RobotAtState,
    StepTerms,
    coupling_and_gravity_over_q,
    over_independent,
)
from wbimp_drake.control.manipulability import MANIPULABILITY_DIFFERENCES
from wbimp_drake.control.self_collision import SelfCollisionAvoidance, jacobians_over_independent

# Step of the central differences of the manipulability (rad).
MANIPULABILITY_STEP = 1e-6

# The gradient argument of a step kernel that says "not known yet".
UNKNOWN_GRADIENT = np.empty(0)

# How the AutoDiffXd controller (Linearize) evaluates the law: "complex_step", the
# compiled kernels with complex-step derivatives (common/complex_step.py), or
# "object_arrays", the same functions in numpy on arrays of AutoDiffXd.
AUTODIFF_LAWS = ("complex_step", "object_arrays")
_AUTODIFF_LAW = ["complex_step"]


@contextlib.contextmanager
def autodiff_law(kind: str) -> Iterator[None]:
    """Within the block, AutoDiffXd controllers built (as Linearize converts a
    Diagram) evaluate the law by ``kind``, one of AUTODIFF_LAWS (for comparisons)."""
    if kind not in AUTODIFF_LAWS:
        raise ValueError(f"autodiff_law must be one of {', '.join(AUTODIFF_LAWS)}, got {kind!r}")
    previous, _AUTODIFF_LAW[0] = _AUTODIFF_LAW[0], kind
    try:
        yield
    finally:
        _AUTODIFF_LAW[0] = previous


def autodiff_law_in_effect() -> str:
    """The AUTODIFF_LAWS entry that AutoDiffXd controllers built now take."""
    return _AUTODIFF_LAW[0]


def tcp_pose(plant: MultibodyPlant_, plant_context: Context_, tcp: Frame_
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_WT, R_WT, quaternion w x y z) of the TCP frame."""
    X_WT = tcp.CalcPoseInWorld(plant_context)
    rotation = X_WT.rotation()
    return X_WT.translation(), rotation.matrix(), rotation.ToQuaternion().wxyz()


def plant_tcp_jacobian(plant: MultibodyPlant_, plant_context: Context_, tcp: Frame_) -> np.ndarray:
    """The TCP's spatial-velocity Jacobian over all of the plant's velocities."""
    world = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world
    )


def collision_points(plant: MultibodyPlant, plant_context: Context, task: SelfCollisionAvoidance
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(points, Jacobians): each capsule's two ends in the world (2 per capsule, 3
    columns) and their translational Jacobians over the plant's velocities (3 rows
    per point), for control/self_collision.py."""
    if not task.is_active():
        return NO_POINTS, np.zeros((0, plant.num_velocities()))
    world = plant.world_frame()
    points, jacobians = [], []
    for c, name in enumerate(task.bodies):
        frame = plant.GetBodyByName(name).body_frame()
        ends = np.ascontiguousarray(task.ends[2 * c : 2 * c + 2].T)
        points.append(plant.CalcPointsPositions(plant_context, frame, ends, world).T)
        jacobians.append(plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, frame, ends, world, world))
    return np.ascontiguousarray(np.vstack(points)), np.ascontiguousarray(np.vstack(jacobians))


class RigidBodyTerms:
    """M, C v and tau_g of the plant at one state x (and x itself, if given): M vdot +
    C v = tau_g + tau_applied; what ``plant_terms`` takes from a system that computed
    them (platforms/prescribed_base.py)."""

    __slots__ = ("M", "Cv", "g", "x", "plant_context")

    def __init__(self, M: np.ndarray, Cv: np.ndarray, g: np.ndarray, x: np.ndarray | None = None,
                 plant_context: Context | None = None) -> None:
        # PrescribedBase's: the plant context it computes the terms in.
        self.plant_context = plant_context
        self.update(M, Cv, g, x)

    def update(self, M: np.ndarray, Cv: np.ndarray, g: np.ndarray, x: np.ndarray | None = None) -> None:
        """Holds the terms of another state."""
        self.M, self.Cv, self.g, self.x = M, Cv, g, x


def plant_terms(plant: MultibodyPlant_, plant_context: Context_, context_without_base: Context_,
                tcp: Frame_, rigid_body_terms: RigidBodyTerms | None = None,
                collision: SelfCollisionAvoidance | None = None) -> PlantTerms:
    """The PlantTerms a step kernel reads, from two plant contexts at one state.

    ``context_without_base`` is at the same state with the base velocities zeroed
    (``state_without_base_velocity``): C_qr rd is the bias term at (q, v) less the
    one there, so no context is changed and restored here. The TCP depends on the
    positions only, which it holds too. ``rigid_body_terms``: M, C v and tau_g at the
    state (a RigidBodyTerms) where another system has them.
    ``collision``: the self-collision task whose capsules' points it adds.
    """
    p_WT, R_WT, quaternion = tcp_pose(plant, context_without_base, tcp)
    J = plant_tcp_jacobian(plant, context_without_base, tcp)
    if rigid_body_terms is None:
        M, bias, gravity = (plant.CalcMassMatrix(plant_context), plant.CalcBiasTerm(plant_context),
                            plant.CalcGravityGeneralizedForces(plant_context))
    else:
        M, bias, gravity = rigid_body_terms.M, rigid_body_terms.Cv, rigid_body_terms.g
    # Writable C-ordered arrays, whatever the plant returns: one signature for numba.
    points = (NO_POINTS, NO_JACOBIANS) if collision is None else collision_points(
        plant, context_without_base, collision)
    return PlantTerms(np.array(p_WT), np.ascontiguousarray(R_WT), quaternion,
                      np.ascontiguousarray(J), np.ascontiguousarray(M), bias,
                      plant.CalcBiasTerm(context_without_base), gravity, *points)


def evaluate_step(kernel: Callable, gradient_of: Callable[[], np.ndarray],
                  *arguments: PlantTerms | np.ndarray | Gains | ImpedanceLawSetup | float
                  ) -> StepTerms | np.ndarray:
    """``kernel(gradient, *arguments)``'s result under the gradient protocol.

    A step kernel (impedance_numerics.step_terms or commands_kernel) returns
    (result, m_0 - m); called with UNKNOWN_GRADIENT where the singularity avoidance
    acts (m_0 - m > 0), its result is empty, and it is called again with
    ``gradient_of()``, dm/dq_arm from the plant (``manipulability_gradient``).
    """
    result, shortfall = kernel(UNKNOWN_GRADIENT, *arguments)
    if shortfall > 0:
        result, _ = kernel(gradient_of(), *arguments)
    return result


def evaluate_step_derivatives(kernel: Callable, gradient_of: Callable[[], np.ndarray],
                              *arguments: PlantTerms | np.ndarray | Gains | ImpedanceLawSetup | float
                              ) -> tuple:
    """``evaluate_step`` for AutoDiffXd arguments through the compiled ``kernel``: its
    result with a complex_step.Tangent (values, derivatives) for each array.

    The gradient protocol is decided on a float evaluation at the values; the
    derivatives then come from one complex-step evaluation per direction, with the
    gradient's own (AutoDiffXd, from the plant) where the avoidance acts.
    """
    # One walk of the arguments, the gradient's slot first (empty: "not known").
    leaves, rebuild = complex_step.split((_NO_GRADIENT, *arguments))
    _, shortfall = kernel(*rebuild([leaf.value for leaf in leaves]))
    if shortfall > 0:
        leaves[0] = complex_step.tangent_of(gradient_of())
    result, _ = complex_step.derivatives_of(kernel, leaves, rebuild)
    return result


_NO_GRADIENT = complex_step.Tangent(UNKNOWN_GRADIENT, np.zeros((0, 0)))


class PlantTangents:
    """The PlantTerms of the complex-step path as complex_step.Tangents (its float
    placeholders too: complex in the kernel) and the state they are at, also a
    Tangent. ``update`` keeps them while the state is the same to the bit, values and
    derivatives: every Linearize of a sweep at one rest state reads the plant once."""

    __slots__ = ("state", "terms")

    def __init__(self) -> None:
        self.state: complex_step.Tangent | None = None
        self.terms: PlantTerms | None = None

    def update(self, x: np.ndarray, plant_terms_of: Callable[[], PlantTerms]) -> None:
        """Holds the terms at the AutoDiffXd state x (``plant_terms_of()`` unless held)."""
        state = complex_step.tangent_of(x)
        if self.state is not None and complex_step.equal(self.state, state):
            return
        terms = complex_step.constants_as_tangents(plant_terms_of())
        self.state, self.terms = state, complex_step.tangents_of(terms)


def evaluate_robot(plant: MultibodyPlant_, plant_context: Context_, tcp: Frame_,
                   setup: ImpedanceLawSetup) -> RobotAtState:
    """The TCP pose, its Jacobian over y and the mass matrix over y (a RobotAtState)."""
    p_WT, R_WT, quaternion = tcp_pose(plant, plant_context, tcp)
    J, M = over_independent(plant_tcp_jacobian(plant, plant_context, tcp),
                            plant.CalcMassMatrix(plant_context), setup.S, setup.has_couplings)
    points, jacobians = collision_points(plant, plant_context, setup.collision)
    return RobotAtState(p_WT=np.array(p_WT), R_WT=np.ascontiguousarray(R_WT),
                        quaternion=quaternion, J=np.ascontiguousarray(J), M=np.ascontiguousarray(M),
                        points=points, point_jacobians=jacobians_over_independent(jacobians, setup.S))


def coupling_and_gravity(plant: MultibodyPlant_, plant_context: Context_,
                         context_without_base: Context_, setup: ImpedanceLawSetup) -> tuple[np.ndarray, np.ndarray]:
    """(C_qr rd, g_q) over q: the part of the upper body's Coriolis and centrifugal
    force that vanishes with rd = 0 (see ``plant_terms``), and gravity."""
    return coupling_and_gravity_over_q(
        setup.S, plant.CalcBiasTerm(plant_context), plant.CalcBiasTerm(context_without_base),
        plant.CalcGravityGeneralizedForces(plant_context), setup.nr)


def state_without_base_velocity(x: np.ndarray, num_positions: int, num_base: int) -> np.ndarray:
    """The plant state x with the base velocities zeroed (for ``plant_terms``)."""
    x = np.array(x)
    x[num_positions : num_positions + num_base] = 0.0 * x[num_positions : num_positions + num_base]
    return x


def manipulability_gradient(plant: MultibodyPlant_, scratch_context: Context_, q: np.ndarray,
                            tcp: Frame_, setup: ImpedanceLawSetup,
                            step: float = MANIPULABILITY_STEP) -> np.ndarray:
    """d m / d q_arm by central differences at the plant positions q.

    Works in ``scratch_context``, a plant context of its own (only its positions are
    set, the velocities do not matter), so the context of the step stays as it is.
    """
    avoidance = setup.avoidance
    jacobians = []
    for column in avoidance.arm_columns:
        for sign in (1.0, -1.0):
            shifted = q.copy()
            shifted[column] = shifted[column] + sign * step
            plant.SetPositions(scratch_context, shifted)
            jacobians.append(plant_tcp_jacobian(plant, scratch_context, tcp))
    # Compiled for floats: 2 determinants per arm joint at every step where the
    # avoidance acts (most of E2's and E3's).
    differences = MANIPULABILITY_DIFFERENCES(q.dtype != object)
    return differences(np.array(jacobians), setup.S, avoidance.arm, step)
