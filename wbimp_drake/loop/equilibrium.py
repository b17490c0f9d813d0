"""The closed loop's rest state nearest the nominal posture."""

from __future__ import annotations

import numpy as np
import scipy.optimize

from pydrake.systems.framework import Context

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.state_layout import BuiltLoop

# Largest |xdot| accepted as "at rest" (units of the state derivatives).
EQUILIBRIUM_TOLERANCE = 1e-9


def settle_to_equilibrium(loop: BuiltLoop, context: Context) -> Context:
    """Moves the positions (r_des with r) to where the closed loop is at rest.

    The nominal posture is one when the controller balances gravity exactly and
    every null-space task is satisfied there; a coupled passive joint that sags
    under gravity, or a manipulability gradient, moves it a little. A least-squares
    solve on the time derivatives finds the nearest rest state.
    """
    derivatives = loop.diagram.EvalTimeDerivatives(context).CopyToVector()
    if np.abs(derivatives).max() <= EQUILIBRIUM_TOLERANCE:
        return context
    plant, nr = loop.plant, loop.robot.num_base
    plant_context = plant.GetMyMutableContextFromRoot(context)
    admittance_context = loop.admittance.GetMyMutableContextFromRoot(context)
    start = plant.GetPositions(plant_context).copy()

    def set_positions(q: np.ndarray) -> None:
        plant.SetPositionsAndVelocities(plant_context, np.concatenate([q, np.zeros(q.size)]))
        admittance_context.SetContinuousState(np.concatenate([q[:nr], np.zeros(nr)]))

    def residual(q: np.ndarray) -> np.ndarray:
        set_positions(q)
        return loop.diagram.EvalTimeDerivatives(context).CopyToVector()

    solution = scipy.optimize.least_squares(residual, start, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    set_positions(solution.x)
    remaining = np.abs(residual(solution.x)).max()
    if not np.isfinite(remaining) or remaining > 1e3 * EQUILIBRIUM_TOLERANCE:
        raise ConfigError(
            f"robot.posture: no rest state of the closed loop near the nominal posture "
            f"(largest |xdot| {remaining:.2e})"
        )
    return context
