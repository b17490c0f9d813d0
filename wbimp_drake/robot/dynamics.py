"""The generalized forces a plant applies besides its actuation: the bias h, and
the generalized force of pushes, at the state loaded in a plant context.

Shared by the platforms that solve for a base force (platforms/base_force.py) and
the momentum observer (control/momentum_observer.py).
"""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant_
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces_
from pydrake.systems.framework import Context_


def external_generalized_force(plant: MultibodyPlant_, plant_context: Context_,
                               forces: list) -> np.ndarray:
    """J^T F summed over a list of ExternallyAppliedSpatialForce, at the loaded state."""
    total = np.zeros(plant.num_velocities())
    world = plant.world_frame()
    for force in forces:
        F = force.F_Bq_W
        if not (np.any(F.translational()) or np.any(F.rotational())):
            continue  # most of the time nobody pushes
        frame = plant.get_body(force.body_index).body_frame()
        J = plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, frame, force.p_BoBq_B, world, world
        )
        total = total + J.T @ np.concatenate([F.rotational(), F.translational()])
    return total


def generalized_bias(plant: MultibodyPlant_, plant_context: Context_,
                     forces: list | tuple = ()) -> np.ndarray:
    """h = C v - tau_plant - tau_ext at the state loaded in ``plant_context``.

    tau_plant is every generalized force the plant applies by itself: its force
    elements (gravity, springs) and its joints' damping (URDF ``<dynamics
    damping>``); tau_ext is the generalized force of the pushes ``forces`` (a list
    of ExternallyAppliedSpatialForce). The plant's forward dynamics are then
    M vdot + h = tau_applied.
    """
    scalar = AutoDiffXd if isinstance(plant, MultibodyPlant_[AutoDiffXd]) else float
    elements = MultibodyForces_[scalar](plant)
    plant.CalcForceElementsContribution(plant_context, elements)
    h = plant.CalcInverseDynamics(plant_context, np.zeros(plant.num_velocities()), elements)
    if forces:
        h = h - external_generalized_force(plant, plant_context, forces)
    return h
