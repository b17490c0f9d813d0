"""Ctrl+C during a fast-path run: exit 130 and one line, never a SystemError."""

import json
import os
import resource
import signal
import subprocess
import sys
import time

from wbimp_drake.common.interrupts import deferred_interrupt

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "WBIMP_NUMBA_BACKGROUND": "0"}  # the fast path, compiled if need be


def test_a_sigint_inside_the_block_is_noted_not_raised():
    with deferred_interrupt() as noted:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        assert noted == [signal.SIGINT]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def _run_argv(out, duration):
    return [sys.executable, "-m", "wbimp_drake.cli", "run", "diagrams/justin_e1.yaml",
            "--no-html", "--set", f"simulation.duration={duration}", "--out", str(out)]


def _children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _cpu_seconds(pid):
    """User + system CPU time of a running process, from /proc."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_ctrl_c_during_a_fast_path_run_exits_130_cleanly(tmp_path):
    """A short run on a warm cache gives the CPU time of everything before the
    simulation; the long run is sent SIGINT half a CPU second after that, inside its
    simulation."""
    for attempt in ("cache", "startup"):  # the first may compile the kernels into numba's cache
        before = _children_cpu()
        short = subprocess.run(_run_argv(tmp_path / attempt, 0.01), cwd=ROOT, env=ENV,
                               capture_output=True, text=True, timeout=300)
        assert short.returncode == 0, short.stderr
    startup = _children_cpu() - before
    out = tmp_path / "out"
    process = subprocess.Popen(_run_argv(out, 60), cwd=ROOT, env=ENV, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        while process.poll() is None and _cpu_seconds(process.pid) < startup + 0.5:
            time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert "Traceback" not in err and "SystemError" not in err, err
    assert err.strip().splitlines()[-1].endswith(
        "interrupted; nothing was written for the unfinished step"), err
    assert not out.exists() or os.listdir(out) == []


def test_a_sigint_at_any_moment_of_the_simulation_is_a_keyboard_interrupt():
    """One SIGINT from another process at a random moment of each of 20 fast-path
    simulations. Raised by Python's default handler inside the compiled kernel's call it
    surfaced as 'SystemError: CPUDispatcher(commands_kernel) returned a result with an
    exception set' in about one run of four; deferred, every run stops with a
    KeyboardInterrupt (the CLI's exit 130)."""
    trials = 20
    result = subprocess.run([sys.executable, os.path.join("tests", "sigint_trials.py"), str(trials),
                             "1.5", "0"], cwd=ROOT, env=ENV, capture_output=True, text=True,
                            timeout=900)
    assert result.returncode == 0, result.stderr
    counts = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(counts) <= {"KeyboardInterrupt", "finished"}, counts
    assert counts.get("KeyboardInterrupt", 0) >= trials // 2, counts
