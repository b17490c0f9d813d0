"""The claims on the experiments E1-E3 (Sect. 5), as functions of ExperimentRuns.

The paper's numbers and the tolerances of their checks are the constants below; the
numbers the claims read of each run are experiments.run_metrics'. Like every claim
(claims.py), none holds on an undetermined run.
"""

import numpy as np

from wbimp_drake.loop.monitor import torque_limit_joint
from wbimp_drake.studies.reproduce.claims import IMPLEMENTATION, Claim, ExperimentRuns, _determined

# What the paper reports (Dietrich et al. 2016, Sect. 5) and the tolerances of its checks.
# E3: "After releasing the end-effector again, the virtual equilibrium of the TCP is
# reached fast ... The whole transient only takes about 1.5 s": from the release until
# the TCP error stays within 2 mm (experiments.FINE_BAND). The paper reads it off
# snapshots (Fig. 10): the tolerance is half its figure.
E3_PAPER_TRANSIENT = 1.5  # s
E3_TRANSIENT_TOLERANCE = 0.75  # s
# E3: "the virtual equilibrium of the TCP is reached fast" after the release.
E3_RETURN_BOUND = 0.5  # s
# E3: the disturbance must take the TCP well out of the 1 cm band (twice it).
E3_LEAVES_BAND = 0.02  # m
# E3 without compensation: "Only slightly touching the end-effector immediately
# destabilizes the system ... at t = 1.5 s the maximum permissible torque in the first
# horizontal torso axis (pitch motion) of 230 Nm is reached": timed from the touch
# (diagrams/justin_e3_touch.yaml, at most 1 cm), within 0.5 s either way, on that joint.
E3_PAPER_LIMIT_TIME = 1.5  # s
E3_LIMIT_TIME_TOLERANCE = 0.5  # s
E3_PAPER_LIMIT_JOINT = "torso2_joint"
# E1 (Figs. 6-8): without compensation "the system oscillates significantly and takes
# a relatively long time to reach a steady state", the kinetic energy has "large
# oscillations". The paper gives no number; we require compensation to at least halve
# each swing, and the TCP's error and the kinetic energy after the trajectory.
E1_SWING_RATIO = 0.5
# E1 (Fig. 8): on the torso pitch's torque "large oscillations can be observed" without
# compensation; with it "only the inevitable peaks during the acceleration and
# deceleration phase are noteworthy": after the trajectory, at most a quarter of the
# oscillation without (large against not noteworthy, twice the halving above).
E1_TORQUE_RATIO = 0.25
# E2 (Fig. 9): "while the platform is still moving backwards (3 s < t < 8 s) from
# about r_1 = 0.3 m, the TCP error is already very small with less than 1 cm".
E2_WINDOW = (3.0, 8.0)  # s
E2_PAPER_ERROR = 0.01  # m
E2_PAPER_BASE = 0.3  # m
E2_BASE_TOLERANCE = 0.1  # m: "about", read off Fig. 9


# Experiments E1-E3 (Sect. 5), on ExperimentRuns; the numbers they read are
# experiments.run_metrics'.

def _ratio(on, off, key):
    """on's metric over off's (inf when off's is 0)."""
    a, b = on.metrics[key], off.metrics[key]
    return float(a / b) if b > 0 else float("inf")


# The claims that rest on a run's verdict alone (run_summary.py).
RUN_VERDICT_CLAIMS = ("e1_reaches_target", "e1_stable_without_compensation",
                      "e2_converges_after_release", "e2_stable_without_compensation")


def _run_stable(result, compensation, name, text, quote):
    """The claim that the run with (or without) compensation is judged stable; its
    text says the verdict and why, ours is the fitted growth rate it rests on."""
    run = result.runs[compensation]
    because = run.summary.get("verdict_because")
    judged = f" (verdict: {run.summary['verdict']}{f', {because}' if because else ''})"
    return Claim(name=name, text=text + judged, holds=_determined(run) and run.summary["stable"],
                 quote=quote, ours=run.summary.get("growth_rate"), unit="1/s, fitted growth rate")


def e1_reaches_target(result: ExperimentRuns) -> Claim:
    return _run_stable(result, True, "e1_reaches_target",
                       "with compensation the TCP reaches its target (1 cm band)", "Sect. 5, E1, Fig. 6")


def e1_stable_without_compensation(result: ExperimentRuns) -> Claim:
    return _run_stable(result, False, "e1_stable_without_compensation",
                       "without compensation the loop still stays stable at Table 3's gains",
                       "Sect. 5, E1, Figs. 6-8")


def _e1_ratio(result, name, key, what, quote, bound=E1_SWING_RATIO):
    on, off = result.runs[True], result.runs[False]
    ratio = _ratio(on, off, key)
    return Claim(
        name=name,
        text=f"{what}: with compensation at most {bound:g} of its value without",
        holds=bool(_determined(on, off) and ratio <= bound), quote=quote,
        ours=ratio, bound=bound, sense="at most", unit="ratio with/without",
    )


def e1_torso_pitch_swing(result: ExperimentRuns) -> Claim:
    return _e1_ratio(result, "e1_torso_pitch_swing", "pitch_swing",
                     "Fig. 8, torso-pitch position (peak to peak)", "Sect. 5, E1, Fig. 8")


def e1_torso_pitch_torque_oscillation(result: ExperimentRuns) -> Claim:
    return _e1_ratio(result, "e1_torso_pitch_torque_oscillation", "pitch_torque_oscillation",
                     "Fig. 8, torso-pitch torque after the trajectory (RMS about its final value; "
                     "during the trajectory the acceleration peaks are \"inevitable\"; after it "
                     "nothing is \"noteworthy\")", "Sect. 5, E1, Fig. 8", bound=E1_TORQUE_RATIO)


def e1_tcp_oscillation(result: ExperimentRuns) -> Claim:
    return _e1_ratio(result, "e1_tcp_oscillation", "after_rms",
                     "Fig. 6, the TCP's error after the trajectory (RMS: the oscillation, not the "
                     "tracking lag, which is the same in both runs)", "Sect. 5, E1, Fig. 6")


def e1_kinetic_energy_oscillation(result: ExperimentRuns) -> Claim:
    return _e1_ratio(result, "e1_kinetic_energy_oscillation", "after_kinetic_peak",
                     "Fig. 7, the kinetic energy of eq. (24) after the trajectory (peak)",
                     "Sect. 5, E1, Fig. 7")


def e2_converges_after_release(result: ExperimentRuns) -> Claim:
    return _run_stable(result, True, "e2_converges_after_release",
                       "with compensation the TCP error converges after the release", "Sect. 5, E2, Fig. 9")


def e2_stable_without_compensation(result: ExperimentRuns) -> Claim:
    return _run_stable(result, False, "e2_stable_without_compensation",
                       "without compensation E2 still settles at Table 3's gains",
                       "Sect. 5, E1 and E2 (Table 3's gains stable without compensation)")


def e2_base_offset(result: ExperimentRuns) -> Claim:
    on = result.runs[True]
    lo, _ = E2_WINDOW
    offset = on.metrics["window_base_offset"] if np.isfinite(on.metrics["window_error_max"]) else None
    return Claim(
        name="e2_base_offset",
        text=f"with compensation the base moves back from about r_1 = {E2_PAPER_BASE:g} m "
        f"(+/- {E2_BASE_TOLERANCE:g} m): its offset at t = {lo:g} s",
        holds=bool(_determined(on) and offset is not None
                   and abs(offset - E2_PAPER_BASE) <= E2_BASE_TOLERANCE),
        quote="Sect. 5, E2, Fig. 9", paper=E2_PAPER_BASE, ours=offset, tolerance=E2_BASE_TOLERANCE,
        unit="m",
    )


def e2_base_moves_back_while_error_small(result: ExperimentRuns) -> Claim:
    on = result.runs[True]
    m = on.metrics
    lo, hi = E2_WINDOW
    return Claim(
        name="e2_base_moves_back_while_error_small",
        text=f"with compensation, for {lo:g} s < t < {hi:g} s, the base keeps moving back "
        f"(without reversing; {100 * m['window_base_back']:.1f} cm, from "
        f"{m['window_base_offset']:.2f} m; paper: from {E2_PAPER_BASE:g} m) while the TCP "
        "error stays below 1 cm",
        holds=bool(_determined(on) and m["window_error_max"] < E2_PAPER_ERROR
                   and m["window_reversals"] == 0 and m["window_base_back"] > 0.01),
        quote="Sect. 5, E2, Fig. 9", paper=E2_PAPER_ERROR, ours=m["window_error_max"],
        bound=E2_PAPER_ERROR, sense="below", unit="m",
    )


def e2_more_base_reversals_without_compensation(result: ExperimentRuns) -> Claim:
    on, off = result.runs[True], result.runs[False]
    return Claim(
        name="e2_more_base_reversals_without_compensation",
        text="without compensation the base changes direction repeatedly after the release "
        f"(at least twice, and more often than with compensation: {on.base_reversals})",
        holds=_determined(on, off) and off.base_reversals >= 2 and off.base_reversals > on.base_reversals,
        quote="Sect. 5, E2, Fig. 9", ours=float(off.base_reversals), bound=2.0, sense="at least",
        unit="reversals",
    )


def e2_error_oscillates_without_compensation(result: ExperimentRuns) -> Claim:
    on, off = result.runs[True], result.runs[False]
    return Claim(
        name="e2_error_oscillates_without_compensation",
        text="after the release the TCP error oscillates without compensation: it peaks above "
        "1 cm at least twice, more often than with compensation "
        f"({on.metrics['error_peaks']}; peaks count when the error rises and falls by 2 mm)",
        holds=bool(_determined(on, off) and off.metrics["error_peaks"] >= 2
                   and off.metrics["error_peaks"] > on.metrics["error_peaks"]),
        quote="Sect. 5, E2, Fig. 9", ours=float(off.metrics["error_peaks"]), bound=2.0,
        sense="at least", unit="peaks",
    )


# The admittance's speed approaches max_force/d_adm exponentially (time constant
# m_adm/d_adm, 0.31 s with Table 3's): "reaches" is within 10 % of it.
SPEED_LIMIT_REACHED = 0.9


def e2_velocity_limit(result: ExperimentRuns) -> Claim:
    """Implementation check: the admittance's velocity limit (admittance.max_force), which
    the paper does not have, binds and holds."""
    limited = result.runs["limited"]
    m = limited.metrics
    peak, limit = np.asarray(m["rd_des_peak"]), np.asarray(m["speed_limit"])
    return Claim(
        name="e2_velocity_limit",
        text="with admittance.max_force the base's commanded speed reaches its limit "
        "max_force/d_adm and never exceeds it, and the TCP still converges",
        holds=bool(_determined(limited) and limited.summary["stable"]
                   and np.all(peak <= limit * (1 + 1e-6)) and np.any(peak >= SPEED_LIMIT_REACHED * limit)),
        kind=IMPLEMENTATION, ours=float(np.max(peak / limit)), bound=1 + 1e-6, sense="at most",
        unit="peak speed / limit",
    )


def e3_transient_duration(result: ExperimentRuns) -> Claim:
    on = result.runs[True]
    m = on.metrics
    duration = m["settle_fine"] if np.isfinite(m["settle_fine"]) else None
    return Claim(
        name="e3_transient_duration",
        text=f"with compensation the TCP leaves the 1 cm band (peak {100 * m['tcp_error_max']:.1f} cm, "
        f"at least {100 * E3_LEAVES_BAND:g}) and the whole transient after the release (until the "
        f"error stays within 2 mm) takes about {E3_PAPER_TRANSIENT:g} s (+/- {E3_TRANSIENT_TOLERANCE:g} s)",
        holds=bool(_determined(on) and duration is not None and m["tcp_error_max"] >= E3_LEAVES_BAND
                   and abs(duration - E3_PAPER_TRANSIENT) <= E3_TRANSIENT_TOLERANCE),
        quote="Sect. 5, E3, Fig. 10", paper=E3_PAPER_TRANSIENT, ours=duration,
        tolerance=E3_TRANSIENT_TOLERANCE, unit="s",
    )


def e3_back_fast_after_release(result: ExperimentRuns) -> Claim:
    on = result.runs[True]
    settle = on.summary["settle_time"]
    after = None if settle is None else settle - on.metrics["release"]
    return Claim(
        name="e3_back_fast_after_release",
        text=f"with compensation the TCP is back within 1 cm at most {E3_RETURN_BOUND:g} s after "
        "the release (\"reached fast\")",
        holds=bool(_determined(on) and after is not None and after <= E3_RETURN_BOUND),
        quote="Sect. 5, E3, Fig. 10", ours=after, bound=E3_RETURN_BOUND, sense="at most", unit="s",
    )


def e3_unstable_without_compensation(result: ExperimentRuns) -> Claim:
    """Unstable: the run ends outside the band or stopped, and the linearization grows
    (whether a touch reaches a torque limit, and when, is e3_touch_limit_time's)."""
    off = result.runs[False]
    rate = off.metrics["growth_rate"]
    because = off.summary["diverged_because"] or "no limit reached in the run"
    return Claim(
        name="e3_unstable_without_compensation",
        text=f"without compensation the loop is unstable: the linearization "
        f"({off.metrics.get('growth_platform', 'ideal')} platform) grows at {rate:+.2f} 1/s "
        f"(e-folding {1 / rate if rate > 0 else float('inf'):.1f} s), the run is not stable "
        f"({because})",
        holds=bool(_determined(off) and not off.summary["stable"] and rate > 0),
        quote="Sect. 5, E3, Fig. 11", ours=rate, bound=0.0, sense="above", unit="1/s",
    )


def e3_touch_limit_time(result: ExperimentRuns) -> Claim:
    touch = result.runs["touch"]
    at, because = touch.summary["diverged_at"], touch.summary["diverged_because"] or ""
    after = None if at is None or not np.isfinite(at) else at - touch.metrics["grip"]
    joint = torque_limit_joint(because)
    ours = f"{joint} at {after:.2f} s" if joint else (because or "no limit within the run")
    return Claim(
        name="e3_touch_limit_time",
        text=f"without compensation a touch of {100 * touch.metrics['touch']:g} cm reaches the "
        f"{E3_PAPER_LIMIT_JOINT} torque limit {E3_PAPER_LIMIT_TIME:g} +/- {E3_LIMIT_TIME_TOLERANCE:g} s "
        f"after it begins (ours: {ours})",
        holds=bool(joint == E3_PAPER_LIMIT_JOINT and after is not None
                   and abs(after - E3_PAPER_LIMIT_TIME) <= E3_LIMIT_TIME_TOLERANCE),
        quote="Sect. 5, E3, Fig. 11", paper=E3_PAPER_LIMIT_TIME, ours=after if joint else None,
        tolerance=E3_LIMIT_TIME_TOLERANCE, unit="s",
    )


def e3_touch_below_limit_at_table3(result: ExperimentRuns) -> Claim:
    """The same touch at Table 3's admittance (stable without compensation) stays below
    the torso-pitch limit: a limit the touch reaches at E3's comes from the instability."""
    run = result.runs["touch_table3"]
    m = run.metrics
    return Claim(
        name="e3_touch_below_limit_at_table3",
        text=f"the same touch at Table 3's admittance, without compensation, settles and keeps "
        f"{E3_PAPER_LIMIT_JOINT} below its {m['pitch_torque_limit']:g} Nm limit",
        holds=bool(run.summary["stable"] and m["pitch_torque_peak"] < m["pitch_torque_limit"]),
        quote="Sect. 5, E1 and E3 (Table 3 stable without compensation)", ours=m["pitch_torque_peak"],
        bound=m["pitch_torque_limit"], sense="below", unit="Nm",
    )


# Sect. 4.2, eq. (25): with compensation dV/dt = yd^T tau_ext - yd^T Dbar yd on the
# ideal platform (rd = rd_des) with damping only in the null space. Energy the balance
# does not count can only be lost; V may gain beyond it by this share of its peak
# (the integration of logged powers).
BALANCE_GAIN = 0.001


def turn_storage_balance(result: ExperimentRuns) -> Claim:
    """While the base turns (diagrams/justin_base_turn.yaml), the storage function (24)
    gains no energy beyond its balance (25) with compensation; the Coriolis and
    centrifugal coupling C_qr rd left uncompensated does work on the upper body."""
    on = result.runs[True]
    m = on.metrics
    return Claim(
        name="turn_storage_balance",
        text=f"with compensation, while the base turns (peak yaw rate {m['yaw_rate_peak']:.1f} rad/s) "
        "after the hand lets go, the storage function (24) gains nothing beyond its balance (25): "
        f"V(t) - V(release) - integral of (supply - dissipation) at most {100 * BALANCE_GAIN:g} % "
        "of V's peak",
        holds=bool(_determined(on) and m["balance_gain"] <= BALANCE_GAIN),
        quote="Sect. 4.2, eqs. (24)-(25)", ours=m["balance_gain"], bound=BALANCE_GAIN,
        sense="at most", unit="share of V's peak",
    )
