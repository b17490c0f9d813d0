"""What a run's log means: TCP error, the energy of eq. (24) and its balance (25)."""

from __future__ import annotations

import dataclasses

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable

from wbimp_drake.control import impedance_law as law
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.damping import PAPER, damping_over_y, modal_damping
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.loop.simulation import SimulationLog
from wbimp_drake.scenario.schema import Scenario


@dataclasses.dataclass
class RunAnalysis:
    """Signals derived from a SimulationLog, one value per logged sample."""

    time: np.ndarray
    tcp_position: np.ndarray  # (N, 3) p_WT
    tcp_error: np.ndarray  # (N,) |p_WT - p_des| (m)
    kinetic: np.ndarray  # 1/2 yd^T Mbar yd with the admittance inertia (J)
    potential: np.ndarray  # V_imp (J)
    storage: np.ndarray  # V of eq. (24) (J)
    external_power: np.ndarray  # qd^T tau_ext_q (W): the platform rejects tau_ext_r
    dissipation: np.ndarray  # yd^T Dbar yd (W)

    @property
    def power_balance(self) -> np.ndarray:
        """dV/dt of eq. (25): yd^T tau_ext - yd^T Dbar yd (W)."""
        return self.external_power - self.dissipation

    def arrays(self) -> dict[str, np.ndarray]:
        """{field name: its array}, for a run's log.npz."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclasses.dataclass
class _Gains:
    """The scenario's admittance and impedance gains, as the controller starts with them."""

    m_adm: np.ndarray
    d_adm: np.ndarray
    stiffness: np.ndarray
    joint_damping: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario) -> _Gains:
        admittance, impedance = scenario.admittance, scenario.impedance
        return cls(*(np.asarray(values, dtype=float) for values in (
            admittance.mass, admittance.damping, impedance.stiffness, impedance.joint_damping)))


def _potential_and_damping(robot, pose_des, gains, setup):
    """(V_imp, D) at one state (a RobotAtState) for the desired pose: D = D_qq over q,
    or over y with impedance.damping_design other than "paper"."""
    J_task = numerics.task_jacobian(robot.R_WT, robot.J, setup.axes, setup.rotation)
    _, energy = numerics.spring(robot.p_WT, robot.quaternion, J_task, pose_des,
                                gains.stiffness, setup.axes, setup.rotation)
    inner_values = None
    if setup.double_diagonalization:
        M_qq_inv = numerics.upper_inverse(robot.M, setup.nr)
        inner_values, _ = numerics.task_space(J_task, gains.m_adm, M_qq_inv,
                                              numerics.TASK_INERTIA_REGULARIZATION)
    if setup.damping_design != PAPER:  # over y = (r, q): D_x reaches the base too
        D_x = modal_damping(inner_values, gains.stiffness, setup.damping_ratio)
        return energy, damping_over_y(D_x, J_task, gains.joint_damping, setup.nr,
                                      setup.damping_design)
    D_qq = numerics.damping_matrix(gains.joint_damping, J_task, inner_values, gains.stiffness,
                                   setup.damping_ratio, setup.nr, setup.double_diagonalization)
    return energy, D_qq


def analyze_run(scenario: Scenario, log: SimulationLog,
                robot_plants: RobotPlants | None = None) -> RunAnalysis:
    """Evaluates TCP error and the energy terms along the log.

    Works in the controller's coordinates y = (r, q) (coupled passive joints are not
    in y). yd = (rd_des, qd): the base enters with the admittance velocity and
    inertia, as in eq. (24) and the paper's Fig. 7. V_imp and D_qq come from the
    control law's own functions (control/impedance_law.py) with the scenario's gains.
    """
    robot_plants = robot_plants or RobotPlants(scenario.robot)
    model = robot_plants.model
    setup = ImpedanceLawSetup.from_config(model, scenario.impedance)
    gains = _Gains.of(scenario)
    plant = robot_plants.float_plant
    plant_context = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(model.tcp_frame)
    world = plant.world_frame()
    nr, upper = model.num_base, model.independent[model.num_base :]

    n = log.time.size
    tcp_position = np.zeros((n, 3))
    tcp_error = np.zeros(n)
    kinetic = np.zeros(n)
    potential = np.zeros(n)
    external_power = np.zeros(n)
    dissipation = np.zeros(n)
    for k in range(n):
        qd = log.v[k, upper]
        v = log.v[k].copy()
        v[:nr] = log.rd_des[k]
        plant.SetPositionsAndVelocities(plant_context, np.concatenate([log.q[k], v]))
        robot = law.evaluate_robot(plant, plant_context, tcp, setup)
        tcp_position[k] = robot.p_WT
        tcp_error[k] = np.linalg.norm(robot.p_WT - log.tcp_des[k, :3])
        M_qq = robot.M[nr:, nr:]
        kinetic[k] = 0.5 * (gains.m_adm @ log.rd_des[k] ** 2) + 0.5 * qd @ M_qq @ qd
        potential[k], D_qq = _potential_and_damping(robot, log.tcp_des[k], gains, setup)
        J = plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world
        )
        # The platform rejects the push's base part (tau_ext_r is not measured,
        # Sect. 3.2), so only the upper body's share tau_ext_q = J_q^T F enters.
        external_power[k] = (J[:, nr:] @ v[nr:]) @ log.push_force[k]
        # (rd_des, qd), or its qd only for a D_qq over q.
        damped = np.concatenate([log.rd_des[k], qd])[-len(D_qq):]
        dissipation[k] = gains.d_adm @ log.rd_des[k] ** 2 + damped @ D_qq @ damped
    return RunAnalysis(
        time=log.time,
        tcp_position=tcp_position,
        tcp_error=tcp_error,
        kinetic=kinetic,
        potential=potential,
        storage=kinetic + potential,
        external_power=external_power,
        dissipation=dissipation,
    )
