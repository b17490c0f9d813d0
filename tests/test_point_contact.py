"""Drake's compliant point contact in the plant (environment.contact: point): the
environment system's linearization (SurfaceContact's Hunt-Crossley law) against
central differences of Drake's contact force, on the 3-DOF robot and on Rollin'
Justin at the window, and the wrist sensor's reading against the plant's own
contact results."""

import numpy as np
import pytest

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Linearize

from wbimp_drake import Scenario, build_closed_loop
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.environment.contact import hunt_crossley_equivalent
from wbimp_drake.loop.closed_loop import add_closed_loop
from wbimp_drake.scenario.loading import load_scenario

K_PAD, DISSIPATION = 100.0, 0.5


def wall_scenario():
    """The 3-DOF robot (TCP at x = 1 m, K = 1 N/m) pressing on a wall 1 cm before its TCP."""
    scenario = Scenario()
    environment = scenario.environment
    environment.surface = SurfaceConfig(point=[0.99, 0.0, 0.0], normal=[1.0, 0.0, 0.0], stiffness=K_PAD,
                                        dissipation=DISSIPATION)
    environment.contact = "point"
    return scenario.validate()


def window_scenario():
    """diagrams/justin_window_point.yaml: the window pane in the plant."""
    scenario = load_scenario("diagrams/justin_window_point.yaml")
    return scenario.validate()


def simulated_loop(scenario):
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario, simulated=True)
    return builder.Build(), systems


def drake_contact_force(plant, plant_context):
    """The plant's own point contact force on the pad's body (N, world), from contact_results."""
    results = plant.get_contact_results_output_port().Eval(plant_context)
    force = np.zeros(3)
    for k in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(k)
        force += info.contact_force() * (1.0 if plant.get_body(info.bodyB_index()).name() != "world" else -1.0)
    return force


def at_rest(scenario):
    """(the linearized loop and its rest context, the simulated loop's diagram, systems and
    a context at the same state)."""
    loop = build_closed_loop(scenario)
    rest = loop.create_context()
    diagram, systems = simulated_loop(scenario)
    context = diagram.CreateDefaultContext()
    context.SetContinuousState(rest.get_continuous_state_vector().CopyToVector())
    return loop, rest, diagram, systems, context


def central_differences(function, x, h):
    columns = []
    for i in range(x.size):
        step = np.zeros(x.size)
        step[i] = h
        columns.append((function(x + step) - function(x - step)) / (2 * h))
    return np.array(columns).T


@pytest.mark.parametrize("scenario_of", [wall_scenario, window_scenario], ids=["linear3dof", "justin_window"])
def test_the_linearization_matches_finite_differences_of_drakes_point_contact(scenario_of):
    """d force_W / d(q, v) of the linearized loop's SurfaceContact (Linearize, AutoDiffXd)
    equals central differences of the force that Drake's point contact exerts on the pad
    in the simulated loop's plant, at the rest state in contact; its damping is
    hunt_crossley_equivalent's k c delta."""
    scenario = scenario_of()
    loop, rest, diagram, systems, context = at_rest(scenario)
    plant = systems.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x0 = plant.GetPositionsAndVelocities(plant_context).copy()

    def force(x):
        plant.SetPositionsAndVelocities(plant_context, x)
        return drake_contact_force(plant, plant_context)

    numeric = central_differences(force, x0, 1e-7)
    force(x0)
    contact = loop.systems.environment.contact
    contact_context = contact.GetMyContextFromRoot(rest)
    linear = Linearize(contact, contact_context, input_port_index=contact.get_state_input_port().get_index(),
                       output_port_index=contact.GetOutputPort("force_W").get_index())
    D = linear.D()
    scale = np.abs(D).max()
    np.testing.assert_allclose(D, numeric, rtol=0, atol=1e-6 * scale)
    # Along the normal: k (N/m) over the TCP's motion, k c delta (N s/m) over its velocity.
    delta = contact.GetOutputPort("penetration").Eval(contact_context)[0]
    surface = scenario.environment.surface
    k, d = hunt_crossley_equivalent(surface.stiffness, surface.dissipation, delta)
    normal = surface.unit_normal()
    J = loop.systems.environment.contact._tcp_motion(contact_context)[2]
    n_pos = plant.num_positions()
    np.testing.assert_allclose(normal @ D[:, n_pos:], -d * (normal @ J), rtol=0, atol=1e-9 * scale)
    assert delta > 0 and k == surface.stiffness


@pytest.mark.parametrize("scenario_of", [wall_scenario, window_scenario], ids=["linear3dof", "justin_window"])
def test_the_wrist_sensor_reads_the_plants_contact(scenario_of):
    """force_W and tau_ext_r of the measured SurfaceContact are the plant's contact
    results and the base rows of its generalized contact forces, in and out of contact."""
    _, _, _, systems, context = at_rest(scenario_of())
    plant, contact = systems.plant, systems.environment.contact
    plant_context = plant.GetMyMutableContextFromRoot(context)
    contact_context = contact.GetMyContextFromRoot(context)
    instance = plant.GetBodyByName(plant.GetFrameByName(systems.robot.tcp_frame).body().name()).model_instance()
    nr = systems.robot.num_base
    x0 = plant.GetPositionsAndVelocities(plant_context).copy()
    delta = contact.GetOutputPort("penetration").Eval(contact_context)[0]
    rng = np.random.default_rng(3)
    for kick in (0.0, 0.01 * delta, 0.05 * delta):  # small beside the penetration: still in contact
        x = x0 + kick * rng.standard_normal(x0.size)
        plant.SetPositionsAndVelocities(plant_context, x)
        force = drake_contact_force(plant, plant_context)
        assert np.linalg.norm(force) > 0
        np.testing.assert_allclose(contact.GetOutputPort("force_W").Eval(contact_context), force,
                                   rtol=1e-10, atol=1e-10)
        generalized = plant.get_generalized_contact_forces_output_port(instance).Eval(plant_context)
        np.testing.assert_allclose(contact.GetOutputPort("tau_ext_r").Eval(contact_context), generalized[:nr],
                                   rtol=1e-9, atol=1e-9)
    plant.SetPositionsAndVelocities(plant_context, x0 - np.r_[0.1 * np.ones(nr), np.zeros(x0.size - nr)])
    assert not np.any(drake_contact_force(plant, plant_context))  # the base 0.1 m back: no contact
    assert not np.any(contact.GetOutputPort("force_W").Eval(contact_context))
    converted = contact.ToAutoDiffXd()  # scalar-convertible, as every system of the loop
    assert converted.get_geometry_query_input_port().get_name() == "geometry_query"


def test_the_closed_loop_with_drakes_contact_matches_its_linearization():
    """The 3-DOF loop: central differences of the simulated loop's time derivatives (Drake's
    point contact in the plant) equal Linearize's A of the loop with SurfaceContact."""
    loop, rest, diagram, _, context = at_rest(wall_scenario())
    A = Linearize(loop.diagram, rest).A()
    x0 = context.get_continuous_state_vector().CopyToVector()

    def derivatives(x):
        context.SetContinuousState(x)
        return diagram.EvalTimeDerivatives(context).CopyToVector()

    assert np.abs(derivatives(x0)).max() < 1e-9  # at rest with Drake's contact too
    np.testing.assert_allclose(central_differences(derivatives, x0, 1e-6), A, rtol=0, atol=1e-6 * np.abs(A).max())


def test_point_contact_refuses_a_linear_damper():
    scenario = wall_scenario()
    scenario.environment.surface.damping = 1.0
    with pytest.raises(ConfigError, match="environment.surface.damping is 1.0 with contact 'point'"):
        scenario.validate()


class RecordedMeshcat:
    """Meshcat's calls that ContactForceArrow makes, recorded (no server)."""

    def __init__(self):
        self.objects, self.transforms, self.properties = {}, {}, {}

    def SetObject(self, path, shape, rgba):
        self.objects[path] = shape

    def SetTransform(self, path, X, time_in_recording):
        self.transforms[path] = (X, time_in_recording)

    def SetProperty(self, path, name, value, time_in_recording):
        self.properties[(path, name)] = (value, time_in_recording)


def test_the_contact_force_arrow_points_along_the_force_with_its_head_at_the_tcp():
    from wbimp_drake.environment.builder import ARROW_PATH, ARROW_SCALE, ContactForceArrow

    _, _, diagram, systems, context = at_rest(window_scenario())
    context.SetTime(1.25)
    contact = systems.environment.contact
    contact_context = contact.GetMyContextFromRoot(context)
    force = contact.GetOutputPort("force_W").Eval(contact_context)
    meshcat = RecordedMeshcat()
    arrow = ContactForceArrow(meshcat, contact)
    assert {f"{ARROW_PATH}/head", f"{ARROW_PATH}/shaft"} <= set(meshcat.objects)
    arrow(context)
    X_WA, time_now = meshcat.transforms[ARROW_PATH]
    assert time_now == 1.25 and meshcat.properties[(ARROW_PATH, "visible")] == (True, 1.25)
    np.testing.assert_allclose(X_WA.translation(), contact.tcp_position(contact_context), atol=1e-12)
    np.testing.assert_allclose(X_WA.rotation().col(2), -force / np.linalg.norm(force), atol=1e-12)
    length = ARROW_SCALE * np.linalg.norm(force)  # 15 N: 0.15 m
    assert 0.1 < length < 0.2
    assert meshcat.properties[(f"{ARROW_PATH}/shaft", "scale")][0] == pytest.approx([1.0, 1.0, length])
    np.testing.assert_allclose(meshcat.transforms[f"{ARROW_PATH}/shaft"][0].translation(), [0, 0, length / 2])
    # Out of contact (the base 0.3 m back) the arrow is hidden.
    plant = systems.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q = plant.GetPositions(plant_context)
    q[0] -= 0.3
    plant.SetPositions(plant_context, q)
    arrow(context)
    assert meshcat.properties[(ARROW_PATH, "visible")] == (False, 1.25)


def test_a_recording_in_contact_has_the_arrow():
    from pydrake.geometry import Meshcat

    from wbimp_drake.environment.builder import ARROW_PATH
    from wbimp_drake.loop.simulation import simulate

    scenario = wall_scenario()
    scenario.simulation.duration = 0.05
    meshcat = Meshcat()
    log = simulate(scenario, meshcat=meshcat)
    assert meshcat.HasPath(f"{ARROW_PATH}/shaft")
    # The logged force is Drake's contact: k delta (1 + c delta') at rest, K (1 m - x) = 0.0099 N.
    assert np.linalg.norm(log.push_force, axis=1) == pytest.approx(1.0 / 101.0, rel=1e-6)
