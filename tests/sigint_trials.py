"""Fast-path runs of justin_e1 interrupted by one SIGINT from another process at a random
moment of their simulation; prints what each run raised, as JSON counts on the last line.

    python tests/sigint_trials.py TRIALS DURATION SEED

The sender is a separate process (``sh -c "sleep T; kill -INT PID"``): a thread of
this one could send only while it holds the GIL, i.e. while the main thread runs
Python bytecode, never while it is inside a compiled kernel.
"""

import collections
import json
import os
import random
import subprocess
import sys
import time

from wbimp_drake.loop import simulation
from wbimp_drake.scenario.loading import load_scenario


def main(trials, duration, seed):
    scenario = load_scenario("diagrams/justin_e1.yaml")
    scenario.simulation.duration = duration
    advance, plan = simulation._advance, {}

    def advance_with_a_sender(simulator, duration, show_progress):
        begin = time.perf_counter()
        if "offset" in plan:
            plan["sender"] = subprocess.Popen(
                ["sh", "-c", f"sleep {plan['offset']:.4f}; kill -INT {os.getpid()}"])
        try:
            return advance(simulator, duration, show_progress)
        finally:
            plan["wall"] = time.perf_counter() - begin

    simulation._advance = advance_with_a_sender
    simulation.simulate(scenario)  # compiled or loaded from numba's cache
    simulation.simulate(scenario)
    rng, counts = random.Random(seed), collections.Counter()
    for _ in range(trials):
        plan["offset"] = rng.uniform(0.0, 0.9 * plan["wall"])
        try:
            try:
                simulation.simulate(scenario)
                outcome = "finished"
            finally:
                plan.pop("sender").wait()
        except KeyboardInterrupt as error:
            outcome = "KeyboardInterrupt" + (
                "" if error.__context__ is None else f" during {type(error.__context__).__name__}")
        except Exception as error:  # the outcome under test: counted, not raised
            outcome = type(error).__name__
        counts[outcome] += 1
    print(json.dumps(counts))


if __name__ == "__main__":
    main(int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]))
