import argparse
import time

import numpy as np
import pytest

from pydrake.common.yaml import yaml_load_typed

from wbimp_drake.studies import sweep
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.studies.whole_body_run import apply_overrides
from wbimp_drake.scenario.schema import Scenario, load_scenario, shipped_scenario
from wbimp_drake.studies.sweep import (
    SweepConfig,
    add_sweep_parser,
    load_sweep_config,
    read_sweep,
    run_sweep,
    run_sweep_command,
)

STIFFNESSES = [0.5, 1.0, 2.0, 5.0]
# A 7 x 6 grid keeps each 3-DOF variant at a few milliseconds.
BASE_SCENARIO = """\
preset: linear3dof
polemap:
  m_adm: {lo: 0.05, hi: 5.0, n: 7, log: true}
  d_adm: {lo: 0.05, hi: 5.0, n: 6, log: true}
"""
SWEEP = """\
description: "test sweep"
scenario: base.yaml
variants:
{variants}
"""
RESULT_ARRAYS = ("max_real_uncompensated", "max_real_compensated", "m_adm", "d_adm", "stiffness")


def write_sweep(directory, stiffnesses=STIFFNESSES, extra=()):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "base.yaml").write_text(BASE_SCENARIO)
    others = "".join(f", {entry!r}" for entry in extra)
    variants = "\n".join(f'  - ["impedance.stiffness=[{k}]"{others}]' for k in stiffnesses)
    path = directory / "sweep.yaml"
    path.write_text(SWEEP.format(variants=variants))
    return path


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    return write_sweep(tmp_path_factory.mktemp("spec"))


@pytest.fixture(scope="module")
def in_process(sweep_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("in_process") / "sweep.h5"
    run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    return read_sweep(out)


def assert_same_results(a, b):
    for name in RESULT_ARRAYS:
        assert np.array_equal(a[name], b[name]), name
    assert a["labels"] == b["labels"]
    assert np.array_equal(a["done"], b["done"])


def test_in_process_results_are_the_pole_maps_of_each_variant(sweep_file, in_process):
    base = load_scenario(sweep_file.parent / "base.yaml")
    assert in_process["done"].all()
    assert in_process["labels"] == [f"variant_{i}" for i in range(4)]
    assert in_process["version"] == sweep.FORMAT_VERSION
    assert in_process["max_real_compensated"].shape == (4, 7, 6)
    np.testing.assert_array_equal(in_process["stiffness"][:, 0], STIFFNESSES)
    for i, k in enumerate(STIFFNESSES):
        variant = apply_overrides(base, [f"impedance.stiffness=[{k}]"])
        polemap = compute_polemap(variant, show_progress=False)
        for name, values in polemap.arrays().items():
            if name in RESULT_ARRAYS:
                assert np.array_equal(in_process[name][i], np.atleast_1d(values)), name
    # The sweep specification names the base scenario by its absolute path.
    spec = yaml_load_typed(schema=SweepConfig, data=in_process["sweep"])
    assert spec.scenario == str((sweep_file.parent / "base.yaml").resolve())
    resolved = yaml_load_typed(schema=Scenario, data=in_process["scenarios"][3])
    assert resolved.impedance.stiffness == [5.0]


def test_process_pool_gives_bit_identical_arrays(sweep_file, in_process, tmp_path):
    result = run_sweep(load_sweep_config(sweep_file), tmp_path / "pool.h5", workers=2,
                       show_progress=False)
    assert result.backend == "2 worker processes"
    assert_same_results(read_sweep(tmp_path / "pool.h5"), in_process)


def test_dask_cluster_gives_bit_identical_arrays(sweep_file, in_process, tmp_path):
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        result = run_sweep(load_sweep_config(sweep_file), tmp_path / "dask.h5",
                           dask_address=cluster.scheduler_address, show_progress=False)
    assert result.backend.startswith("dask at tcp://")
    assert_same_results(read_sweep(tmp_path / "dask.h5"), in_process)


def test_an_interrupted_sweep_resumes_where_it_stopped(sweep_file, in_process, tmp_path,
                                                       monkeypatch):
    computed = []  # the stiffness of each variant computed
    interrupt_at = [2]  # calls before a Ctrl+C

    def counted(scenario_yaml, exact=False):
        if len(computed) in interrupt_at:
            raise KeyboardInterrupt
        computed.append(yaml_load_typed(schema=Scenario, data=scenario_yaml).impedance.stiffness[0])
        return compute_variant(scenario_yaml, exact)

    compute_variant = sweep.compute_variant
    monkeypatch.setattr(sweep, "compute_variant", counted)
    out = tmp_path / "resumed.h5"
    config = load_sweep_config(sweep_file)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(config, out, workers=1, show_progress=False)
    partial = read_sweep(out)
    assert partial["done"].tolist() == [True, True, False, False]
    assert np.isnan(partial["max_real_compensated"][2:]).all()
    for name in RESULT_ARRAYS:
        assert np.array_equal(partial[name][:2], in_process[name][:2]), name

    computed.clear()
    interrupt_at.clear()
    result = run_sweep(config, out, workers=1, show_progress=False)
    assert computed == [2.0, 5.0]
    assert (result.computed, result.already_done, result.total) == (2, 2, 4)
    assert_same_results(read_sweep(out), in_process)


def test_resuming_with_another_specification_is_refused(sweep_file, tmp_path):
    out = tmp_path / "sweep.h5"
    run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    before = out.read_bytes()
    other = load_sweep_config(write_sweep(tmp_path / "other", stiffnesses=[0.5, 1.0, 2.0, 3.0]))
    with pytest.raises(ConfigError, match="holds a different sweep specification"):
        run_sweep(other, out, workers=1, show_progress=False)
    assert out.read_bytes() == before


def test_a_changed_base_scenario_is_refused_on_resume(tmp_path):
    path = write_sweep(tmp_path / "spec")
    out = tmp_path / "sweep.h5"
    run_sweep(load_sweep_config(path), out, workers=1, show_progress=False)
    base = path.parent / "base.yaml"
    base.write_text(base.read_text().replace("hi: 5.0, n: 7", "hi: 4.0, n: 7"))
    with pytest.raises(ConfigError, match="variant 'variant_0' now resolves to another scenario"):
        run_sweep(load_sweep_config(path), out, workers=1, show_progress=False)


def write_foreign_hdf5(path):
    import h5py

    with h5py.File(path, "w") as h5:
        h5["x"] = np.arange(3)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda path: path.write_bytes(b"\x00garbage\xff" * 100), "is not an HDF5 file"),
        (lambda path: path.write_bytes(b""), "is not an HDF5 file"),
        (lambda path: path.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\x00" * 64),
         "cannot read it as HDF5"),
        (write_foreign_hdf5, "not a wbimp sweep file"),
    ],
    ids=["garbage", "empty", "truncated_hdf5", "foreign_hdf5"],
)
def test_a_corrupt_or_foreign_output_is_refused_and_left_alone(sweep_file, tmp_path, make, message):
    out = tmp_path / "out.h5"
    make(out)
    before = out.read_bytes()
    with pytest.raises(ConfigError, match=message) as error:
        run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    assert "\n" not in str(error.value)
    assert out.read_bytes() == before


def test_a_grid_below_one_point_is_refused_with_the_memory_estimate(sweep_file, tmp_path):
    config = load_sweep_config(write_sweep(tmp_path / "spec", extra=["polemap.m_adm.n=0"]))
    out = tmp_path / "out.h5"
    with pytest.raises(ConfigError, match=r"variant 'variant_0': polemap grid m_adm.n x d_adm.n = "
                       r"0 x 6: each n must be >= 1; estimated memory: result arrays 0 B "
                       r"for 4 variants"):
        run_sweep(config, out, workers=1, show_progress=False)
    assert not out.exists()


def test_a_grid_above_the_maximum_is_refused_with_the_memory_estimate(sweep_file, tmp_path):
    out = tmp_path / "out.h5"
    with pytest.raises(ConfigError) as error:
        run_sweep(load_sweep_config(sweep_file), out, workers=1, max_points=41, show_progress=False)
    # Results: 2 maps x 4 variants x 42 points x 8 B = 2688 B. One eigenvalue chunk: all
    # 42 matrices of 8 states, 42 x (2 x 8 x 8 x 8 B + 8 x 16 B) = 48384 B.
    assert str(error.value) == (
        "variant 'variant_0': polemap grid m_adm.n x d_adm.n = 7 x 6: 42 points are above the "
        "maximum of 41 per map (--max-points); estimated memory: result arrays 2.6 KiB for 4 "
        "variants, one batched eigenvalue chunk 47.2 KiB (8 states)"
    )
    assert not out.exists()
    assert sweep.result_bytes(4, 7, 6) == 2688
    assert sweep.eigenvalue_chunk_bytes(7, 6, 8) == 48384


def test_an_unknown_key_in_a_variant_is_named(tmp_path):
    config = load_sweep_config(write_sweep(tmp_path / "spec", extra=["impedance.stifness=[1.0]"]))
    with pytest.raises(ConfigError,
                       match="variant 'variant_0': unknown scenario key 'impedance.stifness'"):
        run_sweep(config, tmp_path / "out.h5", workers=1, show_progress=False)


@pytest.mark.parametrize(
    "text, message",
    [
        ("bogus: 1\n", "unknown sweep key 'bogus'"),
        ("variants: [[a]]\n", r"variants\[0\]: each entry must be key.path=value, got 'a'"),
        ("variants: []\n", "variants must list at least one variant"),
        ("variants: [[], []]\nlabels: [a]\n", "labels: 1 labels for 2 variants"),
        ("variants: [[], []]\nlabels: [a, a]\n", "labels: 'a' names more than one variant"),
        ("model: r2d2\n", "model must be one of justin, linear3dof, got 'r2d2'"),
        ('variants: [["impedance.stiffness=[1"]]\n', "impedance.stiffness: not a YAML value"),
    ],
)
def test_bad_sweep_files_fail_in_one_line(tmp_path, text, message):
    path = tmp_path / "sweep.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as error:
        sweep.plan_sweep(load_sweep_config(path))
    assert "\n" not in str(error.value)


def test_an_unreachable_dask_scheduler_fails_within_the_timeout(sweep_file, tmp_path):
    import distributed  # noqa: F401
    out = tmp_path / "out.h5"
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"--dask: cannot reach a scheduler at "
                       r"'tcp://127.0.0.1:1' within 2 s"):
        run_sweep(load_sweep_config(sweep_file), out, dask_address="tcp://127.0.0.1:1",
                  dask_timeout=2.0, show_progress=False)
    assert time.perf_counter() - start < 5.0
    assert not out.exists()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"workers": 0}, "--workers must be a whole number >= 1, got 0"),
        ({"max_points": 0}, "--max-points must be a whole number >= 1, got 0"),
        ({"dask_address": "tcp://127.0.0.1:1", "dask_timeout": 0.0},
         "--dask-timeout must be > 0 s"),
        ({"dask_address": "tcp://127.0.0.1:1", "workers": 2},
         "--workers and --dask exclude each other"),
    ],
)
def test_bad_run_arguments(sweep_file, tmp_path, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        run_sweep(load_sweep_config(sweep_file), tmp_path / "out.h5", show_progress=False, **kwargs)


def sweep_parser():
    parser = argparse.ArgumentParser(prog="wbimp")
    add_sweep_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def test_the_command_writes_the_file_and_says_what_it_did(sweep_file, in_process, tmp_path, capsys):
    out = tmp_path / "cli" / "sweep.h5"
    args = sweep_parser().parse_args(
        ["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]
    )
    assert run_sweep_command(args) == 0
    assert_same_results(read_sweep(out), in_process)
    printed = capsys.readouterr().out
    assert f"wrote {out}: 4 variants computed now, 0 already done, 4 in all (in-process)" in printed
    assert run_sweep_command(args) == 0
    assert "0 variants computed now, 4 already done" in capsys.readouterr().out


def test_the_command_line_defaults():
    args = sweep_parser().parse_args(["sweep", "s.yaml", "--out", "o.h5"])
    assert (args.workers, args.dask, args.dask_timeout, args.max_points) == (
        None, None, 10.0, sweep.MAX_GRID_POINTS
    )


def test_the_shipped_3dof_stiffness_sweep(tmp_path):
    path = shipped_scenario("sweep_linear3dof_stiffness.yaml")
    run_sweep(load_sweep_config(path), tmp_path / "k.h5", workers=1, show_progress=False)
    data = read_sweep(tmp_path / "k.h5")
    assert data["labels"] == ["K_0.5", "K_1", "K_2", "K_5"]
    np.testing.assert_array_equal(data["stiffness"][:, 0], STIFFNESSES)
    assert data["max_real_compensated"].shape == (4, 81, 81)
    # Fig. 4: with compensation the whole grid is stable, without it part of it is not.
    tolerance = data["marginal_tolerance"][:, None, None]
    assert np.all(data["max_real_compensated"] < -tolerance)
    assert np.all((data["max_real_uncompensated"] > tolerance).any(axis=(1, 2)))


def test_the_shipped_justin_posture_sweep_resolves():
    plan = sweep.plan_sweep(load_sweep_config(shipped_scenario("sweep_justin_postures.yaml")))
    assert plan.labels == ["nominal", "torso_forward", "torso_upright"]
    assert plan.shape == (15, 15)
    postures = [yaml_load_typed(schema=Scenario, data=t).robot.posture for t in plan.scenarios]
    assert postures[0] == load_scenario(shipped_scenario("justin.yaml")).robot.posture
    assert postures[1][4:6] == [-0.6, 1.2]
    assert postures[2][4:6] == [0.0, 0.4]


def test_a_grid_below_one_point_in_the_base_scenario_file_gives_the_estimate_too(tmp_path):
    path = write_sweep(tmp_path / "spec")
    base = path.parent / "base.yaml"
    base.write_text(base.read_text().replace("hi: 5.0, n: 6", "hi: 5.0, n: 0"))
    with pytest.raises(ConfigError, match=r"base scenario '.*base.yaml': polemap grid m_adm.n x "
                       r"d_adm.n = 7 x 0: each n must be >= 1; estimated memory"):
        sweep.plan_sweep(load_sweep_config(path))


def test_a_sweep_file_that_is_not_yaml_fails_in_one_line(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text("variants: [[a\n")
    with pytest.raises(ConfigError, match="not valid YAML") as error:
        load_sweep_config(path)
    assert "\n" not in str(error.value)


def test_the_shipped_platform_lag_sweep_runs(tmp_path):
    spec = load_sweep_config(shipped_scenario("sweep_justin_platform_lag.yaml"))
    plan = sweep.plan_sweep(spec)
    assert plan.labels == ["ideal", "lag_20", "lag_5", "lag_2", "lag_20_delay_0.1",
                           "lag_20_delay_0.2"]
    platforms = [yaml_load_typed(schema=Scenario, data=t).platform for t in plan.scenarios]
    assert [p.kind for p in platforms] == ["ideal"] + ["lag"] * 5
    assert [(p.lag.bandwidth, p.lag.delay) for p in platforms[1:]] == [
        (20.0, 0.0), (5.0, 0.0), (2.0, 0.0), (20.0, 0.1), (20.0, 0.2)]
    # Coarse, to run: without a delay compensation keeps every map stable, and the
    # lag widens the unstable region of the uncompensated loop.
    spec.variants, spec.labels = spec.variants[:4], spec.labels[:4]
    spec.overrides = ["polemap.m_adm.n=5", "polemap.d_adm.n=5"]
    run_sweep(spec, tmp_path / "lag.h5", workers=1, show_progress=False)
    data = read_sweep(tmp_path / "lag.h5")
    assert data["max_real_compensated"].shape == (4, 5, 5)
    tolerance = data["marginal_tolerance"][:, None, None]
    assert np.all(data["max_real_compensated"] < -tolerance)
    unstable = (data["max_real_uncompensated"] > tolerance).mean(axis=(1, 2))
    assert unstable[2] > unstable[0]  # 5 rad/s against the ideal platform
