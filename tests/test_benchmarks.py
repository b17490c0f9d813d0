"""The benchmark scripts run and print their JSON line (tiny sizes: not a timing test)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from sweep_files import write_sweep

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def run_script(name, *args):
    result = subprocess.run(
        [sys.executable, str(SCRIPTS / name), *args], capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("model", ["linear3dof", "justin"])
def test_bench_polemap(model):
    report = run_script("bench_polemap.py", "--model", model, "--grid", "4", "--naive-samples", "3")
    assert report["n_points"] == 2 * 4 * 4
    assert report["max_abs_pole_diff"] < 1e-9
    assert report["fast_points_per_s"] > 0 and report["naive_points_per_s"] > 0


def test_bench_sim():
    report = run_script("bench_sim.py", "--duration", "0.05", "--repeats", "1", "--no-cold-start")
    for case in ("e1_ideal", "e1_type12"):  # both paths, in one run
        for path in ("today", "fast"):
            assert report[f"{case}_{path}_real_time_factor"] > 0
        assert report[f"{case}_speedup"] > 0
        assert 0 <= report[f"{case}_max_deviation_rad"] <= 1e-12
    assert 0 <= report["e1_ideal_max_position_error_rad"] < 1e-3
    assert 0 < report["peak_rss_mb"] < 1500


def test_bench_step():
    report = run_script("bench_step.py", "--calls", "3", "--repeats", "1")
    for name in ("impedance_controller", "controller_plant_evaluations", "ideal_platform",
                 "admittance", "type12_velocity_law", "plant_dynamics"):
        assert report[f"{name}_us"] > 0
    # A difference of two timings: on a busy machine it may come out at or below 0.
    assert math.isfinite(report["python_calc_overhead_us"])


def test_bench_figures(tmp_path):
    report = run_script("bench_figures.py", "--duration", "0.3", "--repeats", "1", "--grid", "5",
                        "--out", str(tmp_path))
    names = ("tcp", "energy", "base", "joint", "snapshots", "comparison")
    for name in (*names, "polemap_justin", "polemap_fig4"):
        assert report[f"{name}_cpu_s"] > 0
        assert (tmp_path / f"{name}.png").read_bytes().startswith(b"\x89PNG")
    total = sum(report[f"{name}_cpu_s"] for name in names)  # the run's figures, no pole map
    assert abs(report["total_cpu_s"] - total) < 0.01
    assert report["first_total_cpu_s"] == pytest.approx(report["total_cpu_s"], abs=0.01)  # one draw
    assert report["polemap_first_cpu_s"] == pytest.approx(report["polemap_justin_cpu_s"], abs=0.01)


def test_bench_dask(tmp_path):
    report = run_script("bench_dask.py", "--sweep", str(write_sweep(tmp_path)))
    assert report["variants"] == 4 and report["bit_identical"] is True
    assert report["wall_s_1_worker"] > 0 and report["wall_s_2_workers"] > 0
    assert math.isclose(report["speedup"], report["wall_s_1_worker"] / report["wall_s_2_workers"],
                        rel_tol=0.05)  # both rounded to 0.01 s
