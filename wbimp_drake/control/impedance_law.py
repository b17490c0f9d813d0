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

from collections.abc import Callable

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable

from wbimp_drake.common import complex_step
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.impedance_numerics import (
    PlantTerms,
    RobotAtState,
    coupling_and_gravity_over_q,
    manipulability,
    over_independent,
)

# Step of the central differences of the manipulability (rad).
MANIPULABILITY_STEP = 1e-6

# The gradient argument of a step kernel that says "not known yet".
UNKNOWN_GRADIENT = np.empty(0)


def tcp_pose(plant, plant_context, tcp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_WT, R_WT, quaternion w x y z) of the TCP frame."""
    X_WT = tcp.CalcPoseInWorld(plant_context)
    rotation = X_WT.rotation()
    return X_WT.translation(), rotation.matrix(), rotation.ToQuaternion().wxyz()


def plant_tcp_jacobian(plant, plant_context, tcp) -> np.ndarray:
    """The TCP's spatial-velocity Jacobian over all of the plant's velocities."""
    world = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world
    )


def plant_terms(plant, plant_context, context_without_base, tcp, rigid_body_terms=None
                ) -> PlantTerms:
    """The PlantTerms a step kernel reads, from two plant contexts at one state.

    ``context_without_base`` is at the same state with the base velocities zeroed
    (``state_without_base_velocity``): C_qr rd is the bias term at (q, v) less the
    one there, so no context is changed and restored here. The TCP depends on the
    positions only, which it holds too. ``rigid_body_terms``: M, C v and tau_g at the
    state (a platforms.prescribed_base.RigidBodyTerms) where another system has them.
    """
    p_WT, R_WT, quaternion = tcp_pose(plant, context_without_base, tcp)
    J = plant_tcp_jacobian(plant, context_without_base, tcp)
    if rigid_body_terms is None:
        M, bias, gravity = (plant.CalcMassMatrix(plant_context), plant.CalcBiasTerm(plant_context),
                            plant.CalcGravityGeneralizedForces(plant_context))
    else:
        M, bias, gravity = rigid_body_terms.M, rigid_body_terms.Cv, rigid_body_terms.g
    # Writable C-ordered arrays, whatever the plant returns: one signature for numba.
    return PlantTerms(np.array(p_WT), np.ascontiguousarray(R_WT), quaternion,
                      np.ascontiguousarray(J), np.ascontiguousarray(M), bias,
                      plant.CalcBiasTerm(context_without_base), gravity)


def evaluate_step(kernel: Callable, gradient_of: Callable[[], np.ndarray], *arguments):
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
                              *arguments) -> tuple:
    """``evaluate_step`` for AutoDiffXd arguments through the compiled ``kernel``: its
    result with a complex_step.Tangent (values, derivatives) for each array.

    The gradient protocol is decided on a float evaluation at the values; the
    derivatives then come from one complex-step evaluation per direction, with the
    gradient's own (AutoDiffXd, from the plant) where the avoidance acts.
    """
    tangents = complex_step.tangents_of(arguments)
    _, shortfall = kernel(UNKNOWN_GRADIENT, *complex_step.values_of(tangents))
    gradient = gradient_of() if shortfall > 0 else complex_step.tangent_of(np.empty(0, object))
    result, _ = complex_step.derivatives_call(kernel, gradient, *tangents)
    return result


def evaluate_robot(plant, plant_context, tcp, setup: ImpedanceLawSetup) -> RobotAtState:
    """The TCP pose, its Jacobian over y and the mass matrix over y (a RobotAtState)."""
    p_WT, R_WT, quaternion = tcp_pose(plant, plant_context, tcp)
    J, M = over_independent(plant_tcp_jacobian(plant, plant_context, tcp),
                            plant.CalcMassMatrix(plant_context), setup.S, setup.has_couplings)
    return RobotAtState(p_WT=np.array(p_WT), R_WT=np.ascontiguousarray(R_WT),
                        quaternion=quaternion, J=np.ascontiguousarray(J), M=np.ascontiguousarray(M))


def coupling_and_gravity(plant, plant_context, context_without_base, setup: ImpedanceLawSetup
                         ) -> tuple[np.ndarray, np.ndarray]:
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


def manipulability_gradient(plant, scratch_context, q: np.ndarray, tcp, setup: ImpedanceLawSetup,
                            step: float = MANIPULABILITY_STEP) -> np.ndarray:
    """d m / d q_arm by central differences at the plant positions q.

    Works in ``scratch_context``, a plant context of its own (only its positions are
    set, the velocities do not matter), so the context of the step stays as it is.
    """
    avoidance = setup.avoidance
    gradient = []
    for column in avoidance.arm_columns:
        values = []
        for sign in (1.0, -1.0):
            shifted = q.copy()
            shifted[column] = shifted[column] + sign * step
            plant.SetPositions(scratch_context, shifted)
            J = plant_tcp_jacobian(plant, scratch_context, tcp) @ setup.S
            values.append(manipulability(J, avoidance.arm))
        gradient.append((values[0] - values[1]) / (2 * step))
    return np.array(gradient)
