"""The whole-body Cartesian impedance with coupling compensation, eqs. (11)-(17).

The LeafSystem here is the shell of ports, numeric parameters and cache entries
around the law of control/impedance_law.py.
"""

import dataclasses

import numpy as np
import numpy.typing as npt

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import (
    BasicVector_,
    Context_,
    InputPort_,
    LeafSystem_,
    OutputPort_,
    ValueProducer,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common import complex_step, jit, jit_cache
from wbimp_drake.common.scalars import float_values
from wbimp_drake.common.validation import require_finite_vector, require_positive_vector
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.self_collision import check_capsule_bodies

# Either scalar type's context and ports, in annotations of the shared methods.
Context = Context_[float] | Context_[AutoDiffXd]
InputPort = InputPort_[float] | InputPort_[AutoDiffXd]
OutputPort = OutputPort_[float] | OutputPort_[AutoDiffXd]

def pose_vector(X_WT: RigidTransform) -> np.ndarray:
    """(p_WT, quaternion w x y z) of a RigidTransform, the layout of ``tcp_des``."""
    q = X_WT.rotation().ToQuaternion()
    return np.concatenate([X_WT.translation(), [q.w(), q.x(), q.y(), q.z()]])


@dataclasses.dataclass
class _GradientScratch:
    """The manipulability gradient's cache value: its own plant context (made on first
    use: most steps never need it) and the gradient at the state."""

    context: Context | None = None
    gradient: np.ndarray | None = None


# The methods of WholeBodyImpedanceController_[T], the same for every scalar type T;
# the template below only adds the LeafSystem_[T] base and the constructors.
class _ImpedanceShell:
    """Whole-body impedance at the TCP plus compensation of the base couplings.

    Works in the independent coordinates y = (r, q) of the robot (coupled
    passive joints are not controlled: ``RobotModel.coupling_matrix`` S maps y
    to the plant's coordinates). With the TCP error x~ of eq. (11) it computes

    - tau_imp = -(dV_imp/dy)^T, eq. (13), for the potential
      V_imp = 1/2 x~_t^T K_t x~_t + 2 eps^T K_r eps (translation, plus the
      rotation error as the vector part eps of the quaternion of R_des^T R,
      whose stiffness is K_r for small angles);
    - tau_damp = -(0; D_qq qd), eq. (14), constant or by double diagonalization
      (beyond the paper, ``ImpedanceConfig.damping_design`` applies D_x over (r, q),
      its base rows in tau_virt: control/damping.py);
    - null-space torques (torso impedance, manipulability gradient), projected
      with N^T = I - J^T Lambda J Mbar^-1, Mbar = diag(M_adm, M_qq) of eq. (20);
    - tau_comp = (0; M_qr rdd + C_qr rd + g_q), eq. (17), with rdd from the
      admittance, eq. (18). C_qr rd is the part of the upper body's Coriolis
      and centrifugal force that vanishes with rd = 0, so the remaining C_qq
      satisfies M_qq' = C_qq + C_qq^T (eq. (2)) as the proof of Sect. 4.2 needs.
      The M_qr rdd + C_qr rd part is scaled by the ``compensation`` parameter
      (1 on, 0 off); g_q is always compensated. Each term has its own fixed
      factor too (``ImpedanceConfig.compensation_scales``, 1 each by default).

    Outputs tau_virt to the admittance and tau_q (clipped to the robot's torque
    limits) to the controlled upper-body joints, eq. (16).

    .. pydrake_system::

        name: WholeBodyImpedanceController
        input_ports:
        - state
        - rdd_des
        - m_adm
        - tcp_des (optional)
        output_ports:
        - tau_virt
        - tau_q
        - tau_comp

    ``tau_comp`` is the coupling compensation M_qr rdd + C_qr rd as applied (zero
    with compensation off, each term times its scale), for logging (Fig. 8).
    ``state`` is the plant state (positions then velocities). ``m_adm`` is the
    admittance inertia (diagonal), needed for Mbar by the damping design and the
    null-space projection.
    ``tcp_des`` is the desired TCP pose as (p_WT in m, quaternion w x y z); left
    unconnected, the ``tcp_des`` parameter holds it.

    Numeric parameters: stiffness (diag K), joint damping, compensation (1 or 0),
    tcp_des. Cache entries: the plant context at the state, a second one at the
    state without base velocities (for C_qr rd), the manipulability gradient
    with a scratch plant context of its own, and the step's terms; they live in
    this system's Context, so two contexts can be evaluated interleaved.

    Args:
        robot_plants: the controller's own copy of the robot (RobotPlants).
        config: ImpedanceConfig.
        tcp_target: the default desired TCP pose as a 7-vector; None for the
            TCP pose at the robot's nominal posture.
        compiled: whether the float path calls the law's numba kernels rather
            than numpy (equal to rounding); None for "if they can be called
            without compiling them first" (common/jit_cache.py).

    Examples
    --------
    >>> from wbimp_drake import ImpedanceConfig, RobotConfig, RobotPlants
    >>> from wbimp_drake import WholeBodyImpedanceController
    >>> controller = WholeBodyImpedanceController(RobotPlants(RobotConfig()), ImpedanceConfig())
    >>> controller.get_tau_q_output_port().size(), controller.get_tau_virt_output_port().size()
    (2, 1)
    """

    def _build(self, T, robot_plants, config, tcp_target, compiled):
        model = robot_plants.model
        config.validate(num_upper=model.num_upper)
        self._robot_plants = robot_plants
        self._config = config
        self._setup = ImpedanceLawSetup.from_config(model, config)
        self._scalar = T
        if compiled is None:  # without waiting for the compiler (common/jit_cache.py)
            compiled = jit_cache.compiled_path_ready()
        self._compiled_float = bool(compiled)
        self._compiled = T is float and self._compiled_float  # numba's float path (common/jit.py)
        # AutoDiffXd through the compiled kernels, where they may compile or load.
        self._complex_step = (T is AutoDiffXd and self._compiled_float and jit.COMPILED
                              and law.autodiff_law_in_effect() == "complex_step")
        self._plant = robot_plants.plant_for(T)
        self._tcp = self._plant.GetFrameByName(model.tcp_frame)
        check_capsule_bodies(self._plant, self._setup.collision)
        self._nr = model.num_base
        self._npos = model.num_positions
        if tcp_target is None:
            tcp_target = self._nominal_tcp_pose(robot_plants)
        self._tcp_target = require_finite_vector(tcp_target, "tcp_des", size=7)
        self._declare_parameters(config)
        self._state = self.DeclareVectorInputPort("state", model.num_states)
        self._rdd_des = self.DeclareVectorInputPort("rdd_des", self._nr)
        self._m_adm = self.DeclareVectorInputPort("m_adm", self._nr)
        self._tcp_des = self.DeclareVectorInputPort("tcp_des", 7)
        self._declare_cache_entries()
        self._declare_outputs(model.num_upper)

    def _declare_parameters(self, config):
        def parameter(values: npt.ArrayLike) -> int:
            return self.DeclareNumericParameter(
                BasicVector_[self._scalar](np.asarray(values, float))
            )

        self._stiffness_index = parameter(config.stiffness)
        self._damping_index = parameter(config.joint_damping)
        self._compensation_index = parameter([1.0 if config.compensation else 0.0])
        self._tcp_des_index = parameter(self._tcp_target)

    def _declare_cache_entries(self):
        """The plant contexts (as Drake's InverseDynamics keeps its own: allocated
        with the Context, updated from the state input), then the step's terms."""
        on_state = {self.input_port_ticket(self._state.get_index())}
        self._plant_context = self.DeclareCacheEntry(
            description="plant context",
            value_producer=ValueProducer(
                allocate=self._allocate_plant_context, calc=self._calc_plant_context
            ),
            prerequisites_of_calc=on_state,
        )
        self._context_without_base = self.DeclareCacheEntry(
            description="plant context without base velocities",
            value_producer=ValueProducer(
                allocate=self._allocate_plant_context,
                calc=self._calc_context_without_base,
            ),
            prerequisites_of_calc=on_state,
        )
        self._gradient = self.DeclareCacheEntry(
            description="manipulability gradient",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(_GradientScratch()),
                calc=self._calc_gradient,
            ),
            prerequisites_of_calc=on_state,
        )
        # The complex-step path's plant terms, read again while the state stays the same.
        self._plant_tangents = self.DeclareCacheEntry(
            description="plant terms as tangents", prerequisites_of_calc=on_state,
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(law.PlantTangents()),
                                         calc=self._calc_plant_tangents))
        # The terms are shared by both outputs; they must not read rdd_des, or
        # tau_virt -> rdd_des would be an algebraic loop.
        self._without_rdd = on_state | {
            self._plant_tangents.ticket(),
            self.input_port_ticket(self._m_adm.get_index()),
            self.input_port_ticket(self._tcp_des.get_index()),
            self.all_parameters_ticket(),
            self._plant_context.ticket(),
            self._context_without_base.ticket(),
            self._gradient.ticket(),
        }
        self._terms = self.DeclareCacheEntry(
            description="impedance terms",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(object()), calc=self._calc_terms
            ),
            prerequisites_of_calc=self._without_rdd,
        )

    def _declare_outputs(self, num_upper):
        self._tau_virt = self.DeclareVectorOutputPort(
            "tau_virt", self._nr, self._calc_tau_virt,
            prerequisites_of_calc=self._without_rdd | {self._terms.ticket()},
        )
        everything = {self.all_input_ports_ticket(), self.all_parameters_ticket(),
                      self._terms.ticket()}
        self._tau_q = self.DeclareVectorOutputPort(
            "tau_q", num_upper, self._calc_tau_q, prerequisites_of_calc=everything
        )
        self._tau_comp = self.DeclareVectorOutputPort(
            "tau_comp", num_upper, self._calc_tau_comp, prerequisites_of_calc=everything
        )

    @staticmethod
    def _nominal_tcp_pose(robot_plants):
        plant = robot_plants.float_plant
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, robot_plants.model.posture)
        X_WT = plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context)
        return pose_vector(X_WT)

    def uses_admittance_inertia(self) -> bool:
        """Whether the control law depends on M_adm (through Mbar of eq. (20))."""
        return self._setup.uses_mbar

    def default_tcp_des(self) -> np.ndarray:
        """The desired TCP pose the controller was built with (7-vector)."""
        return self._tcp_target.copy()

    def get_state_input_port(self) -> InputPort:
        return self._state

    def get_rdd_des_input_port(self) -> InputPort:
        return self._rdd_des

    def get_m_adm_input_port(self) -> InputPort:
        return self._m_adm

    def get_tcp_des_input_port(self) -> InputPort:
        return self._tcp_des

    def get_tau_virt_output_port(self) -> OutputPort:
        return self._tau_virt

    def get_tau_q_output_port(self) -> OutputPort:
        return self._tau_q

    def get_tau_comp_output_port(self) -> OutputPort:
        return self._tau_comp

    def set_compensation(self, context: Context, enabled: bool) -> None:
        context.get_mutable_numeric_parameter(self._compensation_index).SetFromVector(
            [1.0 if enabled else 0.0]
        )

    def set_stiffness(self, context: Context, stiffness: npt.ArrayLike) -> None:
        stiffness = require_positive_vector(
            stiffness, "impedance.stiffness", size=self._config.task_dimension()
        )
        context.get_mutable_numeric_parameter(self._stiffness_index).SetFromVector(
            stiffness
        )

    def set_tcp_des(self, context: Context, pose: npt.ArrayLike) -> None:
        pose = require_finite_vector(pose, "tcp_des", size=7)
        context.get_mutable_numeric_parameter(self._tcp_des_index).SetFromVector(pose)

    def plant_task_jacobian(self, context: Context) -> np.ndarray:
        """d x~ / d v over all of the plant's coordinates (coupled joints too)."""
        plant_context = self._plant_context.Eval(context)
        _, R_WT, _ = law.tcp_pose(self._plant, plant_context, self._tcp)
        J = law.plant_tcp_jacobian(self._plant, plant_context, self._tcp)
        return numerics.task_jacobian(R_WT, J, self._setup.axes, self._setup.rotation)

    # --- cache entries -----------------------------------------------------------

    def _allocate_plant_context(self):
        return AbstractValue.Make(self._robot_plants.create_context(self._scalar))

    def _calc_plant_context(self, context, value):
        self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

    def _calc_context_without_base(self, context, value):
        x = law.state_without_base_velocity(self._state.Eval(context), self._npos, self._nr)
        self._plant.SetPositionsAndVelocities(value.get_mutable_value(), x)

    def _calc_gradient(self, context, value):
        scratch = value.get_mutable_value()
        if scratch.context is None:
            scratch.context = self._plant.CreateDefaultContext()
        q = self._state.Eval(context)[: self._npos]
        scratch.gradient = law.manipulability_gradient(
            self._plant, scratch.context, q, self._tcp, self._setup
        )

    def _parameter(self, context, index):
        return context.get_numeric_parameter(index).CopyToVector()

    def _desired_pose(self, context):
        if self._tcp_des.HasValue(context):
            return self._tcp_des.Eval(context)
        return self._parameter(context, self._tcp_des_index)

    def _plant_terms(self, context):
        return law.plant_terms(self._plant, self._plant_context.Eval(context),
                               self._context_without_base.Eval(context), self._tcp,
                               collision=self._setup.collision)

    def _calc_plant_tangents(self, context, value):
        value.get_mutable_value().update(self._state.Eval(context), lambda: self._plant_terms(context))

    def _calc_terms(self, context, value):
        setup = self._setup
        stiffness = self._parameter(context, self._stiffness_index)
        # m_adm is not read with constant damping and no null-space tasks.
        m_adm = self._m_adm.Eval(context) if setup.uses_mbar else np.ones(self._nr)
        if self._complex_step:  # its float placeholder complex too: one compiled signature
            plant = self._plant_tangents.Eval(context)
            plant_terms, x, (m_adm,) = plant.terms, plant.state, complex_step.constants_as_tangents((m_adm,))
        else:
            plant_terms, x = self._plant_terms(context), self._state.Eval(context)
        gains = numerics.Gains(stiffness, float_values(stiffness),
                               self._parameter(context, self._damping_index), m_adm)
        arguments = (plant_terms, x, self._desired_pose(context), gains, setup)
        gradient_of = lambda: self._gradient.Eval(context).gradient  # noqa: E731
        if self._complex_step:  # the terms' arrays as complex_step.Tangent
            value.set_value(law.evaluate_step_derivatives(
                numerics.STEP_TERMS(True), gradient_of, *arguments))
            return
        value.set_value(law.evaluate_step(numerics.STEP_TERMS(self._compiled), gradient_of,
                                          *arguments))

    # --- outputs -----------------------------------------------------------------

    def _calc_tau_virt(self, context, output):
        tau = self._terms.Eval(context).tau
        if self._complex_step:
            tau = complex_step.to_autodiff(complex_step.tangent_rows(tau, slice(0, self._nr)))
        output.SetFromVector(tau[: self._nr])

    def _torques(self, context):
        """(tau_q, tau_comp) of eqs. (16)-(17) at the step's terms and rdd_des."""
        arguments = (self._terms.Eval(context), self._rdd_des.Eval(context),
                     self._parameter(context, self._compensation_index)[0], self._setup)
        if self._complex_step:
            return complex_step.to_autodiff(complex_step.derivatives_call(
                numerics.UPPER_BODY_TORQUE(True), *arguments))
        return numerics.UPPER_BODY_TORQUE(self._compiled)(*arguments)

    def _calc_tau_comp(self, context, output):
        output.SetFromVector(self._torques(context)[1])

    def _calc_tau_q(self, context, output):
        output.SetFromVector(self._torques(context)[0])


@TemplateSystem.define("WholeBodyImpedanceController_")
def WholeBodyImpedanceController_(T: type) -> type:
    class Impl(_ImpedanceShell, LeafSystem_[T]):
        __doc__ = _ImpedanceShell.__doc__

        def _construct(self, robot_plants, config, tcp_target=None, compiled=None, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self._build(T, robot_plants, config, tcp_target, compiled)

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other._robot_plants, other._config, other._tcp_target,
                other._compiled_float, converter=converter,
            )

    return Impl


WholeBodyImpedanceController = WholeBodyImpedanceController_[None]
