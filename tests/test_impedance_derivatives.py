"""The AutoDiffXd controller through the compiled law (complex-step derivatives,
common/complex_step.py) against the same law in numpy on AutoDiffXd object arrays:
every output's value and derivatives, on random states and random derivative
directions, for the three robots, both compensation modes, the null-space tasks
acting, and where the singularity regularization acts."""

import dataclasses

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

from impedance_at_state import LawAtState
from wbimp_drake.common import complex_step
from wbimp_drake.control import impedance_config
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_law import autodiff_law
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

WIDTH = 6  # random derivative directions
OUTPUTS = ("tau_virt", "tau_q", "tau_comp")


def _scenario(name):
    return load_scenario(shipped_scenario("tiago.yaml")) if name == "tiago" else preset(name)


def _config(name, nullspace):
    config = _scenario(name).impedance
    if nullspace and name == "justin":  # the avoidance acts: m_0 above the posture's m
        config = dataclasses.replace(config, nullspace=dataclasses.replace(
            config.nullspace, manipulability_threshold=1.0))
    if nullspace and name == "tiago":
        config = dataclasses.replace(config, nullspace=dataclasses.replace(
            config.nullspace, torso_joints=["torso_lift_joint"], torso_stiffness=[80.0],
            torso_damping=[10.0], manipulability_gain=500.0, manipulability_threshold=1.0,
            manipulability_joints=[f"arm_{k}_joint" for k in range(1, 8)]))
    return config


def _random(rng, values, scale=1.0):
    """An AutoDiffXd vector at ``values`` with random derivatives over WIDTH directions."""
    values = np.asarray(values, dtype=float)
    return InitializeAutoDiff(values.reshape(-1, 1),
                              scale * rng.standard_normal((values.size, WIDTH))).ravel()


def _outputs(system, inputs):
    context = system.CreateDefaultContext()
    system.set_compensation(context, inputs.pop("_compensation"))
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(context, value)
    return {name: system.GetOutputPort(name).Eval(context) for name in OUTPUTS}


def _both_paths(controller, inputs, monkeypatch):
    """The outputs of the AutoDiffXd controller by each path (complex steps counted)."""
    calls = []
    original = complex_step.derivatives_call
    monkeypatch.setattr(complex_step, "derivatives_call",
                        lambda *a: calls.append(1) or original(*a))
    results = {}
    for kind in ("object_arrays", "complex_step"):
        with autodiff_law(kind):
            system = controller.ToAutoDiffXd()
        count = len(calls)
        results[kind] = _outputs(system, dict(inputs))
        assert (len(calls) > count) == (kind == "complex_step")
    return results


def _inputs(rng, robot_plants, controller, compensation):
    model = robot_plants.model
    q = model.posture + 0.05 * rng.standard_normal(model.num_positions)
    v = 0.3 * rng.standard_normal(model.num_velocities)
    nr = model.num_base
    return {"state": _random(rng, np.concatenate([q, v])),
            "rdd_des": _random(rng, rng.standard_normal(nr)),
            "m_adm": _random(rng, 5.0 + rng.random(nr), 0.5),
            "tcp_des": _random(rng, controller.default_tcp_des(), 0.01),
            "_compensation": compensation}


def _assert_equal(results, compensation=True):
    for name in OUTPUTS:
        reference, fast = results["object_arrays"][name], results["complex_step"][name]
        values, gradient = ExtractValue(reference).ravel(), ExtractGradient(reference)
        scale = max(1.0, np.abs(values).max(), np.abs(gradient).max())
        np.testing.assert_allclose(ExtractValue(fast).ravel(), values, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(ExtractGradient(fast), gradient, rtol=0, atol=1e-10 * scale)
        if compensation or name != "tau_comp":  # derivatives to compare (tau_comp off: 0)
            assert np.abs(gradient).max() > 0, name


CASES = [(name, compensation, nullspace) for name in ("justin", "tiago", "linear3dof")
         for compensation in (True, False) for nullspace in (True, False)
         if nullspace or name != "linear3dof"]


@pytest.mark.parametrize("name, compensation, nullspace", CASES)
def test_outputs_and_derivatives_equal_the_object_array_path(name, compensation, nullspace,
                                                             monkeypatch):
    rng = np.random.default_rng(25)
    robot_plants = RobotPlants(_scenario(name).robot)
    config = _config(name, nullspace)
    controller = WholeBodyImpedanceController(robot_plants, config, compiled=True)
    for _ in range(2):
        inputs = _inputs(rng, robot_plants, controller, compensation)
        if nullspace and name != "linear3dof":  # the avoidance acts at this state
            state = ExtractValue(inputs["state"]).ravel()
            law = LawAtState(robot_plants, config, state)
            assert law.setup.avoidance.threshold - law.manipulability() > 0
        _assert_equal(_both_paths(controller, inputs, monkeypatch), compensation)


@pytest.mark.parametrize("design", ["whole_body", "block"])
def test_equal_with_the_whole_body_damping_designs(design, monkeypatch):
    rng = np.random.default_rng(3)
    robot_plants = RobotPlants(_scenario("justin").robot)
    config = dataclasses.replace(_config("justin", True), damping_design=design)
    controller = WholeBodyImpedanceController(robot_plants, config, compiled=True)
    _assert_equal(_both_paths(controller, _inputs(rng, robot_plants, controller, True),
                              monkeypatch))


@pytest.mark.parametrize("name", ["justin", "linear3dof"])
def test_equal_where_the_singularity_regularization_acts(name, monkeypatch):
    # A regularization above the smallest eigenvalue of J Mbar^-1 J^T, which it then lifts.
    monkeypatch.setattr(impedance_config, "TASK_INERTIA_REGULARIZATION", 5.0)
    rng = np.random.default_rng(7)
    robot_plants = RobotPlants(_scenario(name).robot)
    config = dataclasses.replace(_config(name, True), damping="double_diagonalization")
    controller = WholeBodyImpedanceController(robot_plants, config, compiled=True)
    inputs = _inputs(rng, robot_plants, controller, True)
    state, m_adm = ExtractValue(inputs["state"]).ravel(), ExtractValue(inputs["m_adm"]).ravel()
    law = LawAtState(robot_plants, config, state, m_adm=m_adm)
    M_qq_inv = numerics.upper_inverse(law.robot.M, law.setup.nr)
    J = law.task_jacobian()
    inner = J @ numerics.solve_inertia_bar_columns(m_adm, M_qq_inv, np.ascontiguousarray(J.T))
    assert np.linalg.eigvalsh(inner).min() < law.setup.regularization
    _assert_equal(_both_paths(controller, inputs, monkeypatch))


def test_tangents_round_trip_and_a_kernel_of_nested_tuples():
    x = InitializeAutoDiff(np.array([[1.0], [2.0]]), np.array([[1.0, 0.0, 2.0], [0.0, 0.0, 3.0]]))
    pair = numerics.CompensationScales(1.0, 2.0, 3.0)  # constants pass through

    def kernel(nested, scales):
        a, (b,) = nested
        return a * b * scales.coriolis, (a[0] * a[0]).real

    product, real = complex_step.derivatives_call(kernel, (x.ravel(), (x.ravel(),)), pair)
    np.testing.assert_allclose(product.value, [2.0, 8.0], rtol=0)
    # d(2 x_i^2) = 4 x_i dx_i; the second direction moves nothing.
    np.testing.assert_allclose(product.derivatives, [[4.0, 0.0, 8.0], [0.0, 0.0, 24.0]], rtol=1e-15)
    assert isinstance(real, float)  # a real result is passed as it is
    back = complex_step.to_autodiff(product)
    np.testing.assert_allclose(ExtractGradient(back), product.derivatives, rtol=0)
    scalar = complex_step.to_autodiff(complex_step.tangent_of(AutoDiffXd(3.0, np.array([1.0]))))
    assert isinstance(scalar, AutoDiffXd) and scalar.value() == 3.0


def test_mismatched_derivative_widths_are_refused():
    a = InitializeAutoDiff(np.ones((1, 1)), np.ones((1, 2))).ravel()
    b = InitializeAutoDiff(np.ones((1, 1)), np.ones((1, 3))).ravel()
    with pytest.raises(ValueError, match="widths differ"):
        complex_step.derivatives_call(lambda u, w: u * w, a, b)


@pytest.mark.parametrize("hierarchy", ["single", "strict"])
def test_equal_with_the_self_collision_avoidance_acting(hierarchy, monkeypatch):
    from test_self_collision import HAND_AT_CHEST
    from wbimp_drake.control.impedance_law import collision_points
    from wbimp_drake.control.self_collision import pair_distances

    scenario = preset("justin")
    nullspace = scenario.impedance.nullspace
    nullspace.self_collision.gain, nullspace.hierarchy = 3000.0, hierarchy
    nullspace.manipulability_threshold = 1.0  # the singularity avoidance acts too
    robot_plants = RobotPlants(scenario.robot)
    controller = WholeBodyImpedanceController(robot_plants, scenario.impedance, compiled=True)
    rng = np.random.default_rng(5)
    inputs = _inputs(rng, robot_plants, controller, True)
    q = np.array(HAND_AT_CHEST) + 0.01 * rng.standard_normal(len(HAND_AT_CHEST))
    v = ExtractValue(inputs["state"]).ravel()[q.size:]
    inputs["state"] = _random(rng, np.concatenate([q, v]))
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    task = controller._setup.collision
    assert pair_distances(task, collision_points(plant, context, task)[0]).min() < task.activation
    _assert_equal(_both_paths(controller, inputs, monkeypatch))
