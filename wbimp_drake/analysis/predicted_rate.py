"""The growth rate that the linearized loop predicts for a run, beside the fitted one.

The loop is linearized at the run's admittance and compensation, at the posture the
run ends in (where its decay is fitted; the nominal posture when the loop has no rest
state near it, or for a run that stopped): continuous (``analysis.stability``), and,
when the run's controller is sampled, held at its period (``analysis.sampled``, with
polemap.computation_delay). A platform that only simulates (type (1,2)) has no
linearization: the prediction is then None, with the reason.
"""

import copy

import numpy as np

from wbimp_drake.analysis.polemap import AdmittanceSweep
from wbimp_drake.analysis.sampled import SampledSweep
from wbimp_drake.analysis.stability import analyze
from wbimp_drake.common.errors import ConfigError


def predicted_rates(scenario, final_positions=None) -> dict:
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
        result["continuous"] = float(analyze(A, sweep.pole_filter).max_real)
        if period > 0:
            sampled = SampledSweep(sweep, period, delay=scenario.polemap.computation_delay)
            result["sampled"] = sampled.rate_at(mass, damping, compensation)
            result["sampled_period"] = float(period)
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


def at_posture(scenario, positions):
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
