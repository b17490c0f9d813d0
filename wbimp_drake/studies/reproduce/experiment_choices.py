"""The experiments' choices the paper leaves open, each made by a study on the page.

E1's trajectory duration: E1 with and without compensation over several durations,
and the two numbers E1's claims read after the trajectory (the TCP error's RMS and
the kinetic energy's peak), as a figure and a table.

The slowest uncompensated pair at Table 3's admittance rings near 12.5 rad/s. A 2 s
minimum-jerk trajectory has little acceleration there (its spectrum is 0.9 % of its
peak) and barely excites it; 0.5 s drives the TCP 5 cm behind its target even with
compensation, so its error is tracking lag. The page defends the duration of
diagrams/justin_e1.yaml, between the two.

E3's touch ("only slightly touching the end-effector"): touches of at most 1 cm
without compensation, at E3's admittance (when a torque limit is reached) and at
Table 3's (how close the torso pitch comes to its limit), on one platform.
"""

from __future__ import annotations

import copy
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.output.files import make_directory, write_atomically
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import Claim
from wbimp_drake.studies.reproduce.experiment_claims import E1_SWING_RATIO
from wbimp_drake.studies.reproduce.experiments import run_metrics
from wbimp_drake.studies.reproduce.manifest import Manifest
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.reproduce.page import Entry

# {(duration (s), compensation): run_metrics} of duration_runs.
DurationRuns = dict[tuple[float, bool], dict[str, float]]

SECTION = "E1's trajectory duration"
TOUCH_SCENARIO = "justin_e3_touch.yaml"
NUMBERS = (("after_rms", "TCP error RMS after the trajectory (mm)", 1e3),
           ("after_kinetic_peak", "kinetic energy peak after the trajectory (J)", 1.0))


def duration_runs(scenario: Scenario, durations: typing.Iterable[float],
                  sized: typing.Callable[[Scenario], Scenario] = lambda s: s) -> DurationRuns:
    """{(duration, compensation): run_metrics} of E1 at each trajectory duration (s),
    each run lasting as long after its trajectory as the scenario's does."""
    motion = scenario.tcp_motion
    after = scenario.simulation.duration - motion.start - motion.duration
    found = {}
    for duration in durations:
        for compensation in (True, False):
            run = sized(apply_overrides(copy.deepcopy(scenario), [
                f"tcp_motion.duration={duration}", f"impedance.compensation={str(compensation).lower()}",
                f"simulation.duration={motion.start + duration + after}"]))
            log = simulate(run)
            found[duration, compensation] = run_metrics(run, log, analyze_run(run, log))
    return found


def ratios(found: DurationRuns, key: str) -> dict[float, float]:
    """{duration: the metric with compensation over the metric without}."""
    durations = sorted({duration for duration, _ in found})
    return {d: _ratio(found[d, True][key], found[d, False][key]) for d in durations}


def _ratio(on, off):
    return float(on / off) if off > 0 else float("inf") if on > 0 else float("nan")


def _plot(found, path, chosen):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    durations = sorted({duration for duration, _ in found})
    figure, axes = plt.subplots(1, len(NUMBERS), figsize=(9.0, 3.2), dpi=100)
    for axis, (key, label, scale) in zip(axes, NUMBERS):
        for compensation, style in ((True, "o-"), (False, "s--")):
            axis.semilogy(durations, [scale * found[d, compensation][key] for d in durations], style,
                          label=f"{'with' if compensation else 'without'} compensation")
        axis.axvline(chosen, color="0.6", lw=0.8)
        axis.set_xlabel("trajectory duration (s)")
        axis.set_title(label, fontsize=9)
        axis.legend(fontsize=8)
    figure.suptitle(f"E1 over trajectory durations (ideal platform; the page's E1: {chosen:g} s)", fontsize=10)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def table(found: DurationRuns) -> list[str]:
    """One line per duration: each number with and without compensation, and the ratio."""
    lines = []
    for duration in sorted({d for d, _ in found}):
        on, off = found[duration, True], found[duration, False]
        parts = [f"{label} {scale * on[key]:.3g} with, {scale * off[key]:.3g} without "
                 f"(ratio {_ratio(on[key], off[key]):.2g})" for key, label, scale in NUMBERS]
        lines.append(f"{duration:g} s: " + "; ".join(parts))
    return lines


def duration_entries(manifest: Manifest, out_dir: Path) -> list[Entry]:
    """The study's entry on the page: its figure, and its table in the caption."""
    scenario = scenario_file(manifest.experiments.experiments[0].scenario)
    durations = manifest.experiments.e1_durations
    found = duration_runs(scenario, durations, manifest.sized)
    target = make_directory(out_dir / "experiments") / "e1_durations.png"
    chosen = scenario.tcp_motion.duration
    if all(np.isfinite(m[key]) for m in found.values() for key, _, _ in NUMBERS):
        write_atomically(target, lambda tmp: _plot(found, tmp, chosen))
        figures = [str(target.relative_to(out_dir))]
    else:  # a quick run ends with its trajectory: nothing after it to show
        figures = []
    caption = (
        "The paper gives no duration for E1's 0.3 m trajectory; ours is a choice. E1 with "
        "Table 3's gains on the ideal platform, the TCP error's RMS and the kinetic energy's peak "
        "after the trajectory: " + " | ".join(table(found)) + f". The page's E1 uses {chosen:g} s: "
        "long enough that the TCP's error is not mostly tracking lag, short enough to excite the "
        "uncompensated loop's lightly damped pair."
    )
    return [Entry(section=SECTION, caption=caption, figures=figures, claims=[e1_every_duration(found)])]


def e1_every_duration(found: DurationRuns) -> Claim:
    """E1's two claims (experiment_claims.e1_tcp_oscillation and
    e1_kinetic_energy_oscillation) at every duration studied: ours is the largest ratio."""
    largest = float(np.max([list(ratios(found, key).values()) for key, _, _ in NUMBERS]))
    durations = ", ".join(f"{d:g}" for d in sorted({d for d, _ in found}))
    return Claim(
        name="e1_every_duration",
        text=f"at every trajectory duration studied ({durations} s) compensation at least halves "
        "the TCP error's RMS and the kinetic energy's peak after the trajectory",
        holds=bool(largest <= E1_SWING_RATIO), quote="Sect. 5, E1, Figs. 6-7",
        ours=largest, bound=E1_SWING_RATIO, sense="at most", unit="ratio with/without",
    )


TOUCH_SECTION = "E3's touch"


def touch_runs(manifest: Manifest, touches: typing.Iterable[float], platform: str
               ) -> dict[tuple[float, str], tuple[np.ndarray, np.ndarray, dict[str, float], dict]]:
    """{(touch (m), admittance label): (time, |tau| of the torso pitch, run_metrics,
    {diverged_at, diverged_because})} of E3's touch without compensation, at E3's admittance and at
    Table 3's, on one platform."""
    from wbimp_drake.platforms.presets import platform_overrides

    admittances = dict(manifest.admittance_configs())
    found = {}
    for touch in touches:
        for label in ("E3", "Table 3"):
            run = manifest.sized(apply_overrides(scenario_file(TOUCH_SCENARIO), [
                *platform_overrides(platform), "impedance.compensation=false",
                f"operator_hand.displacement=[{touch}, 0.0, 0.0]"]))
            run.admittance = copy.deepcopy(admittances[label])
            log = simulate(run)
            analysis = analyze_run(run, log)
            metrics = run_metrics(run, log, analysis)
            joint = log.joint_names.index(run.simulation.plot_joint)
            found[touch, label] = (log.time, np.abs(log.tau_q[:, joint]), metrics,
                                   {"diverged_at": log.diverged_at, "diverged_because": log.diverged_because})
    return found


def _touch_line(touch, found):
    _, _, metrics, summary = found[touch, "E3"]
    at = summary["diverged_at"]
    limit = ("no limit in the run" if at is None or not np.isfinite(at)
             else f"{summary['diverged_because']} {at - metrics['grip']:.2f} s after the touch")
    peak = found[touch, "Table 3"][2]["pitch_torque_peak"]
    return f"{1000 * touch:g} mm: at E3's admittance {limit}; at Table 3's, torso pitch peak {peak:.0f} Nm"


def _plot_touches(found, path, platform):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(9.0, 3.2), dpi=100, sharey=True)
    for axis, label in zip(axes, ("E3", "Table 3")):
        for (touch, admittance), (time, torque, metrics, _) in sorted(found.items()):
            if admittance == label:
                axis.plot(time, torque, lw=0.9, label=f"{1000 * touch:g} mm")
                limit = metrics["pitch_torque_limit"]
        axis.axhline(limit, color="r", lw=0.8, ls="--")
        axis.set_xlabel("t (s)")
        axis.set_title(f"{label}'s admittance", fontsize=9)
        axis.legend(fontsize=8)
    axes[0].set_ylabel("|tau| torso pitch (Nm)")
    figure.suptitle(f"E3's touch without compensation ({platform} platform)", fontsize=10)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def touch_entries(manifest: Manifest, out_dir: Path) -> list[Entry]:
    """The touch study's entry: its figure, and what each touch does in the caption."""
    experiments = manifest.experiments
    found = touch_runs(manifest, experiments.e3_touches, experiments.e3_touch_platform)
    target = make_directory(out_dir / "experiments") / "e3_touches.png"
    write_atomically(target, lambda tmp: _plot_touches(found, tmp, experiments.e3_touch_platform))
    chosen = np.linalg.norm(scenario_file(TOUCH_SCENARIO).operator_hand.displacement)
    caption = (
        "\"Only slightly touching the end-effector\": the paper gives no size. E3's touch "
        f"without compensation on the {experiments.e3_touch_platform} platform, the operator's hand "
        f"moving the TCP by: " + " | ".join(_touch_line(t, found) for t in experiments.e3_touches)
        + f". The page's touch ({TOUCH_SCENARIO}) is {1000 * chosen:g} mm, the largest a slight "
        "touch is here: the quickest to a limit, and far below it at Table 3's admittance."
    )
    return [Entry(section=TOUCH_SECTION, caption=caption, figures=[str(target.relative_to(out_dir))],
                  claims=[])]
