"""The rest state in contact, compared across environment.rest_state (docs/contact.md):
which candidate has one, where the base stands, how stable the loop is there, and,
where there is none, how fast the base drifts."""

import copy
import dataclasses
import typing

import numpy as np

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.analysis.energy import RunAnalysis
from wbimp_drake.analysis.run_summary import judged_tcp_error
from wbimp_drake.analysis.stability import closed_loop_poles
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import REST_STATES
from wbimp_drake.environment.wiping import wiping_summary
from wbimp_drake.loop.closed_loop import add_closed_loop, build_closed_loop
from wbimp_drake.loop.simulation import SimulationLog
from wbimp_drake.scenario.schema import Scenario


@dataclasses.dataclass
class RestStateRow:
    """One candidate's numbers.

    Attributes:
        rest_state: the candidate (REST_STATES).
        at_rest: whether the loop has a rest state in contact.
        force: the contact force's magnitude (N): at rest, or at the end of the drift run.
        base_offset: |r - r_0| at rest (m, rad), NaN without a rest state.
        max_real: {compensation: the deciding poles' largest real part (1/s)}, empty
            without a rest state.
        structural: the number of structural zero modes at rest.
        drift: the base speed |rd| at the end of the drift run (m/s, rad/s), NaN at rest.
        predicted_drift: |D_adm^-1 tau_virt| at the run's end, the speed the admittance
            settles to when the impedance's base force alone drives it; NaN at rest.
        refused: why the candidate does not apply here (one line), else "".
    """

    rest_state: str
    at_rest: bool
    force: float
    base_offset: float = np.nan
    max_real: dict[bool, float] = dataclasses.field(default_factory=dict)
    structural: int = 0
    drift: float = np.nan
    predicted_drift: float = np.nan
    refused: str = ""


def with_rest_state(scenario: Scenario, rest_state: str,
                    compensation: typing.Optional[bool] = None) -> Scenario:
    """A validated copy of ``scenario`` with ``rest_state`` (and ``compensation``)."""
    changed = copy.deepcopy(scenario)
    changed.environment.rest_state = rest_state
    if compensation is not None:
        changed.impedance.compensation = compensation
    return changed.validate()


def _at_rest(scenario: Scenario, rest_state: str) -> RestStateRow:
    max_real, row = {}, None
    for compensation in (True, False):
        loop = build_closed_loop(with_rest_state(scenario, rest_state, compensation))
        context = loop.create_context()
        report = closed_loop_poles(loop, context)
        max_real[compensation] = float(report.max_real)
        if row is None:
            contact = loop.systems.environment.contact
            force = contact.GetOutputPort("force_W").Eval(contact.GetMyContextFromRoot(context))
            nr = loop.robot.num_base
            r = loop.plant.GetPositions(loop.plant.GetMyContextFromRoot(context))[:nr]
            row = RestStateRow(rest_state=rest_state, at_rest=True, force=float(np.linalg.norm(force)),
                               base_offset=float(np.linalg.norm(r - loop.robot.posture[:nr])),
                               structural=int(report.structural.size))
    row.max_real = max_real
    return row


def drift_run(scenario: Scenario, duration: float) -> RestStateRow:
    """Runs the continuous loop from the posture for ``duration`` (s) and reads the
    base speed at the end beside D_adm^-1 tau_virt (RestStateRow.predicted_drift)."""
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = systems.plant.GetMyMutableContextFromRoot(context)
    systems.plant.SetPositions(plant_context, systems.robot.posture)
    simulator.AdvanceTo(duration)
    contact = systems.environment.contact
    contact_context = contact.GetMyContextFromRoot(context)
    force = contact.GetOutputPort("force_W").Eval(contact_context)
    tau_virt = systems.controller_ports.tau_virt
    tau_r = tau_virt.Eval(tau_virt.get_system().GetMyContextFromRoot(context))
    nr = systems.robot.num_base
    speed = systems.plant.GetVelocities(plant_context)[:nr]
    damping = np.asarray(scenario.admittance.damping, dtype=float)
    return RestStateRow(rest_state=scenario.environment.rest_state, at_rest=False,
                        force=float(np.linalg.norm(force)), drift=float(np.linalg.norm(speed)),
                        predicted_drift=float(np.linalg.norm(tau_r / damping)))


def compare_rest_states(scenario: Scenario, *, drift_time: float = 3.0,
                        rest_states: tuple[str, ...] = REST_STATES) -> list[RestStateRow]:
    """One RestStateRow per candidate of ``scenario``'s surface (its other settings kept)."""
    rows = []
    for rest_state in rest_states:
        try:
            rows.append(_at_rest(scenario, rest_state))
        except ConfigError as error:
            if "no rest state" in str(error):
                rows.append(drift_run(with_rest_state(scenario, rest_state), drift_time))
            else:
                rows.append(RestStateRow(rest_state=rest_state, at_rest=False, force=np.nan,
                                         refused=str(error)))
    return rows


def rest_state_table(rows: list[RestStateRow]) -> str:
    """The rows as a Markdown table."""
    lines = ["| rest_state | rest state | force (N) | base offset | max real, comp. on / off (1/s) "
             "| structural zeros | base drift, measured / tau_virt/d_adm |",
             "|---|---|---|---|---|---|---|"]
    for row in rows:
        if row.refused:
            lines.append(f"| {row.rest_state} | does not apply: {row.refused} | | | | | |")
            continue
        poles = " / ".join(f"{row.max_real[c]:.3g}" for c in (True, False)) if row.max_real else "-"
        drift = "-" if row.at_rest else f"{row.drift:.3g} / {row.predicted_drift:.3g}"
        offset = f"{row.base_offset:.3g}" if row.at_rest else "-"
        lines.append(f"| {row.rest_state} | {'yes' if row.at_rest else 'no'} | {row.force:.3g} | {offset} "
                     f"| {poles} | {row.structural if row.at_rest else '-'} | {drift} |")
    return "\n".join(lines)


def contact_summary(scenario: Scenario, log: SimulationLog,
                    run: RunAnalysis | None = None) -> dict[str, float]:
    """What a run in contact adds to its summary: the contact force's mean, least and
    largest magnitude (N) after the first contact, the time out of contact after it
    (s), and the share of that time inside environment.force_band; with the run's
    RunAnalysis, the largest and final TCP error along the surface (m: the error
    without its normal part, which holds the pressing offset) and, wiping a pane,
    wiping_summary's share wiped and base path; {} in free space."""
    if not scenario.environment.is_active():
        return {}
    along = {}
    if run is not None:
        tangential = judged_tcp_error(scenario, log, run)
        along = {"tcp_error_along_surface_max": float(tangential.max()),
                 "tcp_error_along_surface_final": float(tangential[-1])}
    force = np.linalg.norm(np.asarray(log.push_force, dtype=float), axis=1)
    time = np.asarray(log.time, dtype=float)
    touching = force > 0
    if not touching.any():
        return {"contact_force_max": 0.0, "contact_loss_time": float(time[-1] - time[0]), **along}
    after = slice(int(np.argmax(touching)), None)
    force, time, touching = force[after], time[after], touching[after]
    steps = np.diff(time, append=time[-1])
    summary = {"contact_force_mean": float(np.sum(force * steps) / max(np.sum(steps), 1e-300)),
               "contact_force_min": float(force.min()), "contact_force_max": float(force.max()),
               "contact_loss_time": float(np.sum(steps[~touching])), **along}
    if run is not None and scenario.environment.wiping.is_active():
        summary.update(wiping_summary(scenario.environment, np.asarray(run.tcp_position)[after], touching,
                                      np.asarray(log.q)[after, : np.shape(log.r_des)[1]]))
    band = scenario.environment.force_band
    if band:
        inside = (force >= band[0]) & (force <= band[1])
        summary["force_in_band_share"] = float(np.sum(steps[inside]) / max(np.sum(steps), 1e-300))
    return summary
