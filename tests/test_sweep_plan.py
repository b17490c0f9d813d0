"""Planning a sweep (wbimp_drake/studies/sweep/plan.py) and the grid cap it shares with
``wbimp polemap`` (wbimp_drake.analysis.polemap.check_grid_size)."""

import numpy as np
import pytest

from pydrake.common.yaml import yaml_load_typed

from sweep_files import DUPLICATES, DUPLICATES_COMPUTED_AS, STIFFNESSES, write_sweep, write_variants
from wbimp_drake import cli
from wbimp_drake.analysis import polemap
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.sweep import SweepConfig, SweepPlan, load_sweep_config, plan_sweep
from wbimp_drake.studies.sweep import run_sweep
from wbimp_drake.studies.sweep.plan import computation_key


def test_each_variant_is_the_base_with_its_overrides(tmp_path):
    plan = plan_sweep(load_sweep_config(write_sweep(tmp_path)))
    base = load_scenario(tmp_path / "base.yaml")
    assert plan.labels == [f"variant_{i}" for i in range(4)]
    assert plan.shape == (7, 6)
    assert plan.stiffness_size == 1
    for text, k, (m_values, d_values) in zip(plan.scenarios, STIFFNESSES, plan.grids):
        resolved = yaml_load_typed(schema=Scenario, data=text)
        assert resolved.impedance.stiffness == [k]
        assert resolved.admittance == base.admittance
        np.testing.assert_array_equal(m_values, base.polemap.m_adm.values())
        np.testing.assert_array_equal(d_values, base.polemap.d_adm.values())
    spec = yaml_load_typed(schema=SweepConfig, data=plan.spec)
    assert spec.scenario == str((tmp_path / "base.yaml").resolve())


def test_a_grid_below_one_point_names_the_variant_and_the_field(tmp_path):
    config = load_sweep_config(write_sweep(tmp_path / "spec", extra=["polemap.m_adm.n=0"]))
    out = tmp_path / "out.h5"
    with pytest.raises(ConfigError, match=r"^variant 'variant_0': polemap.m_adm.n must be a "
                       r"whole number >= 1, got 0$"):
        run_sweep(config, out, workers=1, show_progress=False)
    assert not out.exists()


def test_a_grid_below_one_point_in_the_base_scenario_file_is_named(tmp_path):
    path = write_sweep(tmp_path / "spec")
    base = path.parent / "base.yaml"
    base.write_text(base.read_text().replace("hi: 5.0, n: 6", "hi: 5.0, n: 0"))
    with pytest.raises(ConfigError, match=r"polemap.d_adm.n must be a whole number >= 1, got 0"):
        plan_sweep(load_sweep_config(path))


def test_variants_of_different_grid_shapes_are_refused(tmp_path):
    config = load_sweep_config(write_sweep(tmp_path))
    config.variants[2] = config.variants[2] + ["polemap.d_adm.n=5"]
    with pytest.raises(ConfigError, match=r"variant 'variant_2': its grid is 7 x 5, the first "
                       r"variant's 7 x 6; one sweep file holds maps of one shape"):
        plan_sweep(config)


def test_a_grid_above_the_maximum_is_refused_with_the_memory_estimate(tmp_path):
    out = tmp_path / "out.h5"
    config = load_sweep_config(write_sweep(tmp_path / "spec"))
    with pytest.raises(ConfigError) as error:
        run_sweep(config, out, workers=1, max_points=41, show_progress=False)
    # Results: 2 maps x 4 variants x 42 points x 8 B = 2688 B. One eigenvalue chunk: all
    # 42 matrices of 8 states, 42 x (2 x 8 x 8 x 8 B + 8 x 16 B) = 48384 B.
    assert str(error.value) == (
        "variant 'variant_0': polemap grid m_adm.n x d_adm.n = 7 x 6: 42 points are above the "
        "maximum of 41 per map (--max-points); estimated memory: result arrays 2.6 KiB for 4 "
        "variants, one batched eigenvalue chunk 47.2 KiB (8 states)"
    )
    assert not out.exists()
    plan_sweep(config, max_points=42)  # the cap itself is accepted


@pytest.mark.parametrize("max_points", [0, -3, True, 2.5])
def test_a_bad_cap_is_refused(max_points):
    with pytest.raises(ConfigError, match="--max-points must be a whole number >= 1"):
        polemap.check_grid_size(preset("linear3dof"), max_points)


def test_the_polemap_command_applies_the_same_cap(tmp_path, capsys):
    # 10^10 points would need 149 GiB for the two maps: refused before anything is
    # computed or written.
    out = tmp_path / "map"
    argv = ["polemap", "--m-adm", "0.1:1:100000", "--d-adm", "0.1:1:100000", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    # One chunk: one row of 100000 matrices, 100000 x 1152 B = 109.9 MiB.
    assert err == (
        "wbimp polemap: error: polemap grid m_adm.n x d_adm.n = 100000 x 100000: "
        "10,000,000,000 points are above the maximum of 4,000,000 per map (--max-points); "
        "estimated memory: result arrays 149.0 GiB, one batched eigenvalue chunk 109.9 MiB "
        "(8 states)\n"
    )
    assert not out.exists()
    assert cli.main(["polemap", "--m-adm", "0.1:1:5", "--d-adm", "0.1:1:4", "--max-points",
                     "19", "--out", str(out)]) == 2
    assert "20 points are above the maximum of 19" in capsys.readouterr().err
    assert not out.exists()


def test_the_help_names_the_default_cap(capsys):
    for command in ("polemap", "sweep"):
        with pytest.raises(SystemExit):
            cli.main([command, "--help"])
        help_text = " ".join(capsys.readouterr().out.split())
        assert f"(default: {polemap.MAX_GRID_POINTS:,})" in help_text
    args = cli.make_parser().parse_args(["polemap", "--out", "x"])
    assert args.max_points is None  # check_grid_size's default then applies


def test_an_unknown_key_in_a_variant_is_named(tmp_path):
    config = load_sweep_config(write_sweep(tmp_path / "spec", extra=["impedance.stifness=[1.0]"]))
    with pytest.raises(ConfigError,
                       match="variant 'variant_0': unknown scenario key 'impedance.stifness'"):
        plan_sweep(config)


def test_the_shipped_justin_posture_sweep_resolves():
    plan = plan_sweep(load_sweep_config(shipped_scenario("sweep_justin_postures.yaml")))
    assert plan.labels == ["nominal", "torso_forward", "torso_upright"]
    assert plan.shape == (15, 15)
    postures = [yaml_load_typed(schema=Scenario, data=t).robot.posture for t in plan.scenarios]
    assert postures[0] == load_scenario(shipped_scenario("justin.yaml")).robot.posture
    assert postures[1][4:6] == [-0.6, 1.2]
    assert postures[2][4:6] == [0.0, 0.4]


def model_error(*assignments):
    return [f"impedance.model_error.{a}" for a in assignments]


@pytest.mark.parametrize(
    "first, second, same",
    [
        # Inactive (every scale 0): the seed and the draw draw nothing.
        (model_error("seed=0"), model_error("seed=7"), True),
        (model_error("seed=3"), model_error("draw=fixed", "seed=1"), True),
        (model_error("mass_scale=0.0", "seed=2"), [], True),
        # Active: another seed is another draw, and another scale another model.
        (model_error("mass_scale=0.1", "seed=0"), model_error("mass_scale=0.1", "seed=1"), False),
        (model_error("com_shift=0.01", "seed=0"), model_error("com_shift=0.01", "seed=1"), False),
        (model_error("mass_scale=0.1"), model_error("mass_scale=0.1", "draw=fixed"), False),
        (model_error("mass_scale=0.1"), [], False),
        (["impedance.stiffness=[1.0]"], ["impedance.stiffness=[2.0]"], False),
    ],
)
def test_the_computation_key_ignores_only_what_cannot_change_the_maps(first, second, same):
    base = preset("linear3dof")
    keys = [computation_key(apply_overrides(base, a)) for a in (first, second)]
    assert (keys[0] == keys[1]) is same


def test_the_computation_key_leaves_the_scenario_as_it_is():
    scenario = apply_overrides(preset("linear3dof"), model_error("seed=5", "draw=fixed"))
    computation_key(scenario)
    error = scenario.impedance.model_error
    assert (error.seed, error.draw) == (5, "fixed")


def test_variants_of_one_computation_are_computed_as_their_first(tmp_path):
    plan = plan_sweep(load_sweep_config(write_variants(tmp_path, DUPLICATES)))
    assert plan.computed_as == DUPLICATES_COMPUTED_AS
    # Each variant keeps its own resolved scenario (the file stores and checks them).
    seeds = [yaml_load_typed(schema=Scenario, data=t).impedance.model_error.seed
             for t in plan.scenarios]
    assert seeds == [0, 1, 2, 0, 0, 0, 1]
    assert plan.to_compute(range(7)) == [0, 2, 5, 6]
    # Resumed with the first of a computation done: its next pending twin computes it.
    assert plan.to_compute([1, 3, 4, 6]) == [1, 4, 6]
    shared = plan.shared([(1, "a"), (6, "c"), (4, "b")], [1, 3, 4, 6])
    assert list(shared) == [(1, "a"), (3, "a"), (6, "c"), (4, "b")]


def test_a_plan_made_in_code_computes_each_variant_on_its_own():
    # studies/robustness.py makes the random robots' plan without planning it.
    plan = SweepPlan(config=SweepConfig(), spec="", labels=["a", "b", "c"],
                     scenarios=["x", "x", "y"], grids=[], shape=(1, 1), stiffness_size=1)
    assert plan.computed_as == [0, 1, 2]
    assert plan.to_compute([0, 1, 2]) == [0, 1, 2]


@pytest.mark.parametrize("name, variants, computations", [
    ("sweep_justin_model_error_mc.yaml", 96, 96 - 15),
    ("sweep_justin_model_error.yaml", 24, 24 - 3),
])
def test_the_robustness_sweeps_compute_the_exact_model_once(name, variants, computations):
    # At eps = 0 every draw is the exact model: computed once, as its seed 0.
    plan = plan_sweep(load_sweep_config(shipped_scenario(name)))
    assert len(plan.labels) == variants
    assert len(plan.to_compute(range(variants))) == computations
    for label, first in zip(plan.labels, plan.computed_as):
        expected = "eps_0.000_seed_0" if label.startswith("eps_0.000_") else label
        assert plan.labels[first] == expected
