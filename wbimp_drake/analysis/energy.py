"""What a run's log means: TCP error, the energy of eq. (24) and its balance (25)."""

import dataclasses

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable

from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.robot.model import RobotPlants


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
    def power_balance(self):
        """dV/dt of eq. (25): yd^T tau_ext - yd^T Dbar yd (W)."""
        return self.external_power - self.dissipation

    def arrays(self):
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def analyze_run(scenario, log, robot_plants=None):
    """Evaluates TCP error and the energy terms along the log.

    Works in the controller's coordinates y = (r, q) (coupled passive joints are not
    in y). yd = (rd_des, qd): the base enters with the admittance velocity and
    inertia, as in eq. (24) and the paper's Fig. 7.
    """
    robot_plants = robot_plants or RobotPlants(scenario.robot)
    model = robot_plants.model
    controller = WholeBodyImpedanceController(robot_plants, scenario.impedance)
    context = controller.CreateDefaultContext()
    m_adm = np.asarray(scenario.admittance.mass, dtype=float)
    d_adm = np.asarray(scenario.admittance.damping, dtype=float)
    controller.get_m_adm_input_port().FixValue(context, m_adm)
    controller.get_rdd_des_input_port().FixValue(context, np.zeros(model.num_base))
    plant = robot_plants.float_plant
    plant_context = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(model.tcp_frame)
    world = plant.world_frame()
    nr, S, upper = model.num_base, model.coupling_matrix, model.independent[model.num_base :]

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
        controller.get_state_input_port().FixValue(context, np.concatenate([log.q[k], v]))
        controller.get_tcp_des_input_port().FixValue(context, log.tcp_des[k])
        plant.SetPositionsAndVelocities(plant_context, np.concatenate([log.q[k], v]))
        X_WT = tcp.CalcPoseInWorld(plant_context)
        tcp_position[k] = X_WT.translation()
        tcp_error[k] = np.linalg.norm(X_WT.translation() - log.tcp_des[k, :3])
        M_qq = (S.T @ plant.CalcMassMatrix(plant_context) @ S)[nr:, nr:]
        kinetic[k] = 0.5 * (m_adm @ log.rd_des[k] ** 2) + 0.5 * qd @ M_qq @ qd
        potential[k] = controller.potential_energy(context)
        J = plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world
        )
        # The platform rejects the push's base part (tau_ext_r is not measured,
        # Sect. 3.2), so only the upper body's share tau_ext_q = J_q^T F enters.
        external_power[k] = (J[:, nr:] @ v[nr:]) @ log.push_force[k]
        D_qq = controller.damping_matrix(context)
        dissipation[k] = d_adm @ log.rd_des[k] ** 2 + qd @ D_qq @ qd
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
