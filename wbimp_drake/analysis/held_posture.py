"""The closed loop linearized at a posture that is not a rest state, held there.

With the self-collision avoidance acting (a pair closer than its activation
distance) the loop has no rest state: the avoidance pushes in the TCP's null space
and nothing holds the base there (the admittance has no stiffness), so the null
space moves until every pair is beyond d_0 (docs/architecture.md, section 2). The
loop held at such a posture by a constant term that cancels its time derivatives
there, x' = f(x) - f(x_0), has x_0 as its rest state and the same A = df/dx: its
poles are those of the loop at x_0 with the avoidance's stiffness and damping
acting, which a map at the nearest rest state (where the avoidance is off) leaves
out. ``drift`` says how large the held term is.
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
