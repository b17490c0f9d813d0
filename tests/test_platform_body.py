"""The robot on its platform behind one contract (BodyPorts), in both variants."""

import numpy as np
import pytest

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.platforms.body import add_plant_body
from wbimp_drake.platforms.registry import add_platform_body
from wbimp_drake.platforms.type12.builder import add_type12_base_body, add_type12_platform
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario


@pytest.fixture(scope="module")
def linear():
    scenario = load_scenario(shipped_scenario("linear3dof_push.yaml"))
    return scenario, RobotPlants(scenario.robot)


@pytest.mark.parametrize("fast", [False, True])
def test_both_variants_hold_the_robot_state_alike(linear, fast):
    scenario, robot_plants = linear
    builder = DiagramBuilder()
    body = add_platform_body(builder, config=scenario.platform, robot_plants=robot_plants,
                             fast=fast, pushed=True)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    own = body.system.GetMyMutableContextFromRoot(context)
    model = robot_plants.model
    q = model.posture + 0.1
    body.set_positions(own, q)
    x = body.positions_and_velocities(own)
    np.testing.assert_array_equal(x, np.r_[q, np.zeros(model.num_velocities)])
    np.testing.assert_array_equal(body.state.Eval(body.state.get_system().GetMyContextFromRoot(context)), x)
    plant = robot_plants.float_plant
    plant_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_context, x)
    assert body.kinetic_energy(own) == pytest.approx(plant.EvalKineticEnergy(plant_context), abs=1e-12)
    # The Drake variant reads the admittance's signals one by one and takes the
    # push as spatial forces; the float-only one reads them stacked, the push as a vector.
    if fast:
        assert body.plant is None and body.rigid_body_terms is not None
        assert set(body.inputs) == {"tau_q", "references"}
        assert body.tcp_force[0] == "force_W" and body.base_force == ()
    else:
        assert isinstance(body.plant, MultibodyPlant) and body.platform.kind == "ideal"
        assert set(body.inputs) == {"tau_q", "r_des", "rd_des", "rdd_des"}
        # The upper-body force goes to the plant and to the platform, which reads it.
        assert len(body.inputs["tau_q"]) == 2
        # Pushes act on the plant and on the platform, whose loops reject them.
        assert body.tcp_force == ("spatial_forces", body.base_force) and len(body.base_force) == 2
        assert body.generalized_force.size() == model.num_velocities


def test_a_plant_without_an_upper_body_takes_the_platform_force_alone():
    scenario = load_scenario(shipped_scenario("platform_circle.yaml"))
    builder = DiagramBuilder()

    def platform(plant):
        return add_type12_platform(builder, config=scenario.platform.type12, plant=plant)

    body = add_plant_body(builder, populate=add_type12_base_body, platform=platform)
    assert body.inputs == {"tau_q": (), "r_des": (body.platform.r_des,),
                           "rd_des": (body.platform.rd_des,), "rdd_des": (body.platform.rdd_des,)}
    assert body.generalized_force is body.platform.f_r
