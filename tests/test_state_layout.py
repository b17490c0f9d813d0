"""wbimp_drake.loop.state_layout: where the plant's and the admittance's states sit."""

import numpy as np
from numpy.testing import assert_allclose

from wbimp_drake.loop.state_layout import StateLayout


def test_slots_of_the_3dof_loop_are_a_partition_read_back_by_each_system(linear3dof_sweep):
    loop, context = linear3dof_sweep.loop, linear3dof_sweep.context
    layout = StateLayout.of(loop, context)
    # Plant (r, q1, q2) with velocities, admittance (r_des, rd_des): 8 states.
    assert layout.size == 8
    assert layout.num_base == 1
    assert (layout.q.size, layout.v.size, layout.r_des.size, layout.rd_des.size) == (3, 3, 1, 1)
    slots = np.concatenate([layout.q, layout.v, layout.r_des, layout.rd_des])
    assert sorted(slots.tolist()) == list(range(8))

    probe = context.Clone()
    x = np.arange(10.0, 18.0)
    probe.SetContinuousState(x)
    plant_context = loop.plant.GetMyContextFromRoot(probe)
    assert_allclose(loop.plant.GetPositions(plant_context), x[layout.q], rtol=0, atol=0)
    assert_allclose(loop.plant.GetVelocities(plant_context), x[layout.v], rtol=0, atol=0)
    admittance_state = loop.admittance.GetMyContextFromRoot(probe).get_continuous_state_vector()
    assert_allclose(admittance_state.CopyToVector(),
                    np.concatenate([x[layout.r_des], x[layout.rd_des]]), rtol=0, atol=0)


def test_finding_the_layout_leaves_the_context_alone(linear3dof_sweep):
    loop, context = linear3dof_sweep.loop, linear3dof_sweep.context
    before = context.get_continuous_state_vector().CopyToVector()
    StateLayout.of(loop, context)
    assert_allclose(context.get_continuous_state_vector().CopyToVector(), before, rtol=0, atol=0)
