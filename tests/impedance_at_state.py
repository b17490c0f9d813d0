"""The impedance law's pure functions composed at one plant state, for the tests.

The task error, V_imp, tau_imp, D_qq, Mbar, the null-space torque and m at one
state, from control/impedance_law.py and impedance_numerics.py directly.
"""

import numpy as np

from wbimp_drake.control import impedance_law as law
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control import manipulability as measure
from wbimp_drake.control.impedance import pose_vector
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.nullspace import NullspaceState, tasks_torque


def nominal_tcp_pose(robot_plants):
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, robot_plants.model.posture)
    return pose_vector(plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context))


class LawAtState:
    """The law at plant state x (float), with the configuration's gains."""

    def __init__(self, robot_plants, config, x, m_adm=None, pose_des=None):
        model = robot_plants.model
        self.setup = ImpedanceLawSetup.from_config(model, config)
        self.plant = robot_plants.float_plant
        self.tcp = self.plant.GetFrameByName(model.tcp_frame)
        self.context = self.plant.CreateDefaultContext()
        self.x = np.asarray(x, dtype=float)
        self.plant.SetPositionsAndVelocities(self.context, self.x)
        npos, independent = model.num_positions, model.independent
        self.y, self.yd = self.x[:npos][independent], self.x[npos:][independent]
        self.robot = law.evaluate_robot(self.plant, self.context, self.tcp, self.setup)
        self.stiffness = np.asarray(config.stiffness, dtype=float)
        self.joint_damping = np.asarray(config.joint_damping, dtype=float)
        self.m_adm = None if m_adm is None else np.asarray(m_adm, dtype=float)
        self.pose_des = nominal_tcp_pose(robot_plants) if pose_des is None else np.asarray(pose_des)

    def task_jacobian(self):
        return numerics.task_jacobian(self.robot.R_WT, self.robot.J, self.setup.axes, self.setup.rotation)

    def task_error(self):
        return numerics.task_error(self.robot.p_WT, self.robot.quaternion, self.pose_des,
                              self.setup.axes, self.setup.rotation)

    def spring(self):
        return numerics.spring(self.robot.p_WT, self.robot.quaternion, self.task_jacobian(),
                          self.pose_des, self.stiffness, self.setup.axes, self.setup.rotation)

    def impedance_torque(self):
        return self.spring()[0]

    def potential_energy(self):
        return self.spring()[1]

    def inertia_bar(self):
        return numerics.inertia_bar(self.robot.M, self.m_adm, self.setup.nr)

    def task_space(self):
        M_qq_inv = numerics.upper_inverse(self.robot.M, self.setup.nr)
        return M_qq_inv, numerics.task_space(self.task_jacobian(), self.m_adm, M_qq_inv,
                                        numerics.TASK_INERTIA_REGULARIZATION)

    def damping_matrix(self):
        inner_values = None
        if self.setup.double_diagonalization:
            _, (inner_values, _) = self.task_space()
        return numerics.damping_matrix(self.joint_damping, self.task_jacobian(), inner_values,
                                  self.stiffness, self.setup.damping_ratio, self.setup.nr,
                                  self.setup.double_diagonalization)

    def manipulability(self):
        return measure.manipulability(self.robot.J, self.setup.avoidance.arm)

    def manipulability_gradient(self):
        scratch = self.plant.CreateDefaultContext()
        q = self.x[: self.plant.num_positions()]
        return law.manipulability_gradient(self.plant, scratch, q, self.tcp, self.setup)

    def nullspace_torque(self):
        setup, avoidance = self.setup, self.setup.avoidance
        shortfall, gradient = 0.0, np.zeros(avoidance.arm.size)
        if avoidance.gain > 0:
            shortfall = measure.manipulability_shortfall(self.robot.J, avoidance.arm,
                                                          avoidance.threshold)
            if shortfall > 0:
                gradient = self.manipulability_gradient()
        tau0 = tasks_torque(setup.nullspace_tasks, NullspaceState(self.y, self.yd, shortfall,
                                                                  gradient))
        M_qq_inv, (_, task_inertia) = self.task_space()
        return numerics.project_nullspace(tau0, self.task_jacobian(), task_inertia, self.m_adm,
                                          M_qq_inv)
