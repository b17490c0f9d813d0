"""How far a state of the closed loop is from rest, and the loop at a posture at rest.

``drift`` is max |x'|: a map's state must be a rest state (a pair inside d_0 needs
a posture stiffness to balance the avoidance's push, docs/architecture.md, section
2). ``held_context`` puts the loop at plant positions with every velocity zero and
r_des at the base, without settling, to measure the drift of a posture.
"""

import numpy as np

from pydrake.systems.framework import Context

from wbimp_drake.loop.closed_loop import ClosedLoop


def held_context(loop: ClosedLoop, positions: np.ndarray | None = None) -> Context:
    """A context of ``loop`` at the plant positions (default: the robot's posture) with
    every velocity zero and r_des at the base's position, not moved to a rest state."""
    context = loop.diagram.CreateDefaultContext()
    q = np.asarray(loop.robot.posture if positions is None else positions, dtype=float)
    plant_context = loop.plant.GetMyMutableContextFromRoot(context)
    loop.plant.SetPositionsAndVelocities(plant_context, np.concatenate([q, np.zeros(q.size)]))
    nr = loop.robot.num_base
    loop.admittance.GetMyMutableContextFromRoot(context).SetContinuousState(
        np.concatenate([q[:nr], np.zeros(nr)]))
    return context


def drift(loop: ClosedLoop, context: Context) -> float:
    """max |x'| at ``context``: the size of the term that holds the loop there
    (m/s^2, rad/s^2 in the plant's accelerations)."""
    return float(np.abs(loop.diagram.EvalTimeDerivatives(context).CopyToVector()).max())
