"""How close a run's self-collision pairs came, and what the avoidance applied.

From a SimulationLog and the scenario's capsules (control/self_collision.py): the
distance of every pair at every logged state (negative: the capsules overlap),
whether the avoidance was on or off in the run, and the avoidance's torque as the
law computes it (before its projection into the TCP's null space).
"""

import dataclasses

import numpy as np

from pydrake.multibody.plant import MultibodyPlant

from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance_config import ImpedanceConfig, ImpedanceLawSetup
from wbimp_drake.control.nullspace import NullspaceState
from wbimp_drake.control.self_collision import add_collision_torque, pair_distances, pair_names
from wbimp_drake.robot.model import RobotPlants


@dataclasses.dataclass
class Clearance:
    """The pairs' distances along a run and the avoidance's torque.

    Attributes:
        pairs: "first-second" capsule names, one per column of ``distances``.
        distances: (N, pairs) m; negative where the capsules overlap.
        minimum: the smallest distance of the run (m).
        closest_pair: the pair where it happened.
        at: when (s).
        torque: (N, n_y) the avoidance's torque over y (Nm or N), zero with it off.
        largest_torque: max |torque| over the run and the joints.
    """

    pairs: list[str]
    distances: np.ndarray
    minimum: float
    closest_pair: str
    at: float
    torque: np.ndarray
    largest_torque: float


def clearance_of_run(robot_plants: RobotPlants, config: ImpedanceConfig, m_adm: np.ndarray,
                     time: np.ndarray, q: np.ndarray, v: np.ndarray) -> Clearance:
    """The Clearance of a run logged at ``time`` with plant positions q and velocities v."""
    model = robot_plants.model
    setup = ImpedanceLawSetup.from_config(model, config)
    task = setup.collision
    # Measured with the task's geometry even where its gain is 0 (the run without it).
    measuring = setup._replace(collision=task._replace(gain=max(task.gain, 1.0)))
    plant: MultibodyPlant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(model.tcp_frame)
    nr, m_adm = setup.nr, np.asarray(m_adm, dtype=float)
    distances = np.zeros((time.size, task.first.size))
    torque = np.zeros((time.size, setup.S.shape[1]))
    for k in range(time.size):
        plant.SetPositionsAndVelocities(context, np.concatenate([q[k], v[k]]))
        robot = law.evaluate_robot(plant, context, tcp, measuring)
        distances[k] = pair_distances(task, robot.points)
        if task.gain > 0:
            state = NullspaceState(q[k][setup.independent], v[k][setup.independent], 0.0,
                                   np.zeros(0), robot.points, robot.point_jacobians, m_adm,
                                   np.linalg.inv(robot.M[nr:, nr:]))
            torque[k] = add_collision_torque(task, state, np.zeros(torque.shape[1]))
    pairs = pair_names(config.nullspace.self_collision, model.config)
    step, pair = np.unravel_index(np.argmin(distances), distances.shape)
    return Clearance(pairs=pairs, distances=distances, minimum=float(distances[step, pair]),
                     closest_pair=pairs[pair], at=float(time[step]), torque=torque,
                     largest_torque=float(np.abs(torque).max()))
