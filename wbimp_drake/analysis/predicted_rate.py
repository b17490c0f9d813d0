"""The growth rate that the linearized loop predicts for a run, beside the fitted one.

The loop is linearized at the run's admittance and compensation, at the posture the
run ends in (where its decay is fitted): continuous (``analysis.stability``), and,
when the run's controller is sampled, held at its period (``analysis.sampled``,
with polemap.computation_delay). A platform that only simulates (type (1,2)) has no
linearization: the prediction is then None, with the reason.
"""

import copy

import numpy as np

from wbimp_drake.common.errors import ConfigError


def _at_posture(scenario, positions):
    scenario = copy.deepcopy(scenario)
    if positions is not None and np.all(np.isfinite(positions)):
        scenario.robot.posture = [float(value) for value in positions]
    return scenario


def predicted_rates(scenario, final_positions=None) -> dict:
    """{"continuous": max real part (1/s), "sampled": ln|z| / T (1/s) or None,
    "sampled_period": T (s) or None, "posture": "final" or "nominal",
    "unavailable_because": why there is no prediction, or None}."""
    from wbimp_drake.analysis.polemap import AdmittanceSweep
    from wbimp_drake.analysis.sampled import SampledSweep

    result = {"continuous": None, "sampled": None, "sampled_period": None,
              "posture": "final" if final_positions is not None else "nominal",
              "unavailable_because": None}
    if not scenario.platform.registered().traits.linearizable:
        result["unavailable_because"] = f"the {scenario.platform.kind} platform does not linearize"
        return result
    try:
        sweep = _sweep_at(AdmittanceSweep, scenario, final_positions, result)
    except (ConfigError, RuntimeError, ValueError) as error:
        result["unavailable_because"] = f"no linearization at the run's posture: {error}"
        return result
    mass = float(scenario.admittance.mass[0])
    damping = float(scenario.admittance.damping[0])
    compensation = bool(scenario.impedance.compensation)
    result["continuous"] = _continuous_rate(sweep, mass, damping, compensation)
    period = scenario.simulation.control_period
    if period > 0:
        sampled = SampledSweep(sweep, period, delay=scenario.polemap.computation_delay)
        result["sampled"] = sampled.rate_at(mass, damping, compensation)
        result["sampled_period"] = float(period)
    return result


def _sweep_at(make_sweep, scenario, final_positions, result):
    """The AdmittanceSweep at the run's last posture; at the nominal one if the loop
    has no rest state near the last (a run stopped far from it)."""
    if final_positions is not None:
        try:
            return make_sweep(_at_posture(scenario, final_positions))
        except ConfigError:
            result["posture"] = "nominal"
    return make_sweep(scenario)


def _continuous_rate(sweep, mass, damping, compensation):
    from wbimp_drake.analysis.stability import analyze

    A = sweep.linearize_at(mass, damping, compensation)
    return float(analyze(A, sweep.pole_filter).max_real)
