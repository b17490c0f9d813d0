"""Running a sweep (wbimp_drake/studies/sweep/run.py and ``wbimp sweep``): the maps of
each variant, resuming bit for bit, one writer per file."""

import subprocess
import sys

import numpy as np
import pytest

from pydrake.common.yaml import yaml_load_typed

from sweep_files import DUPLICATES_COMPUTED_AS, STIFFNESSES, assert_same_results, write_sweep
from sweep_files import duplicates_file, duplicates_in_one_go  # noqa: F401 (fixtures)
from sweep_files import in_process, sweep_file  # noqa: F401 (fixtures)
from wbimp_drake import cli
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.sweep import backends, load_sweep_config, plan_sweep, read_sweep
from wbimp_drake.studies.sweep import run_sweep, store
from wbimp_drake.scenario.overrides import apply_overrides


def test_in_process_results_are_the_pole_maps_of_each_variant(sweep_file, in_process):
    base = load_scenario(sweep_file.parent / "base.yaml")
    assert in_process["done"].all()
    assert in_process["labels"] == [f"variant_{i}" for i in range(4)]
    assert in_process["max_real_compensated"].shape == (4, 7, 6)
    np.testing.assert_array_equal(in_process["stiffness"][:, 0], STIFFNESSES)
    for i, k in enumerate(STIFFNESSES):
        variant = apply_overrides(base, [f"impedance.stiffness=[{k}]"])
        for name, values in compute_polemap(variant, show_progress=False).arrays().items():
            assert np.array_equal(np.atleast_1d(in_process[name][i]), np.atleast_1d(values)), name
    resolved = yaml_load_typed(schema=Scenario, data=in_process["scenarios"][3])
    assert resolved.impedance.stiffness == [5.0]


def test_an_interrupted_sweep_resumes_where_it_stopped(sweep_file, in_process, tmp_path,
                                                       monkeypatch):
    computed = []  # the stiffness of each variant computed
    interrupt_at = [2]  # calls before a Ctrl+C

    def counted(scenario_yaml, exact=False):
        if len(computed) in interrupt_at:
            raise KeyboardInterrupt
        computed.append(yaml_load_typed(schema=Scenario, data=scenario_yaml).impedance.stiffness[0])
        return compute_variant(scenario_yaml, exact)

    compute_variant = backends.compute_variant
    monkeypatch.setattr(backends, "compute_variant", counted)
    out = tmp_path / "resumed.h5"
    config = load_sweep_config(sweep_file)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(config, out, workers=1, show_progress=False)
    partial = read_sweep(out)
    assert partial["done"].tolist() == [True, True, False, False]
    assert np.isnan(partial["max_real_compensated"][2:]).all()
    for name in ("max_real_uncompensated", "max_real_compensated", "m_adm", "d_adm"):
        assert np.array_equal(partial[name][:2], in_process[name][:2]), name
    assert not (tmp_path / ".resumed.h5.lock").exists()

    computed.clear()
    interrupt_at.clear()
    result = run_sweep(config, out, workers=1, show_progress=False)
    assert computed == [2.0, 5.0]
    assert (result.computed, result.already_done, result.total) == (2, 2, 4)
    assert_same_results(read_sweep(out), in_process)


def counting_compute(monkeypatch):
    """The scenario texts backends.compute_variant is called with, from now on."""
    calls = []
    compute_variant = backends.compute_variant

    def counted(scenario_yaml, exact=False):
        calls.append(scenario_yaml)
        return compute_variant(scenario_yaml, exact)

    monkeypatch.setattr(backends, "compute_variant", counted)
    return calls


def test_variants_of_one_computation_are_computed_once(duplicates_file, duplicates_in_one_go,
                                                       tmp_path, monkeypatch):
    calls = counting_compute(monkeypatch)
    config = load_sweep_config(duplicates_file)
    result = run_sweep(config, tmp_path / "out.h5", workers=1, show_progress=False)
    plan = plan_sweep(config)
    assert calls == [plan.scenarios[i] for i in (0, 2, 5, 6)]
    assert (result.computed, result.computations) == (7, 4)
    assert "7 variants computed now (4 distinct), 0 already done, 7 in all" in result.summary()
    data = read_sweep(tmp_path / "out.h5")
    assert data["done"].all()
    assert data["scenarios"] == plan.scenarios
    # Each variant holds the arrays its own scenario computes.
    for index, scenario_yaml in enumerate(plan.scenarios):
        scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml).validate()
        for name, values in compute_polemap(scenario, show_progress=False).arrays().items():
            assert np.array_equal(np.atleast_1d(data[name][index]), np.atleast_1d(values)), name
    maps = data["max_real_uncompensated"]
    for index, first in enumerate(DUPLICATES_COMPUTED_AS):
        assert np.array_equal(maps[index], maps[first])
    assert not np.array_equal(maps[5], maps[6])  # an active error's seeds: two models
    assert_same_results(data, duplicates_in_one_go)


class ProgressRecord:
    """Stands for tqdm in store: records the bar's total, start and steps."""

    bars = []

    def __init__(self, *, total, initial, **kwargs):
        self.total, self.initial, self.steps = total, initial, 0
        ProgressRecord.bars.append(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n):
        self.steps += n


def test_a_file_stopped_between_two_twins_resumes_to_the_same_file(
        duplicates_file, duplicates_in_one_go, tmp_path, monkeypatch):
    # Ctrl+C after the first variant is stored, before its twin's checksum is: the
    # twin is pending though its computation is done (so is a file started before
    # variants were shared). It is computed again, with the computations still due.
    results_digest, digests = store.results_digest, []

    def interrupted(arrays, stiffness_size):
        if len(digests) == 1:
            raise KeyboardInterrupt
        digests.append(results_digest(arrays, stiffness_size))
        return digests[-1]

    monkeypatch.setattr(store, "results_digest", interrupted)
    config, out = load_sweep_config(duplicates_file), tmp_path / "resumed.h5"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(config, out, workers=1, show_progress=False)
    assert read_sweep(out)["done"].tolist() == [True] + [False] * 6
    monkeypatch.setattr(store, "results_digest", results_digest)

    calls = counting_compute(monkeypatch)
    monkeypatch.setattr(store, "tqdm", ProgressRecord)
    ProgressRecord.bars.clear()
    result = run_sweep(config, out, workers=1, show_progress=False)
    plan = plan_sweep(config)
    assert calls == [plan.scenarios[i] for i in (1, 2, 5, 6)]
    assert (result.computed, result.computations, result.already_done) == (6, 4, 1)
    [bar] = ProgressRecord.bars  # it counts the variants written
    assert (bar.total, bar.initial, bar.steps) == (7, 1, 6)
    assert_same_results(read_sweep(out), duplicates_in_one_go)


def test_ctrl_c_says_what_is_saved(sweep_file, tmp_path, monkeypatch, capsys):
    def interrupted(scenario_yaml, exact=False):
        raise KeyboardInterrupt

    monkeypatch.setattr(backends, "compute_variant", interrupted)
    out = tmp_path / "sweep.h5"
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]) == 130
    assert capsys.readouterr().err.splitlines()[0] == (
        f"wbimp sweep: 0 of 4 variants are saved in {out}; run the same command again to continue"
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"workers": 0}, "--workers must be a whole number >= 1, got 0"),
        ({"max_points": 0}, "--max-points must be a whole number >= 1, got 0"),
        ({"dask_address": "tcp://127.0.0.1:1", "dask_timeout": 0.0},
         "--dask-timeout must be a number of seconds > 0, got 0.0"),
        ({"dask_address": "tcp://127.0.0.1:1", "dask_timeout": float("nan")},
         "--dask-timeout must be a number of seconds > 0, got nan"),
        ({"dask_address": "tcp://127.0.0.1:1", "workers": 2},
         "--workers and --dask exclude each other"),
    ],
)
def test_bad_run_arguments(sweep_file, tmp_path, kwargs, message):
    with pytest.raises(ConfigError, match=message):
        run_sweep(load_sweep_config(sweep_file), tmp_path / "out.h5", show_progress=False, **kwargs)
    assert sorted(tmp_path.iterdir()) == []


def test_the_command_writes_the_file_and_says_what_it_did(sweep_file, in_process, tmp_path, capsys):
    out = tmp_path / "cli" / "sweep.h5"
    argv = ["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]
    assert cli.main(argv) == 0
    assert_same_results(read_sweep(out), in_process)
    printed = capsys.readouterr().out
    assert f"wrote {out}: 4 variants computed now, 0 already done, 4 in all (in-process)" in printed
    assert cli.main(argv) == 0
    assert "0 variants computed now, 4 already done" in capsys.readouterr().out
    assert sorted(p.name for p in out.parent.iterdir()) == ["sweep.h5"]


def test_the_command_line_defaults():
    args = cli.make_parser().parse_args(["sweep", "s.yaml", "--out", "o.h5"])
    assert (args.workers, args.dask, args.dask_timeout, args.max_points) == (None, None, 10.0, None)


def sweep_process(sweep_file, out):
    return subprocess.Popen(
        [sys.executable, "-m", "wbimp_drake.cli", "sweep", str(sweep_file), "--out", str(out),
         "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def test_two_sweeps_into_one_new_file_one_wins_the_other_says_why(tmp_path):
    # Different specifications: at most one may write the file, the other exits 2 in one
    # line (the lock's holder, or the other specification once the first is done).
    first = write_sweep(tmp_path / "a", stiffnesses=[0.5, 1.0, 2.0, 5.0])
    second = write_sweep(tmp_path / "b", stiffnesses=[0.7, 1.5, 3.0, 4.0])
    out = tmp_path / "out.h5"
    processes = [sweep_process(first, out), sweep_process(second, out)]
    outcomes = [(p.wait(timeout=120), *p.communicate()) for p in processes]
    assert sorted(status for status, _, _ in outcomes) == [0, 2], outcomes
    winner = [status for status, _, _ in outcomes].index(0)
    _, _, err = outcomes[1 - winner]
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert ("is being written by another sweep (pid " in err
            or "holds a different sweep specification" in err), err
    data = read_sweep(out)
    assert data["done"].all()
    stiffnesses = [[0.5, 1.0, 2.0, 5.0], [0.7, 1.5, 3.0, 4.0]][winner]
    np.testing.assert_array_equal(data["stiffness"][:, 0], stiffnesses)
    config = load_sweep_config([first, second][winner])
    run_sweep(config, tmp_path / "alone.h5", workers=1, show_progress=False)
    assert_same_results(data, read_sweep(tmp_path / "alone.h5"))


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


def test_the_shipped_platform_lag_sweep_runs(tmp_path):
    from wbimp_drake.studies.sweep import plan_sweep

    spec = load_sweep_config(shipped_scenario("sweep_justin_platform_lag.yaml"))
    plan = plan_sweep(spec)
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


def test_ctrl_c_while_pydrake_loads_is_an_interruption(sweep_file, tmp_path, monkeypatch, capsys):
    # A KeyboardInterrupt inside an extension module's initialization surfaces as
    # ImportError("initialization failed"); an ImportError of its own is not hidden.
    def interrupted_import(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ImportError("initialization failed")

    def missing(args):
        raise ImportError("no module named nothing")

    argv = ["sweep", str(sweep_file), "--out", str(tmp_path / "o.h5")]
    monkeypatch.setattr(cli, "run_sweep_command", interrupted_import)
    assert cli.main(argv) == 130
    assert "wbimp sweep: interrupted" in capsys.readouterr().err
    monkeypatch.setattr(cli, "run_sweep_command", missing)
    with pytest.raises(ImportError, match="no module named nothing"):
        cli.main(argv)


def test_ctrl_c_while_the_arguments_are_parsed_is_an_interruption(monkeypatch, capsys):
    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "make_parser", interrupted)
    assert cli.main(["sweep", "s.yaml", "--out", "o.h5"]) == 130
    assert capsys.readouterr().err == "wbimp: interrupted\n"
