"""A platform kind's float-only variant that prescribes the base acceleration.

The ideal and lag platforms of docs/architecture.md, section 3 choose the base force that
gives the plant's base a commanded acceleration ``a`` exactly, and let the plant's
forward dynamics find the rest. The simulation can skip that detour: with the base
acceleration known, the upper body's accelerations follow from the joint-space
equations alone,

    qdd = M_qq^-1 (tau_upper - h_q - M_qr a),   h = C v - tau_g - J^T F_push,

which is what the plant computes from the platform's force, without the platform's
and the plant's two extra solves. :class:`PrescribedBase` integrates the robot's
state x = (positions, velocities) with xdot = (v, a, qdd), a from the kind's
PrescribedLaw; a kind declares it as its FastVariant with ``prescribed_variant``
(float only: the kind's scalar-convertible system stays for Linearize).
"""

import functools
import typing

import numpy as np
import numpy.typing as npt

from pydrake.common.value import AbstractValue
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import (
    BasicVector,
    Context,
    ContinuousState,
    ContinuousStateIndex,
    DiagramBuilder,
    InputPort,
    LeafSystem,
    OutputPort,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from wbimp_drake.control.impedance_law import RigidBodyTerms
from wbimp_drake.platforms.ports import BodyPorts, FastVariant
from wbimp_drake.robot.couplings import active_torque_map, coupling_force_matrix, coupling_offset_force
from wbimp_drake.robot.config import RobotModel
from wbimp_drake.robot.model import RobotPlants, add_robot
from wbimp_drake.common.small_linalg import cholesky_factor, cholesky_solve_factor
from wbimp_drake.common.jit import kernel
from wbimp_drake.common.jit_cache import compiled_from

compiled_from(__file__)  # the kinds' laws (ideal.py, lag.py) register their own files


class PrescribedLaw(typing.NamedTuple):
    """A platform kind's base acceleration, as PrescribedBase integrates it.

    Attributes:
        acceleration: ``acceleration(r, rd, references, w, gains) -> (a, w')``, numba
            compilable: the commanded base acceleration a and the derivative of the
            platform's own state w, from the base's r and rd, the admittance's
            references (r_des, rd_des, rdd_des) and ``gains``.
        gains: the law's numbers (the kind's settings).
        states_per_axis: the size of w per base axis (0 for none).
    """

    acceleration: typing.Callable
    gains: np.ndarray
    states_per_axis: int


def supports_prescribed_base(plant: MultibodyPlant, model: RobotModel) -> typing.Optional[str]:
    """None if PrescribedBase can stand in for ``plant``, else the reason why not:
    it integrates qdot = v (describe_robot already refuses quaternion joints)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    probe = np.arange(1.0, model.num_velocities + 1)
    if not np.array_equal(plant.MapVelocityToQDot(context, probe), probe):
        return "a joint's position derivative is not its velocity"
    return None


def joint_damping(plant: MultibodyPlant) -> np.ndarray:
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


@kernel
def cholesky_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for a symmetric positive definite A, by Cholesky (NaN if A is not:
    the run's monitor then stops it as not finite)."""
    L, positive_definite = cholesky_factor(A)
    if not positive_definite:
        return np.full(b.size, np.nan)
    return cholesky_solve_factor(L, b)


@kernel
def upper_body_acceleration(M: np.ndarray, h: np.ndarray, tau_upper: np.ndarray, a: np.ndarray,
                            nr: int) -> np.ndarray:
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


@kernel
def upper_body_force(E: np.ndarray, tau_q: np.ndarray, G: np.ndarray, g0: np.ndarray,
                     x: np.ndarray, coupled: bool) -> np.ndarray:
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


class PrescribedSettings(typing.NamedTuple):
    """prescribed_derivatives' fixed arguments: the coupling map (E, G, g0, coupled:
    robot/couplings.py), the joint damping d and the sizes (n_r, positions, plant state)."""

    E: np.ndarray
    G: np.ndarray
    g0: np.ndarray
    coupled: bool
    damping: np.ndarray
    num_base: int
    num_positions: int
    num_states: int


@kernel
def prescribed_derivatives(x: np.ndarray, M: np.ndarray, bias: np.ndarray, gravity: np.ndarray,
                           push: np.ndarray, tau_q: np.ndarray, a: np.ndarray, w_dot: np.ndarray,
                           settings: PrescribedSettings) -> np.ndarray:
    """xdot = (v, a, qdd, w') of PrescribedBase at x = (plant state, w), with h = C v -
    tau_g + d * v - J^T F_push from the plant's bias term, gravity forces and the
    push's generalized force, a the base acceleration and w' the derivative of the
    platform's state (a PrescribedLaw's)."""
    nr, npos, n = settings.num_base, settings.num_positions, settings.num_states
    # h = C v - tau_g + d v - J^T F_push: the plant's M vdot + h = tau_applied, d v its damping.
    h = bias - gravity + settings.damping * x[npos:n] - push
    force = upper_body_force(settings.E, tau_q, settings.G, settings.g0, x[:n], settings.coupled)
    qdd = upper_body_acceleration(M, h, force, a, nr)
    result = np.empty(x.size)
    result[:npos] = x[npos:n]
    result[npos:npos + nr] = a
    result[npos + nr:n] = qdd
    result[n:] = w_dot
    return result


@functools.cache
def compiled_law(acceleration: typing.Callable) -> typing.Callable:
    """A PrescribedLaw's acceleration, compiled (once per function)."""
    return kernel(acceleration)


class PrescribedBase(LeafSystem):
    """The robot's dynamics with the base acceleration a platform kind's law prescribes.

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
    (positions, velocities), laid out as MultibodyPlant's; a law with a state of
    its own (the lag platform's Pade delay) integrates it after them.
    ``rigid_body_terms`` is M, C v and tau_g at the state (a RigidBodyTerms),
    computed once per state for the derivatives, the kinetic energy and a
    controller sampled at that state.

    Args:
        robot_plants: the robot (RobotPlants); its merged plant (welded groups as one
            body, robot/merged_welds.py) does the dynamics.
        law: the platform kind's PrescribedLaw.
        pushed: whether ``push_force`` will be connected (else it is never read).
    """

    def __init__(self, robot_plants: RobotPlants, law: PrescribedLaw, pushed: bool = False):
        super().__init__()
        model = robot_plants.model
        self._plant = robot_plants.merged_plant  # the same dynamics, fewer bodies
        self._nr, self._npos, self._nv = model.num_base, model.num_positions, model.num_velocities
        self._n = model.num_states
        coupled = model.has_couplings()
        self._acceleration = compiled_law(law.acceleration)
        self._gains = np.asarray(law.gains, dtype=float)
        self._settings = PrescribedSettings(
            active_torque_map(model),
            coupling_force_matrix(model) if coupled else np.zeros((0, self._n)),
            coupling_offset_force(model) if coupled else np.zeros(0), coupled,
            joint_damping(self._plant), self._nr, self._npos, self._n,
        )
        self._pushed = bool(pushed)
        self._no_push = np.zeros(self._nv)
        num_extra = int(law.states_per_axis) * self._nr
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
        # cache entry, so that one Python call per state loads and reads it.
        self._terms = self.DeclareAbstractOutputPort(
            "rigid_body_terms",
            lambda: AbstractValue.Make(RigidBodyTerms(
                None, None, None, plant_context=self._plant.CreateDefaultContext())),
            self._calc_terms, prerequisites_of_calc={self.xc_ticket()},
        )

    def get_tau_q_input_port(self) -> InputPort:
        return self._tau_q

    def get_admittance_input_port(self) -> InputPort:
        return self._admittance

    def get_push_force_input_port(self) -> InputPort:
        return self._push_force

    def get_state_output_port(self) -> OutputPort:
        return self._state

    def get_rigid_body_terms_output_port(self) -> OutputPort:
        return self._terms

    # --- the state, as BodyPorts hands it out ---------------------------------------

    def set_positions(self, context: Context, q: npt.ArrayLike) -> None:
        """Sets the robot's positions in this system's ``context``, velocities kept."""
        x = context.get_mutable_continuous_state_vector()
        x.SetFromVector(np.concatenate([np.asarray(q, dtype=float), x.CopyToVector()[self._npos :]]))

    def positions_and_velocities(self, context: Context) -> np.ndarray:
        return context.get_continuous_state_vector().CopyToVector()[: self._n]

    def kinetic_energy(self, context: Context) -> float:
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

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        terms = self._terms.Eval(context)  # with the state x it was computed at
        push = self._push_generalized_force(context) if self._pushed else self._no_push
        x, nr, npos, n = terms.x, self._nr, self._npos, self._n
        a, w_dot = self._acceleration(
            x[:nr], x[npos:npos + nr], self._admittance.Eval(context), x[n:], self._gains)
        derivatives.SetFromVector(prescribed_derivatives(
            x, terms.M, terms.Cv, terms.g, push, self._tau_q.Eval(context), a, w_dot,
            self._settings))


def add_prescribed_body(builder: DiagramBuilder, *, law: PrescribedLaw, robot_plants: RobotPlants,
                        pushed: bool, visualized: bool) -> BodyPorts:
    """Adds a PrescribedBase named "prescribed_base"; ``visualized``: with a SceneGraph
    that shows its state through a plant of its own. Returns its BodyPorts."""
    base = builder.AddNamedSystem("prescribed_base", PrescribedBase(robot_plants, law, pushed=pushed))
    scene_graph = None
    if visualized:
        scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
        shown = MultibodyPlant(time_step=0.0)
        shown.RegisterAsSourceForSceneGraph(scene_graph)
        add_robot(shown, robot_plants.config)
        shown.Finalize()
        to_pose = builder.AddNamedSystem(
            "robot_pose", MultibodyPositionToGeometryPose(shown, input_multibody_state=True))
        builder.Connect(base.get_state_output_port(), to_pose.get_input_port())
        builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(shown.get_source_id()))
    return BodyPorts(
        system=base,
        state=base.get_state_output_port(),
        inputs={"tau_q": (base.get_tau_q_input_port(),),
                "references": (base.get_admittance_input_port(),)},
        tcp_force=("force_W", (base.get_push_force_input_port(),)),
        set_positions=base.set_positions,
        positions_and_velocities=base.positions_and_velocities,
        kinetic_energy=base.kinetic_energy,
        rigid_body_terms=base.get_rigid_body_terms_output_port(),
        scene_graph=scene_graph,
    )


def _prescribed_unsupported(config, robot_plants):
    return supports_prescribed_base(robot_plants.float_plant, robot_plants.model)


def _add_prescribed(builder, *, law_of, config, robot_plants, pushed, visualized):
    return add_prescribed_body(builder, law=law_of(config), robot_plants=robot_plants,
                               pushed=pushed, visualized=visualized)


def prescribed_variant(law_of: typing.Callable[..., PrescribedLaw]) -> FastVariant:
    """The FastVariant of a kind whose base follows a commanded acceleration exactly:
    the PrescribedBase with ``law_of(config)``, the kind's PrescribedLaw."""
    return FastVariant(add=functools.partial(_add_prescribed, law_of=law_of),
                       unsupported=_prescribed_unsupported)
