"""The whole-body Cartesian impedance with coupling compensation, eqs. (11)-(17)."""

import dataclasses

import numpy as np

from pydrake.math import RotationMatrix_
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.errors import ConfigError
from wbimp_drake.validation import require_finite_vector, require_positive_vector

AXES = "xyz"


@dataclasses.dataclass
class ImpedanceConfig:
    """Gains of the whole-body impedance (Table 1 for the 3-DOF robot, Table 3 for Justin).

    Attributes:
        translation_axes: world axes of the TCP position task, a subset of "xyz" in
            order ("x" for the linear robot).
        rotation: adds the rotation-error potential (a 6-D task with "xyz").
        stiffness: diagonal of K: one entry per translation axis (N/m), then three
            for rotation about the TCP frame's axes (Nm/rad) when ``rotation`` is on.
        joint_damping: diagonal of the constant upper-body damping D_qq of eq. (14),
            one entry per upper-body coordinate (kg/s or Nms/rad).
        compensation: applies tau_comp = M_qr rdd + C_qr rd of eq. (17). Gravity g_q
            is compensated either way: a torque-controlled arm never runs without it,
            so "without compensation" in the paper's experiments means without the
            inertia and Coriolis/centrifugal coupling terms only.
    """

    translation_axes: str = "x"
    rotation: bool = False
    stiffness: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    joint_damping: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0])
    compensation: bool = True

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
        require_positive_vector(self.joint_damping, "impedance.joint_damping", size=num_upper)


def skew(v):
    """The cross-product matrix [v x]."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def pose_vector(X_WT):
    """(p_WT, quaternion w x y z) of a RigidTransform, the layout of ``tcp_des``."""
    q = X_WT.rotation().ToQuaternion()
    return np.concatenate([X_WT.translation(), [q.w(), q.x(), q.y(), q.z()]])


@TemplateSystem.define("WholeBodyImpedanceController_")
def WholeBodyImpedanceController_(T):
    class Impl(LeafSystem_[T]):
        """Whole-body impedance at the TCP plus compensation of the base couplings.

        Computes, with y = (r, q) and the TCP error x~ of eq. (11):

        - tau_imp = -(dV_imp/dy)^T, eq. (13), for the potential
          V_imp = 1/2 x~_t^T K_t x~_t + 2 eps^T K_r eps (translation, plus the
          rotation error as the vector part eps of the quaternion of R_des^T R,
          whose stiffness is K_r for small angles);
        - tau_damp = -(0; D_qq qd), eq. (14);
        - tau_comp = (0; M_qr rdd + C_qr rd + g_q), eq. (17), with rdd from the
          admittance, eq. (18). C_qr rd is the part of the upper body's Coriolis
          and centrifugal force that vanishes with rd = 0, so the remaining C_qq
          satisfies M_qq' = C_qq + C_qq^T (eq. (2)) as the proof of Sect. 4.2 needs.
          The M_qr rdd + C_qr rd part is scaled by the ``compensation`` parameter
          (1 on, 0 off); g_q is always compensated.

        Outputs tau_virt = tau_imp[:n_r] to the admittance and
        tau_q = tau_imp[n_r:] + tau_damp + tau_comp to the upper body, eq. (16).

        .. pydrake_system::

            name: WholeBodyImpedanceController
            input_ports:
            - state
            - rdd_des
            - tcp_des (optional)
            output_ports:
            - tau_virt
            - tau_q

        ``state`` is the plant state (positions then velocities); ``tcp_des`` is the
        desired TCP pose as (p_WT in m, quaternion w x y z); left unconnected, the
        ``tcp_des`` numeric parameter holds it.

        Numeric parameters: stiffness (diag K), joint damping (diag D_qq),
        compensation (1 or 0), tcp_des.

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
            self._plant_context = self._plant.CreateDefaultContext()
            self._tcp = self._plant.GetFrameByName(model.tcp_frame)
            self._world = self._plant.world_frame()
            self._nr = model.num_base
            self._nq = model.num_upper
            self._npos = model.num_positions
            self._axes = [AXES.index(a) for a in config.translation_axes]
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
            self._tcp_des = self.DeclareVectorInputPort("tcp_des", 7)
            spring_inputs = {
                self.input_port_ticket(self._state.get_index()),
                self.input_port_ticket(self._tcp_des.get_index()),
                self.all_parameters_ticket(),
            }
            self._tau_virt = self.DeclareVectorOutputPort(
                "tau_virt", self._nr, self._calc_tau_virt, prerequisites_of_calc=spring_inputs
            )
            self._tau_q = self.DeclareVectorOutputPort(
                "tau_q",
                self._nq,
                self._calc_tau_q,
                prerequisites_of_calc={
                    self.all_input_ports_ticket(),
                    self.all_parameters_ticket(),
                },
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other._robot_plants,
                other._config,
                other._tcp_target,
                converter=converter,
            )

        @staticmethod
        def _nominal_tcp_pose(robot_plants):
            plant = robot_plants.float_plant
            context = plant.CreateDefaultContext()
            plant.SetPositions(context, robot_plants.model.posture)
            X_WT = plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context)
            return pose_vector(X_WT)

        def default_tcp_des(self):
            """The desired TCP pose the controller was built with (7-vector)."""
            return self._tcp_target.copy()

        def get_state_input_port(self):
            return self._state

        def get_rdd_des_input_port(self):
            return self._rdd_des

        def get_tcp_des_input_port(self):
            return self._tcp_des

        def get_tau_virt_output_port(self):
            return self._tau_virt

        def get_tau_q_output_port(self):
            return self._tau_q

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

        def _desired_pose(self, context):
            if self._tcp_des.HasValue(context):
                pose = self._tcp_des.Eval(context)
            else:
                pose = context.get_numeric_parameter(self._tcp_des_index).CopyToVector()
            return pose

        def _load_state(self, context):
            x = self._state.Eval(context)
            self._plant.SetPositionsAndVelocities(self._plant_context, x)
            return x

        def _tcp_pose_and_jacobian(self):
            X_WT = self._tcp.CalcPoseInWorld(self._plant_context)
            # Rows 0-2 angular, 3-5 translational velocity of the TCP in the world.
            J = self._plant.CalcJacobianSpatialVelocity(
                self._plant_context,
                JacobianWrtVariable.kV,
                self._tcp,
                np.zeros(3),
                self._world,
                self._world,
            )
            return X_WT, J

        def _rotation_error(self, X_WT, pose_des):
            w, x, y, z = pose_des[3:]
            norm = (w * w + x * x + y * y + z * z) ** 0.5
            R_WD = RotationMatrix_[T](
                _quaternion_matrix(w / norm, x / norm, y / norm, z / norm)
            )
            q = R_WD.inverse().multiply(X_WT.rotation()).ToQuaternion()
            return q.w(), np.array([q.x(), q.y(), q.z()])

        def _spring(self, context):
            """Returns (tau_imp over all nv coordinates, V_imp)."""
            self._load_state(context)
            pose_des = self._desired_pose(context)
            stiffness = context.get_numeric_parameter(self._stiffness_index).CopyToVector()
            X_WT, J = self._tcp_pose_and_jacobian()
            tau = np.zeros(self._plant.num_velocities()) * stiffness[0]
            energy = 0.0 * stiffness[0]
            n_t = len(self._axes)
            if n_t:
                k_t = stiffness[:n_t]
                error = (X_WT.translation() - pose_des[:3])[self._axes]
                tau = tau - J[3:][self._axes].T @ (k_t * error)
                energy = energy + 0.5 * error @ (k_t * error)
            if self._config.rotation:
                k_r = stiffness[n_t:]
                eta, eps = self._rotation_error(X_WT, pose_des)
                # dV/dt = m_T . w_T for V = 2 eps^T K_r eps (w_T: TCP angular
                # velocity in the TCP frame), so tau = -J_w^T R_WT m_T.
                m_T = 2.0 * (eta * (k_r * eps) - skew(eps) @ (k_r * eps))
                m_W = X_WT.rotation().matrix() @ m_T
                tau = tau - J[:3].T @ m_W
                energy = energy + 2.0 * eps @ (k_r * eps)
            return tau, energy

        def _compensation(self, context, rdd):
            """Returns (M_qr rdd + C_qr rd, g_q); the plant context holds the state."""
            plant, pc, nr = self._plant, self._plant_context, self._nr
            M = plant.CalcMassMatrix(pc)
            coriolis = plant.CalcBiasTerm(pc)[nr:]
            v = plant.GetVelocities(pc)
            v_without_base = np.concatenate([0.0 * v[:nr], v[nr:]])
            plant.SetVelocities(pc, v_without_base)
            coriolis_qq = plant.CalcBiasTerm(pc)[nr:]
            plant.SetVelocities(pc, v)
            gravity = -plant.CalcGravityGeneralizedForces(pc)[nr:]
            return M[nr:, :nr] @ rdd + (coriolis - coriolis_qq), gravity

        def _calc_tau_virt(self, context, output):
            tau, _ = self._spring(context)
            output.SetFromVector(tau[: self._nr])

        def _calc_tau_q(self, context, output):
            tau, _ = self._spring(context)
            qd = self._state.Eval(context)[self._npos + self._nr :]
            damping = context.get_numeric_parameter(self._damping_index).CopyToVector()
            weight = context.get_numeric_parameter(self._compensation_index).CopyToVector()[0]
            coupling, gravity = self._compensation(context, self._rdd_des.Eval(context))
            output.SetFromVector(tau[self._nr :] - damping * qd + weight * coupling + gravity)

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
            return self._spring(context)[1]

        def impedance_torque(self, context):
            """tau_imp of eq. (13) over all coordinates y = (r, q)."""
            return self._spring(context)[0]

        def task_jacobian(self, context):
            """d x~ / d v at the current state (for small errors; rotation rows are
            the TCP angular velocity in the TCP frame, halved like eps)."""
            self._load_state(context)
            X_WT, J = self._tcp_pose_and_jacobian()
            rows = [J[3:][self._axes]]
            if self._config.rotation:
                rows.append(0.5 * X_WT.rotation().matrix().T @ J[:3])
            return np.vstack(rows)

    return Impl


def _quaternion_matrix(w, x, y, z):
    """Rotation matrix of a unit quaternion (w, x, y, z), for any scalar type."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


WholeBodyImpedanceController = WholeBodyImpedanceController_[None]
