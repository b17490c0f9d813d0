"""scripts/soak_sweep.py, three rounds: concurrent, interrupted and killed sweeps into one
file end with the uninterrupted run's file, bit for bit."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "soak_sweep.py"


def test_three_soak_rounds_end_with_the_uninterrupted_file():
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--rounds", "3", "--concurrent", "2", "--interrupts", "1",
         "--seed", "3", "--dask-every", "0"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert (report["rounds"], report["failures"]) == (3, 0), done.stderr
    # Each round: 2 sweeps at once, 1 interrupted or killed, 1 of the edited model if the
    # file exists by then (refused), 1 resume; all accounted for.
    edited = report["outcomes"].get("refused_model_changed", 0)
    assert sum(report["outcomes"].values()) == 3 * 4 + edited and edited <= 3
    assert (report["lost"], report["mixed"], report["hangs"]) == (0, 0, 0)
    assert report["outcomes"]["done"] >= 3
