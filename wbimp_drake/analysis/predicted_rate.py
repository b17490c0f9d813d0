"""The growth rate that the linearized loop predicts for a run, beside the fitted one.

The loop is linearized at the run's admittance and compensation, at the posture the
run ends in (where its decay is fitted; the nominal posture when the loop has no rest
state near it, or for a run that stopped): continuous (``analysis.stability``), and,
when the run's controller is sampled, held at its period (``analysis.sampled``, with
polemap.computation_delay). A platform that only simulates (type (1,2)) has no
linearization: the prediction is then None, with the reason.
"""

from __future__ import annotations

import copy

import numpy as np

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.sampled import SampledSweep
from wbimp_drake.analysis.stability import UNRESOLVED, analyze
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import Scenario


def predicted_rates(scenario: Scenario, final_positions: np.ndarray | None = None) -> dict:
    """{"continuous": max real part (1/s), "sampled": ln|z| / T (1/s) or None,
    "sampled_period": T (s) or None, "posture": "final" or "nominal",
    "unavailable_because": why there is no prediction, or None}."""
    result = {"continuous": None, "sampled": None, "sampled_period": None,
              "posture": "nominal", "unavailable_because": None}
    if not scenario.platform.registered().traits.linearizable:
        result["unavailable_because"] = f"the {scenario.platform.kind} platform does not linearize"
        return result
    mass = float(scenario.admittance.mass[0])
    damping = float(scenario.admittance.damping[0])
    compensation = bool(scenario.impedance.compensation)
    period = scenario.simulation.control_period
    try:
        sweep, result["posture"] = _sweep_at(scenario, final_positions)
        A = sweep.linearize_at(mass, damping, compensation)
        report = analyze(A, sweep.pole_filter, scenario.polemap.marginal_tolerance)
        if report.verdict == UNRESOLVED:
            result["unavailable_because"] = f"unresolved: {report.unresolved_because}"
            return result
        result["continuous"] = float(report.max_real)
        if period > 0:
            sampled = SampledSweep(sweep, period, delay=scenario.polemap.computation_delay)
            rate = sampled.rate_at(mass, damping, compensation)
            result["sampled"] = None if np.isnan(rate) else rate
            result["sampled_period"] = float(period)
            if np.isnan(rate):
                result["unavailable_because"] = (
                    f"the loop sampled at {period:g} s is unresolved: beyond what double "
                    "precision resolves")
    except (ConfigError, RuntimeError, ValueError) as error:
        result["unavailable_because"] = f"no linearization of the run's loop: {error}"
    return result


def _sweep_at(scenario, final_positions):
    """(the AdmittanceSweep at the run's last posture, "final"), or at the nominal
    posture when there is none or the loop has no rest state near it."""
    if final_positions is not None and np.all(np.isfinite(final_positions)):
        try:
            return AdmittanceSweep(at_posture(scenario, final_positions)), "final"
        except ConfigError:
            pass
    return AdmittanceSweep(scenario), "nominal"


def at_posture(scenario: Scenario, positions: np.ndarray) -> Scenario:
    """A copy of ``scenario`` whose robot starts at ``positions`` (the plant's
    coordinates); a posture given by joint name is rewritten by name, so that the
    locked joints keep theirs."""
    moved = copy.deepcopy(scenario)
    if moved.robot.posture_by_joint:
        from wbimp_drake.robot.coordinates import coordinate_names
        from wbimp_drake.robot.model import RobotPlants

        names = coordinate_names(RobotPlants(scenario.robot).float_plant)
        moved.robot.posture_by_joint = {**moved.robot.posture_by_joint,
                                        **{name: float(value) for name, value in zip(names, positions)}}
    else:
        moved.robot.posture = [float(value) for value in positions]
    return moved
