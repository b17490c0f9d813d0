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
         "--seed", "3"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert (report["rounds"], report["failures"]) == (3, 0), done.stderr
    # Each round: 2 sweeps at once, 1 interrupted or killed, 1 resume; all accounted for.
    assert sum(report["outcomes"].values()) == 3 * 4
    assert report["outcomes"]["done"] >= 3
