"""The base force that gives the plant's base a commanded acceleration, exactly.

Shared by the platform models that move the base through the plant's own dynamics
(DESIGN 3): the ideal platform and the lag platform differ only in the acceleration
they command.
"""

import numpy as np

from pydrake.math import inv
from pydrake.multibody.tree import JacobianWrtVariable


def external_generalized_force(plant, plant_context, forces):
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


def base_force_for_acceleration(plant, plant_context, num_base, state, a, tau_q, forces=()):
    """f_r such that the plant's forward dynamics give the base acceleration ``a``.

    At the plant state ``state`` (loaded into ``plant_context``), with
    h = C v - tau_g - tau_ext (tau_ext: the generalized force of the pushes
    ``forces``, a list of ExternallyAppliedSpatialForce),

        f_r = h_r + M_rr a + M_rq qdd,   qdd = M_qq^-1 (tau_q - h_q - M_qr a),

    whatever force ``tau_q`` acts on the upper-body coordinates.
    """
    nr = num_base
    plant.SetPositionsAndVelocities(plant_context, state)
    M = plant.CalcMassMatrix(plant_context)
    h = plant.CalcBiasTerm(plant_context) - plant.CalcGravityGeneralizedForces(plant_context)
    if forces:
        h = h - external_generalized_force(plant, plant_context, forces)
    qdd = inv(M[nr:, nr:]) @ (tau_q - h[nr:] - M[nr:, :nr] @ a)
    return h[:nr] + M[:nr, :nr] @ a + M[:nr, nr:] @ qdd
