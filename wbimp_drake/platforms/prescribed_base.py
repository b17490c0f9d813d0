"""The ideal and lag platforms as one float-only system: the base acceleration prescribed.

Both platform models of docs/architecture.md, section 3 choose the base force that
gives the plant's base a commanded acceleration ``a`` exactly, and let the plant's
forward dynamics find the rest. The simulation can skip that detour: with the base
acceleration known, the upper body's accelerations follow from the joint-space
equations alone,

    qdd = M_qq^-1 (tau_upper - h_q - M_qr a),   h = C v - tau_g - J^T F_push,

which is what the plant computes from the platform's force, without the platform's
and the plant's two extra solves. :class:`PrescribedBase` integrates the robot's
state x = (positions, velocities) with xdot = (v, a, qdd); it is the fast
simulation's stand-in for MultibodyPlant on these platforms (float only: the
scalar-convertible IdealPlatform and LagPlatform stay for Linearize).
"""

import numba
import numpy as np
from numba.extending import register_jitable

from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, ContinuousStateIndex, LeafSystem

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.ideal import ideal_acceleration
from wbimp_drake.platforms.lag import lag_acceleration, pade_delay
from wbimp_drake.robot.couplings import active_torque_map, coupling_force_matrix, coupling_offset_force
from wbimp_drake.common.small_linalg import cholesky_factor, cholesky_solve_factor
from wbimp_drake.common.jit_cache import compiled_from

compiled_from(__file__, ideal_acceleration, lag_acceleration, pade_delay)

PRESCRIBED_PLATFORMS = ("ideal", "lag")


def supports_prescribed_base(plant, model):
    """None if PrescribedBase can stand in for ``plant``, else the reason why not:
    it integrates qdot = v (describe_robot already refuses quaternion joints)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    probe = np.arange(1.0, model.num_velocities + 1)
    if not np.array_equal(plant.MapVelocityToQDot(context, probe), probe):
        return "a joint's position derivative is not its velocity"
    return None


def joint_damping(plant):
    """d with -d * v the plant's joint damping force (URDF ``<dynamics damping>``)."""
    d = np.zeros(plant.num_velocities())
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities():
            start = joint.velocity_start()
            d[start : start + joint.num_velocities()] = joint.default_damping_vector()
    return d


# The kernels are scalar loops: numba compiles them in a fraction of the time that
# np.linalg's would take (the cold start, with an empty cache, counts).


@numba.njit(cache=True)
def cholesky_solve(A, b):
    """x with A x = b for a symmetric positive definite A, by Cholesky (NaN if A is not:
    the run's monitor then stops it as not finite)."""
    L, positive_definite = cholesky_factor(A)
    if not positive_definite:
        return np.full(b.size, np.nan)
    return cholesky_solve_factor(L, b)


@numba.njit(cache=True)
def upper_body_acceleration(M, h, tau_upper, a, nr):
    """qdd = M_qq^-1 (tau_upper - h_q - M_qr a): the upper body's accelerations when
    the base accelerates with ``a`` (what the plant's forward dynamics give with the
    platform's force f_r of platforms/base_force.py)."""
    n = tau_upper.size
    rhs = np.empty(n)
    for i in range(n):
        total = tau_upper[i] - h[nr + i]
        for j in range(nr):
            total -= M[nr + i, j] * a[j]
        rhs[i] = total
    return cholesky_solve(M[nr:, nr:], rhs)


@numba.njit(cache=True)
def upper_body_force(E, tau_q, G, g0, x, coupled):
    """E tau_q + G x + g0: the controlled joints' torques on the plant's upper-body
    coordinates, plus (``coupled``) the coupling mechanism's force (robot/couplings.py)."""
    force = np.zeros(E.shape[0])
    for i in range(E.shape[0]):
        for j in range(tau_q.size):
            force[i] += E[i, j] * tau_q[j]
        if coupled:
            force[i] += g0[i]
            for j in range(x.size):
                force[i] += G[i, j] * x[j]
    return force


# The platforms' own laws (platforms/ideal.py, platforms/lag.py), compiled from their source.
_ideal_acceleration = register_jitable(ideal_acceleration)
_lag_acceleration = register_jitable(lag_acceleration)
_pade_delay = register_jitable(pade_delay)


@numba.njit(cache=True)
def prescribed_derivatives(x, M, bias, gravity, push, tau_q, admittance, settings):
    """xdot = (v, a, qdd, w') of PrescribedBase at x = (plant state, w), with h = C v -
    tau_g + d * v - J^T F_push from the plant's bias term, gravity forces and the
    push's generalized force: a from the ideal platform's law (``gains`` = (kp, kd))
    or the lag platform's (``gains`` = (bandwidth,), with the Pade state w after the
    plant state when ``delay`` > 0). ``settings``: (E, G, g0, coupled, ideal, gains,
    delay, d, (n_r, positions, plant state))."""
    E, G, g0, coupled, ideal, gains, delay, damping, sizes = settings
    nr, npos, n = sizes
    r, rd = x[:nr], x[npos:npos + nr]
    r_des, rd_des, rdd_des = admittance[:nr], admittance[nr:2 * nr], admittance[2 * nr:]
    if ideal:
        a = _ideal_acceleration(r, rd, r_des, rd_des, rdd_des, gains[0], gains[1])
        w_dot = x[n:] * 0.0
    else:
        w_dot, rd_cmd = _pade_delay(rd_des, x[n:], delay)
        a = _lag_acceleration(rd, rd_cmd, gains[0])
    # h = C v - tau_g + d v - J^T F_push: the plant's M vdot + h = tau_applied, d v its damping.
    h = bias - gravity + damping * x[npos:n] - push
    qdd = upper_body_acceleration(M, h, upper_body_force(E, tau_q, G, g0, x[:n], coupled), a, nr)
    result = np.empty(x.size)
    result[:npos] = x[npos:n]
    result[npos:npos + nr] = a
    result[npos + nr:n] = qdd
    result[n:] = w_dot
    return result


class RigidBodyTerms:
    """M, C v and tau_g of the plant at one state x (and x itself, if given): M vdot +
    C v = tau_g + tau_applied."""

    __slots__ = ("M", "Cv", "g", "x", "plant_context")

    def __init__(self, M, Cv, g, x=None, plant_context=None):
        # PrescribedBase's: the plant context it computes the terms in.
        self.plant_context = plant_context
        self.update(M, Cv, g, x)

    def update(self, M, Cv, g, x=None):
        """Holds the terms of another state."""
        self.M, self.Cv, self.g, self.x = M, Cv, g, x


class PrescribedBase(LeafSystem):
    """The robot's dynamics with the base acceleration of the ideal or lag platform.

    .. pydrake_system::

        name: PrescribedBase
        input_ports:
        - tau_q
        - admittance
        - push_force (optional)
        output_ports:
        - state
        - rigid_body_terms

    ``tau_q`` are the controlled joints' torques; the coupling mechanism's force
    G x + g0 (robot.couplings) is added here. ``admittance`` is (r_des, rd_des, rdd_des).
    ``push_force`` (N, world frame) acts at the TCP. ``state`` is the plant's
    (positions, velocities), laid out as MultibodyPlant's; a lag platform with a delay
    also integrates its Pade state w after them. ``rigid_body_terms`` is M, C v and
    tau_g at the state (a RigidBodyTerms), computed once per state for the
    derivatives, the kinetic energy and a controller sampled at that state.

    For the simulation loop the system answers the few MultibodyPlant calls it makes
    on a plant (``SetPositions``, ``GetPositionsAndVelocities``, ``EvalKineticEnergy``,
    ``get_state_output_port``), on this system's own context.

    Args:
        robot_plants: the robot (RobotPlants); its merged plant (welded groups as one
            body, robot/merged_welds.py) does the dynamics.
        platform: the scenario's PlatformConfig, kind "ideal" or "lag".
        pushed: whether ``push_force`` will be connected (else it is never read).
    """

    def __init__(self, robot_plants, platform, pushed=False):
        super().__init__()
        if platform.kind not in PRESCRIBED_PLATFORMS:
            raise ConfigError(f"platform.kind {platform.kind!r} has no prescribed base")
        model = robot_plants.model
        self._plant = robot_plants.merged_plant  # the same dynamics, fewer bodies
        self._kind = platform.kind
        self._nr, self._npos, self._nv = model.num_base, model.num_positions, model.num_velocities
        self._n = model.num_states
        coupled = model.has_couplings()
        settings = getattr(platform, platform.kind)
        settings.validate()
        if self._kind == "ideal":
            gains, delay = np.array([settings.kp, settings.kd], dtype=float), 0.0
        else:
            gains, delay = np.array([settings.bandwidth], dtype=float), float(settings.delay)
        # prescribed_derivatives' fixed arguments.
        self._settings = (
            active_torque_map(model),
            coupling_force_matrix(model) if coupled else np.zeros((0, self._n)),
            coupling_offset_force(model) if coupled else np.zeros(0), coupled,
            self._kind == "ideal", gains, delay, joint_damping(self._plant),
            (self._nr, self._npos, self._n),
        )
        self._pushed = bool(pushed)
        self._no_push = np.zeros(self._nv)
        num_extra = self._nr if delay > 0 else 0
        tcp = self._plant.GetFrameByName(model.tcp_frame)
        self._tcp_body_frame = tcp.body().body_frame()
        self._p_BoTo_B = tcp.GetFixedPoseInBodyFrame().translation()
        initial = np.concatenate([model.posture, np.zeros(self._nv + num_extra)])
        self.DeclareContinuousState(BasicVector(initial), self._npos, self._nv, num_extra)
        self._tau_q = self.DeclareVectorInputPort("tau_q", model.num_upper)
        self._admittance = self.DeclareVectorInputPort("admittance", 3 * self._nr)
        self._push_force = self.DeclareVectorInputPort("push_force", 3)
        if num_extra:
            self._state = self.DeclareVectorOutputPort(
                "state", self._n, self._calc_state, prerequisites_of_calc={self.xc_ticket()}
            )
        else:  # the continuous state is the plant state: copied in C++
            self._state = self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
        # The plant context at the state lives in the terms' value, the output port's
        # cache entry (STYLE.md), so that one Python call per state loads and reads it.
        self._terms = self.DeclareAbstractOutputPort(
            "rigid_body_terms",
            lambda: AbstractValue.Make(RigidBodyTerms(
                None, None, None, plant_context=self._plant.CreateDefaultContext())),
            self._calc_terms, prerequisites_of_calc={self.xc_ticket()},
        )

    def get_tau_q_input_port(self):
        return self._tau_q

    def get_admittance_input_port(self):
        return self._admittance

    def get_push_force_input_port(self):
        return self._push_force

    def get_state_output_port(self):
        return self._state

    def get_rigid_body_terms_output_port(self):
        return self._terms

    # --- the plant calls of the simulation loop, on this system's context --------

    def SetPositions(self, context, q):
        x = context.get_mutable_continuous_state_vector()
        x.SetFromVector(np.concatenate([np.asarray(q, dtype=float), x.CopyToVector()[self._npos :]]))

    def GetPositionsAndVelocities(self, context):
        return context.get_continuous_state_vector().CopyToVector()[: self._n]

    def EvalKineticEnergy(self, context):
        # The plant's, from the kinematics the terms left in their plant context.
        return self._plant.EvalKineticEnergy(self._terms.Eval(context).plant_context)

    # --- dynamics ------------------------------------------------------------------

    def _calc_state(self, context, output):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[: self._n])

    def _calc_terms(self, context, value):
        plant, terms = self._plant, value.get_mutable_value()
        x = context.get_continuous_state_vector().CopyToVector()
        pc = terms.plant_context
        plant.SetPositionsAndVelocities(pc, x[: self._n])
        terms.update(plant.CalcMassMatrix(pc), plant.CalcBiasTerm(pc),
                     plant.CalcGravityGeneralizedForces(pc), x)

    def _push_generalized_force(self, context):
        """J^T F of the push at the TCP at the state (zero while nobody pushes)."""
        force = self._push_force.Eval(context)
        if not np.any(force):
            return self._no_push
        world = self._plant.world_frame()
        J = self._plant.CalcJacobianSpatialVelocity(
            self._terms.Eval(context).plant_context, JacobianWrtVariable.kV, self._tcp_body_frame,
            self._p_BoTo_B, world, world,
        )
        return J[3:].T @ force

    def DoCalcTimeDerivatives(self, context, derivatives):
        terms = self._terms.Eval(context)  # with the state x it was computed at
        push = self._push_generalized_force(context) if self._pushed else self._no_push
        derivatives.SetFromVector(prescribed_derivatives(
            terms.x, terms.M, terms.Cv, terms.g, push, self._tau_q.Eval(context),
            self._admittance.Eval(context), self._settings))
