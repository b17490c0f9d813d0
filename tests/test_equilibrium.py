"""wbimp_drake.loop.equilibrium: the closed loop's rest state nearest the posture."""

import numpy as np
from numpy.testing import assert_allclose

from wbimp_drake.loop.equilibrium import EQUILIBRIUM_TOLERANCE, settle_to_equilibrium


def test_a_rest_state_is_returned_untouched(linear3dof_sweep):
    loop, context = linear3dof_sweep.loop, linear3dof_sweep.context
    before = context.get_continuous_state_vector().CopyToVector()
    assert settle_to_equilibrium(loop, context) is context
    assert_allclose(context.get_continuous_state_vector().CopyToVector(), before, rtol=0, atol=0)


def test_a_displaced_posture_settles_to_a_rest_state(linear3dof_sweep):
    loop = linear3dof_sweep.loop
    context = linear3dof_sweep.context.Clone()
    plant_context = loop.plant.GetMyMutableContextFromRoot(context)
    q0 = loop.plant.GetPositions(plant_context).copy()
    loop.plant.SetPositions(plant_context, q0 + np.array([0.0, 0.2, 0.0]))
    assert np.abs(loop.diagram.EvalTimeDerivatives(context).CopyToVector()).max() > 1e-3

    settle_to_equilibrium(loop, context)
    derivatives = loop.diagram.EvalTimeDerivatives(context).CopyToVector()
    assert np.abs(derivatives).max() <= 1e3 * EQUILIBRIUM_TOLERANCE
    q = loop.plant.GetPositions(loop.plant.GetMyContextFromRoot(context))
    # x = r + q1 + q2 is back at its target (the nominal one); r_des follows r.
    assert_allclose(q.sum(), q0.sum(), rtol=0, atol=1e-9)
    admittance = loop.admittance.GetMyContextFromRoot(context).get_continuous_state_vector()
    assert_allclose(admittance.CopyToVector(), [q[0], 0.0], rtol=0, atol=1e-12)
    assert_allclose(loop.plant.GetVelocities(loop.plant.GetMyContextFromRoot(context)), 0.0,
                    rtol=0, atol=0)
