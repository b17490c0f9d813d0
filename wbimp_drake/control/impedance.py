"""The whole-body Cartesian impedance with coupling compensation, eqs. (11)-(17)."""

import dataclasses

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import inv
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.control.admittance import saturate
from wbimp_drake.control.damping import modal_damping_from_inverse, singularity_damping
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.scalars import float_value, float_values
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_nonnegative_vector,
    require_positive,
    require_positive_vector,
)

AXES = "xyz"
DAMPING_MODES = ("constant", "double_diagonalization")
# Smallest eigenvalue of J Mbar^-1 J^T (1/kg scale) kept near singular configurations.
TASK_INERTIA_REGULARIZATION = 1e-6
# Step of the central differences of the manipulability (rad).
MANIPULABILITY_STEP = 1e-6


@dataclasses.dataclass
class NullspaceConfig:
    """Secondary tasks in the null space of the TCP task (Sect. 4.2.2 (iii), Sect. 5).

    Their torques are projected with the dynamically consistent projector
    N^T = I - J^T Lambda J Mbar^-1, so they do not disturb the TCP. Empty lists and
    a zero gain leave case (ii): damping only in the null space.

    Attributes:
        torso_joints: joints held near the nominal posture by a joint impedance.
        torso_stiffness: one per torso joint (Nm/rad).
        torso_damping: one per torso joint (Nms/rad).
        manipulability_joints: the arm joints whose manipulability
            m = sqrt(det(J_a J_a^T)) keeps the arm away from singularities.
        manipulability_threshold: below this m the avoidance acts, with the
            potential 1/2 k (m_0 - m)^2; above it the arm is free (so the nominal
            posture stays a rest state).
        manipulability_gain: k of that potential; 0 turns it off.
    """

    torso_joints: list[str] = dataclasses.field(default_factory=list)
    torso_stiffness: list[float] = dataclasses.field(default_factory=list)
    torso_damping: list[float] = dataclasses.field(default_factory=list)
    manipulability_joints: list[str] = dataclasses.field(default_factory=list)
    manipulability_threshold: float = 0.0
    manipulability_gain: float = 0.0

    def validate(self):
        n = len(self.torso_joints)
        if n:
            require_positive_vector(self.torso_stiffness, "nullspace.torso_stiffness", size=n)
        else:
            require_finite_vector(self.torso_stiffness, "nullspace.torso_stiffness", size=0)
        require_nonnegative_vector(self.torso_damping, "nullspace.torso_damping", size=n)
        if self.manipulability_gain < 0 or not np.isfinite(self.manipulability_gain):
            raise ConfigError(
                f"nullspace.manipulability_gain must be >= 0, got {self.manipulability_gain}"
            )
        if self.manipulability_gain > 0 and not self.manipulability_joints:
            raise ConfigError("nullspace.manipulability_joints must name the arm joints")
        if self.manipulability_threshold < 0 or not np.isfinite(self.manipulability_threshold):
            raise ConfigError(
                "nullspace.manipulability_threshold must be >= 0, "
                f"got {self.manipulability_threshold}"
            )

    def is_active(self):
        return bool(self.torso_joints) or self.manipulability_gain > 0


@dataclasses.dataclass
class ImpedanceConfig:
    """Gains of the whole-body impedance (Table 1 for the 3-DOF robot, Table 3 for Justin).

    Attributes:
        translation_axes: world axes of the TCP position task, a subset of "xyz" in
            order ("x" for the linear robot).
        rotation: adds the rotation-error potential (a 6-D task with "xyz").
        stiffness: diagonal of K: one entry per translation axis (N/m), then three
            for rotation about the TCP frame's axes (Nm/rad) when ``rotation`` is on.
        damping: "constant": D_qq = diag(joint_damping), eq. (14). "double_diagonalization":
            D_qq = J_q^T D_x J_q + diag(joint_damping), with D_x giving the TCP the
            damping ratio ``damping_ratio`` for the task inertia of Mbar (eq. (20)),
            recomputed every step (Albu-Schaeffer et al. 2003; Table 3).
        damping_ratio: xi of the double diagonalization.
        joint_damping: one per upper-body coordinate (kg/s or Nms/rad): all of D_qq
            when constant, the null-space share otherwise.
        compensation: applies tau_comp = M_qr rdd + C_qr rd of eq. (17). Gravity g_q
            is compensated either way: a torque-controlled arm never runs without it,
            so "without compensation" in the paper's experiments means without the
            inertia and Coriolis/centrifugal coupling terms only.
        nullspace: secondary tasks.
    """

    translation_axes: str = "x"
    rotation: bool = False
    stiffness: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    damping: str = "constant"
    damping_ratio: float = 0.7
    joint_damping: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0])
    compensation: bool = True
    nullspace: NullspaceConfig = dataclasses.field(default_factory=NullspaceConfig)

    def task_dimension(self):
        return len(self.translation_axes) + (3 if self.rotation else 0)

    def validate(self, num_upper=None):
        axes = self.translation_axes
        if any(a not in AXES for a in axes) or len(set(axes)) != len(axes) or list(
            axes
        ) != sorted(axes):
            raise ConfigError(
                f"impedance.translation_axes must be distinct letters of 'xyz' in "
                f"order, got {axes!r}"
            )
        if self.task_dimension() == 0:
            raise ConfigError("impedance: the task is empty (no translation axes, no rotation)")
        require_positive_vector(
            self.stiffness, "impedance.stiffness", size=self.task_dimension()
        )
        if self.damping not in DAMPING_MODES:
            raise ConfigError(
                f"impedance.damping must be one of {', '.join(DAMPING_MODES)}, got {self.damping!r}"
            )
        require_positive(self.damping_ratio, "impedance.damping_ratio")
        require_positive_vector(self.joint_damping, "impedance.joint_damping", size=num_upper)
        self.nullspace.validate()


def pose_vector(X_WT):
    """(p_WT, quaternion w x y z) of a RigidTransform, the layout of ``tcp_des``."""
    q = X_WT.rotation().ToQuaternion()
    return np.concatenate([X_WT.translation(), [q.w(), q.x(), q.y(), q.z()]])


def determinant(matrix):
    """Determinant of a symmetric positive definite matrix, for any scalar type."""
    a = np.array(matrix, dtype=object if matrix.dtype == object else float)
    result = 1.0
    for k in range(a.shape[0]):
        result = result * a[k, k]
        a[k + 1 :, k + 1 :] = a[k + 1 :, k + 1 :] - np.outer(a[k + 1 :, k], a[k, k + 1 :]) / a[k, k]
    return result


@dataclasses.dataclass
class _Terms:
    """Everything of one control step that does not depend on rdd_des."""

    tau: np.ndarray  # tau_imp + tau_damp + projected null-space torque, over y
    energy: object  # V_imp
    mass: np.ndarray  # M in y coordinates
    coriolis_coupling: np.ndarray  # C_qr rd
    gravity: np.ndarray  # g_q


@dataclasses.dataclass
class _TaskSpace:
    """The TCP task seen through Mbar at one state (shared within a step)."""

    jacobian: np.ndarray  # J_task, d x~ / d yd
    solve: object  # b -> Mbar^-1 b
    inner_values: np.ndarray  # J Mbar^-1 J^T + damping I, float values
    task_inertia: np.ndarray  # Lambda = its inverse, in the system's scalar type


@TemplateSystem.define("WholeBodyImpedanceController_")
def WholeBodyImpedanceController_(T):
    class Impl(LeafSystem_[T]):
        """Whole-body impedance at the TCP plus compensation of the base couplings.

        Works in the independent coordinates y = (r, q) of the robot (coupled
        passive joints are not controlled: ``RobotModel.coupling_matrix`` S maps y
        to the plant's coordinates). With the TCP error x~ of eq. (11) it computes

        - tau_imp = -(dV_imp/dy)^T, eq. (13), for the potential
          V_imp = 1/2 x~_t^T K_t x~_t + 2 eps^T K_r eps (translation, plus the
          rotation error as the vector part eps of the quaternion of R_des^T R,
          whose stiffness is K_r for small angles);
        - tau_damp = -(0; D_qq qd), eq. (14), constant or by double diagonalization;
        - null-space torques (torso impedance, manipulability gradient), projected
          with N^T = I - J^T Lambda J Mbar^-1, Mbar = diag(M_adm, M_qq) of eq. (20);
        - tau_comp = (0; M_qr rdd + C_qr rd + g_q), eq. (17), with rdd from the
          admittance, eq. (18). C_qr rd is the part of the upper body's Coriolis
          and centrifugal force that vanishes with rd = 0, so the remaining C_qq
          satisfies M_qq' = C_qq + C_qq^T (eq. (2)) as the proof of Sect. 4.2 needs.
          The M_qr rdd + C_qr rd part is scaled by the ``compensation`` parameter
          (1 on, 0 off); g_q is always compensated.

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
        with compensation off), for logging (Fig. 8). ``state`` is the plant state (positions then velocities). ``m_adm`` is the
        admittance inertia (diagonal), needed for Mbar by the damping design and the
        null-space projection. ``tcp_des`` is the desired TCP pose as (p_WT in m,
        quaternion w x y z); left unconnected, the ``tcp_des`` parameter holds it.

        Numeric parameters: stiffness (diag K), joint damping, compensation (1 or 0),
        tcp_des.

        Args:
            robot_plants: the controller's own copy of the robot (RobotPlants).
            config: ImpedanceConfig.
            tcp_target: the default desired TCP pose as a 7-vector; None for the
                TCP pose at the robot's nominal posture.
        """

        def _construct(self, robot_plants, config, tcp_target=None, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            model = robot_plants.model
            config.validate(num_upper=model.num_upper)
            self._robot_plants = robot_plants
            self._config = config
            self._plant = robot_plants.plant_for(T)
            self._plant_context = robot_plants.context_for(T, "impedance")
            self._tcp = self._plant.GetFrameByName(model.tcp_frame)
            self._world = self._plant.world_frame()
            self._nr = model.num_base
            self._nq = model.num_upper
            self._npos = model.num_positions
            self._S = model.coupling_matrix
            self._independent = model.independent
            self._torque_limits = model.torque_limits
            self._limited = bool(np.isfinite(model.torque_limits).any())
            self._axes = [AXES.index(a) for a in config.translation_axes]
            self._torso = self._upper_indices(config.nullspace.torso_joints, "nullspace.torso_joints")
            self._arm = self._upper_indices(
                config.nullspace.manipulability_joints, "nullspace.manipulability_joints"
            )
            self._posture = model.posture[self._independent]
            self._torso_stiffness = np.asarray(config.nullspace.torso_stiffness, dtype=float)
            self._torso_damping = np.asarray(config.nullspace.torso_damping, dtype=float)
            self._task_identity = np.eye(config.task_dimension())
            # Fixed by the configuration; asked at every step.
            self._has_nullspace_tasks = config.nullspace.is_active()
            self._uses_mbar = config.damping != "constant" or self._has_nullspace_tasks
            if tcp_target is None:
                tcp_target = self._nominal_tcp_pose(robot_plants)
            self._tcp_target = require_finite_vector(tcp_target, "tcp_des", size=7)

            self._stiffness_index = self.DeclareNumericParameter(
                BasicVector_[T](np.asarray(config.stiffness, dtype=float))
            )
            self._damping_index = self.DeclareNumericParameter(
                BasicVector_[T](np.asarray(config.joint_damping, dtype=float))
            )
            self._compensation_index = self.DeclareNumericParameter(
                BasicVector_[T]([1.0 if config.compensation else 0.0])
            )
            self._tcp_des_index = self.DeclareNumericParameter(
                BasicVector_[T](self._tcp_target)
            )

            self._state = self.DeclareVectorInputPort("state", model.num_states)
            self._rdd_des = self.DeclareVectorInputPort("rdd_des", self._nr)
            self._m_adm = self.DeclareVectorInputPort("m_adm", self._nr)
            self._tcp_des = self.DeclareVectorInputPort("tcp_des", 7)
            without_rdd = {
                self.input_port_ticket(self._state.get_index()),
                self.input_port_ticket(self._m_adm.get_index()),
                self.input_port_ticket(self._tcp_des.get_index()),
                self.all_parameters_ticket(),
            }
            # One evaluation of the robot model per step, shared by both outputs;
            # it must not read rdd_des, or tau_virt -> rdd_des would be a loop.
            self._terms = self.DeclareCacheEntry(
                description="impedance terms",
                value_producer=_value_producer(self._calc_terms),
                prerequisites_of_calc=without_rdd,
            )
            self._tau_virt = self.DeclareVectorOutputPort(
                "tau_virt", self._nr, self._calc_tau_virt, prerequisites_of_calc=without_rdd
            )
            everything = {self.all_input_ports_ticket(), self.all_parameters_ticket()}
            self._tau_q = self.DeclareVectorOutputPort(
                "tau_q", self._nq, self._calc_tau_q, prerequisites_of_calc=everything
            )
            self._tau_comp = self.DeclareVectorOutputPort(
                "tau_comp", self._nq, self._calc_tau_comp, prerequisites_of_calc=everything
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other._robot_plants,
                other._config,
                other._tcp_target,
                converter=converter,
            )

        def _upper_indices(self, names, field):
            """Positions in y of the named upper-body joints."""
            model = self._robot_plants.model
            indices = []
            for name in names:
                if name not in model.joint_names[self._nr :]:
                    raise ConfigError(f"{field}: {name!r} is not a controlled upper-body joint")
                indices.append(model.joint_names.index(name))
            return np.array(indices, dtype=int)

        @staticmethod
        def _nominal_tcp_pose(robot_plants):
            plant = robot_plants.float_plant
            context = plant.CreateDefaultContext()
            plant.SetPositions(context, robot_plants.model.posture)
            X_WT = plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context)
            return pose_vector(X_WT)

        def uses_admittance_inertia(self):
            """Whether the control law depends on M_adm (through Mbar of eq. (20))."""
            return self._uses_mbar

        def default_tcp_des(self):
            """The desired TCP pose the controller was built with (7-vector)."""
            return self._tcp_target.copy()

        def get_state_input_port(self):
            return self._state

        def get_rdd_des_input_port(self):
            return self._rdd_des

        def get_m_adm_input_port(self):
            return self._m_adm

        def get_tcp_des_input_port(self):
            return self._tcp_des

        def get_tau_virt_output_port(self):
            return self._tau_virt

        def get_tau_q_output_port(self):
            return self._tau_q

        def get_tau_comp_output_port(self):
            return self._tau_comp

        def set_compensation(self, context, enabled):
            context.get_mutable_numeric_parameter(self._compensation_index).SetFromVector(
                [1.0 if enabled else 0.0]
            )

        def set_stiffness(self, context, stiffness):
            stiffness = require_positive_vector(
                stiffness, "impedance.stiffness", size=self._config.task_dimension()
            )
            context.get_mutable_numeric_parameter(self._stiffness_index).SetFromVector(
                stiffness
            )

        def set_tcp_des(self, context, pose):
            pose = require_finite_vector(pose, "tcp_des", size=7)
            context.get_mutable_numeric_parameter(self._tcp_des_index).SetFromVector(pose)

        # --- the robot model at the current state --------------------------------

        def _desired_pose(self, context):
            if self._tcp_des.HasValue(context):
                return self._tcp_des.Eval(context)
            return context.get_numeric_parameter(self._tcp_des_index).CopyToVector()

        def _load_state(self, context):
            """Sets the plant context; returns (y, yd) in independent coordinates."""
            x = self._state.Eval(context)
            self._plant.SetPositionsAndVelocities(self._plant_context, x)
            q, v = x[: self._npos], x[self._npos :]
            return q[self._independent], v[self._independent]

        def _tcp_pose_and_jacobian(self):
            """X_WT and the TCP Jacobian over y: rows 0-2 angular, 3-5 translational."""
            X_WT = self._tcp.CalcPoseInWorld(self._plant_context)
            J = self._plant.CalcJacobianSpatialVelocity(
                self._plant_context,
                JacobianWrtVariable.kV,
                self._tcp,
                np.zeros(3),
                self._world,
                self._world,
            )
            return X_WT, J @ self._S

        def _rotation_error(self, X_WT, pose_des):
            """(eta, eps) of the quaternion of R_des^T R_WT, as conj(q_des) q_WT.

            In scalar arithmetic: for four-element products far cheaper than numpy
            calls, and the same for AutoDiffXd.
            """
            w_d, x_d, y_d, z_d = pose_des[3:]
            norm = (w_d * w_d + x_d * x_d + y_d * y_d + z_d * z_d) ** 0.5
            w_d, x_d, y_d, z_d = w_d / norm, x_d / norm, y_d / norm, z_d / norm
            q = X_WT.rotation().ToQuaternion()
            w, x, y, z = q.w(), q.x(), q.y(), q.z()
            eta = w_d * w + x_d * x + y_d * y + z_d * z
            # eps = w_d v - w v_d - v_d x v
            eps = np.array([
                w_d * x - w * x_d - (y_d * z - z_d * y),
                w_d * y - w * y_d - (z_d * x - x_d * z),
                w_d * z - w * z_d - (x_d * y - y_d * x),
            ])
            if float_value(eta) < 0:  # the same rotation; V and tau do not depend on the sign
                return -eta, -eps
            return eta, eps

        def _task_jacobian(self, X_WT, J):
            """d x~ / d yd for small errors: translation rows, then rotation rows as the
            TCP's angular velocity in its own frame (where K_r acts)."""
            rows = [J[3:][self._axes]]
            if self._config.rotation:
                rows.append(X_WT.rotation().matrix().T @ J[:3])
            return np.vstack(rows)

        def _spring(self, context, X_WT, J_task):
            """(tau_imp over y, V_imp) for the pose and task Jacobian at the current state."""
            pose_des = self._desired_pose(context)
            stiffness = context.get_numeric_parameter(self._stiffness_index).CopyToVector()
            n_t = len(self._axes)
            error = (X_WT.translation() - pose_des[:3])[self._axes]
            force = stiffness[:n_t] * error
            energy = 0.5 * error @ force
            if self._config.rotation:
                eta, eps = self._rotation_error(X_WT, pose_des)
                a, b, c = stiffness[n_t:] * eps
                e_x, e_y, e_z = eps
                # dV/dt = m_T . w_T for V = 2 eps^T K_r eps, with w_T the TCP's angular
                # velocity in its own frame (the task Jacobian's rotation rows):
                # m_T = 2 (eta K_r eps - eps x K_r eps).
                m_T = [
                    2.0 * (eta * a - (e_y * c - e_z * b)),
                    2.0 * (eta * b - (e_z * a - e_x * c)),
                    2.0 * (eta * c - (e_x * b - e_y * a)),
                ]
                force = np.concatenate([force, m_T])
                energy = energy + 2.0 * (e_x * a + e_y * b + e_z * c)
            return -J_task.T @ force, energy

        def _mbar(self, context, M):
            """Mbar of eq. (20): the admittance inertia for the base, M_qq for q."""
            nr = self._nr
            Mbar = 0.0 * M
            Mbar[nr:, nr:] = M[nr:, nr:]
            m_adm = self._m_adm.Eval(context)
            for i in range(nr):
                Mbar[i, i] = m_adm[i]
            return Mbar

        def _mbar_solver(self, context, M):
            """x -> Mbar^-1 x for the block-diagonal Mbar of eq. (20)."""
            nr = self._nr
            m_adm = self._m_adm.Eval(context)
            # One inverse per step: every solve of the step reuses it.
            M_qq_inv = inv(M[nr:, nr:])

            def solve(b):
                b_r = b[:nr] / (m_adm[:, None] if b.ndim == 2 else m_adm)
                return np.concatenate([b_r, M_qq_inv @ b[nr:]])

            return solve

        def _task_space(self, context, J_task, M):
            """The TCP task seen through Mbar, computed once per step for the damping
            design and the null-space projection (a _TaskSpace)."""
            solve = self._mbar_solver(context, M)
            inner = J_task @ solve(J_task.T)
            inner_values = float_values(inner)
            # Damped near singularities so that Lambda stays finite.
            damping = singularity_damping(inner_values, TASK_INERTIA_REGULARIZATION)
            identity = self._task_identity
            return _TaskSpace(
                jacobian=J_task,
                solve=solve,
                inner_values=inner_values + damping * identity,
                task_inertia=inv(inner + damping * identity),
            )

        def _damping_matrix(self, context, task):
            """D_qq over the upper-body coordinates (task: a _TaskSpace or None)."""
            joint = context.get_numeric_parameter(self._damping_index).CopyToVector()
            D = np.diag(joint)
            if self._config.damping == "constant":
                return D
            stiffness = float_values(context.get_numeric_parameter(self._stiffness_index).CopyToVector())
            # D_x from values: its derivatives multiply qd, zero at rest.
            D_x = modal_damping_from_inverse(
                task.inner_values, stiffness, self._config.damping_ratio
            )
            J_q = task.jacobian[:, self._nr :]
            return J_q.T @ D_x @ J_q + D

        def _nullspace_torque(self, y, yd, task, J):
            """Secondary-task torques over y, projected into the TCP task's null space:
            N^T tau0 = tau0 - J^T Lambda J Mbar^-1 tau0."""
            config = self._config.nullspace
            tau0 = np.zeros(y.size) * y[0]
            if self._torso.size:
                i = self._torso
                tau0[i] = -self._torso_stiffness * (y[i] - self._posture[i]) - self._torso_damping * yd[i]
            if config.manipulability_gain > 0:
                shortfall = config.manipulability_threshold - self.manipulability(jacobian=J)
                if shortfall > 0:
                    # tau = -dV/dq for V = 1/2 k (m_0 - m)^2.
                    tau0[self._arm] = tau0[self._arm] + config.manipulability_gain * shortfall * (
                        self._manipulability_gradient()
                    )
            J_task = task.jacobian
            return tau0 - J_task.T @ (task.task_inertia @ (J_task @ task.solve(tau0)))

        def manipulability(self, context=None, jacobian=None):
            """sqrt(det(J_a J_a^T)) of the TCP Jacobian's arm columns at the loaded state
            (or at the state on the input port of ``context``; ``jacobian``: the TCP
            Jacobian over y there, if already computed)."""
            if context is not None:
                self._load_state(context)
            J = self._tcp_pose_and_jacobian()[1] if jacobian is None else jacobian
            J_arm = J[:, self._arm]
            gram = J_arm @ J_arm.T
            return (np.linalg.det(gram) if T is float else determinant(gram)) ** 0.5

        def _manipulability_gradient(self):
            plant, pc = self._plant, self._plant_context
            q = plant.GetPositions(pc)
            gradient = []
            for i in self._arm:
                column = self._independent[i]
                values = []
                for sign in (1.0, -1.0):
                    shifted = q.copy()
                    shifted[column] = shifted[column] + sign * MANIPULABILITY_STEP
                    plant.SetPositions(pc, shifted)
                    values.append(self.manipulability())
                gradient.append((values[0] - values[1]) / (2 * MANIPULABILITY_STEP))
            plant.SetPositions(pc, q)
            return np.array(gradient)

        def _calc_terms(self, context, value):
            nr, plant, pc = self._nr, self._plant, self._plant_context
            y, yd = self._load_state(context)
            X_WT, J = self._tcp_pose_and_jacobian()
            J_task = self._task_jacobian(X_WT, J)
            M = self._reduced_mass_matrix()
            tau, energy = self._spring(context, X_WT, J_task)
            task = None
            if self._uses_mbar:
                task = self._task_space(context, J_task, M)
            D = self._damping_matrix(context, task)
            tau[nr:] = tau[nr:] - D @ yd[nr:]
            if self._has_nullspace_tasks:
                tau = tau + self._nullspace_torque(y, yd, task, J)
            S_T = self._S.T
            coriolis = (S_T @ plant.CalcBiasTerm(pc))[nr:]
            v = plant.GetVelocities(pc)
            v_without_base = v.copy()
            v_without_base[:nr] = 0.0 * v[:nr]
            plant.SetVelocities(pc, v_without_base)
            coriolis_qq = (S_T @ plant.CalcBiasTerm(pc))[nr:]
            plant.SetVelocities(pc, v)
            gravity = -(S_T @ plant.CalcGravityGeneralizedForces(pc))[nr:]
            value.set_value(
                _Terms(
                    tau=tau,
                    energy=energy,
                    mass=M,
                    coriolis_coupling=coriolis - coriolis_qq,
                    gravity=gravity,
                )
            )

        def _reduced_mass_matrix(self):
            """S^T M S: the mass matrix in y (M itself without couplings)."""
            M = self._plant.CalcMassMatrix(self._plant_context)
            if self._robot_plants.model.has_couplings():
                M = self._S.T @ M @ self._S
            return M

        def _eval_terms(self, context):
            return self._terms.Eval(context)

        def _calc_tau_virt(self, context, output):
            output.SetFromVector(self._eval_terms(context).tau[: self._nr])

        def _compensation_torque(self, context, terms):
            nr = self._nr
            weight = context.get_numeric_parameter(self._compensation_index).CopyToVector()[0]
            coupling = terms.mass[nr:, :nr] @ self._rdd_des.Eval(context) + terms.coriolis_coupling
            return weight * coupling

        def _calc_tau_comp(self, context, output):
            output.SetFromVector(self._compensation_torque(context, self._eval_terms(context)))

        def _calc_tau_q(self, context, output):
            terms = self._eval_terms(context)
            tau_q = terms.tau[self._nr :] + self._compensation_torque(context, terms) + terms.gravity
            if self._limited:
                tau_q = saturate(tau_q, self._torque_limits)
            output.SetFromVector(tau_q)

        # --- evaluations for analysis and tests ------------------------------------

        def task_error(self, context):
            """x~ of eq. (11): translation error on the task axes, then eps (rotation)."""
            self._load_state(context)
            pose_des = self._desired_pose(context)
            X_WT, _ = self._tcp_pose_and_jacobian()
            parts = [(X_WT.translation() - pose_des[:3])[self._axes]]
            if self._config.rotation:
                parts.append(self._rotation_error(X_WT, pose_des)[1])
            return np.concatenate(parts)

        def potential_energy(self, context):
            """V_imp of eq. (12) at the state on the input port."""
            return self._eval_terms(context).energy

        def impedance_torque(self, context):
            """tau_imp of eq. (13) over y, computed alone (no damping, no null space)."""
            self._load_state(context)
            X_WT, J = self._tcp_pose_and_jacobian()
            return self._spring(context, X_WT, self._task_jacobian(X_WT, J))[0]

        def damping_matrix(self, context):
            """D_qq at the state on the input port."""
            self._load_state(context)
            X_WT, J = self._tcp_pose_and_jacobian()
            task = self._task_space(
                context, self._task_jacobian(X_WT, J), self._reduced_mass_matrix()
            )
            return self._damping_matrix(context, task)

        def task_jacobian(self, context):
            """d x~ / d yd over the independent coordinates y at the current state."""
            self._load_state(context)
            X_WT, J = self._tcp_pose_and_jacobian()
            return self._task_jacobian(X_WT, J)

        def plant_task_jacobian(self, context):
            """d x~ / d v over all of the plant's coordinates (coupled joints too)."""
            self._load_state(context)
            X_WT = self._tcp.CalcPoseInWorld(self._plant_context)
            J = self._plant.CalcJacobianSpatialVelocity(
                self._plant_context, JacobianWrtVariable.kV, self._tcp, np.zeros(3),
                self._world, self._world,
            )
            return self._task_jacobian(X_WT, J)

        def nullspace_torque(self, context):
            """The projected null-space torque over y (zero without secondary tasks)."""
            y, yd = self._load_state(context)
            X_WT, J = self._tcp_pose_and_jacobian()
            task = self._task_space(
                context, self._task_jacobian(X_WT, J), self._reduced_mass_matrix()
            )
            return self._nullspace_torque(y, yd, task, J)

        def inertia_bar(self, context):
            """Mbar of eq. (20) at the state on the input port."""
            self._load_state(context)
            return self._mbar(context, self._reduced_mass_matrix())

    return Impl


def _value_producer(calc):
    return ValueProducer(allocate=lambda: AbstractValue.Make(object()), calc=calc)


WholeBodyImpedanceController = WholeBodyImpedanceController_[None]
