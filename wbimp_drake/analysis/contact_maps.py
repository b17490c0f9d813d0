"""Stability in contact: the largest real part over (environment stiffness, m_adm) and
(environment stiffness, d_adm), continuous and sampled (docs/contact.md).

Each stiffness of the surface has its own rest state (the TCP presses deeper into a
softer surface), so each gets its own AdmittanceSweep: a fresh loop at its rest
state, its pole filter, and the affine models in the admittance parameters that the
free-space maps use (analysis/polemap.py, analysis/sampled.py).
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.analysis.decay import Decay, fit_decay
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.resolution import deciding, guarded, max_real_and_uncertainty
from wbimp_drake.analysis.sampled import SampledSweep
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import add_closed_loop, build_closed_loop
from wbimp_drake.output.files import make_directory, write_atomically
from wbimp_drake.scenario.schema import Scenario


@dataclasses.dataclass
class ContactMaps:
    """max real parts (1/s; ln|z| / T where sampled), NaN where unresolved.

    ``maps[(axis, compensation, sampled)]`` is an array (stiffness, axis values) for
    axis "m_adm" (at the scenario's d_adm) or "d_adm" (at its m_adm); ``notes`` says
    which rows have no verdict and why.
    """

    stiffness: np.ndarray
    m_adm: np.ndarray
    d_adm: np.ndarray
    period: float
    maps: dict[tuple[str, bool, bool], np.ndarray]
    notes: list[str] = dataclasses.field(default_factory=list)  # stiffnesses without a verdict, why

    def tolerated_stiffness(self, axis: str, compensation: bool, sampled: bool) -> np.ndarray:
        """Per value of ``axis``: the largest stiffness of the grid up to which every
        stiffness is stable (NaN where the softest already is not)."""
        stable = self.maps[(axis, compensation, sampled)] < 0
        result = np.full(stable.shape[1], np.nan)
        for j in range(stable.shape[1]):
            failing = np.flatnonzero(~stable[:, j])
            last = stable.shape[0] - 1 if failing.size == 0 else failing[0] - 1
            if last >= 0:
                result[j] = self.stiffness[last]
        return result


    def arrays(self) -> dict[str, np.ndarray]:
        """The maps as named arrays (for an npz): max_real_<axis>_<comp|nocomp>[_sampled]."""
        arrays = {"stiffness": self.stiffness, "m_adm": self.m_adm, "d_adm": self.d_adm,
                  "period": np.array(self.period)}
        for (axis, compensation, sampled), values in self.maps.items():
            name = f"max_real_{axis}_{'comp' if compensation else 'nocomp'}{'_sampled' if sampled else ''}"
            arrays[name] = values
        return arrays

    def summary(self) -> list[str]:
        """Lines saying, per map, the share of unstable points and the stiffness each
        end of the admittance axis tolerates."""
        lines = []
        for (axis, compensation, sampled), values in self.maps.items():
            tolerated = self.tolerated_stiffness(axis, compensation, sampled)
            axis_values = self.m_adm if axis == "m_adm" else self.d_adm
            ends = ", ".join(f"{axis} {axis_values[j]:g}: {tolerated[j]:g} N/m" for j in (0, -1))
            lines.append(f"{axis}, {'with' if compensation else 'without'} compensation, "
                         f"{'sampled at %g s' % self.period if sampled else 'continuous'}: unstable "
                         f"{100 * np.mean(values > 0):.1f} %; stiffness tolerated at {ends}")
        return lines + self.notes


def save_contact_maps(maps: ContactMaps, out_dir: str | Path, *, title: str = "") -> tuple[Path, Path]:
    """Writes ``contact_maps.npz`` and ``contact_maps.png`` into out_dir, each all or nothing."""
    from wbimp_drake.output.contact_plots import plot_contact_maps

    out_dir = make_directory(out_dir)

    def write_npz(tmp: Path) -> None:
        with open(tmp, "wb") as stream:
            np.savez(stream, **maps.arrays())

    write_atomically(out_dir / "contact_maps.npz", write_npz)
    write_atomically(out_dir / "contact_maps.png", lambda tmp: plot_contact_maps(
        maps.stiffness, {"m_adm": maps.m_adm, "d_adm": maps.d_adm}, maps.maps, tmp, title=title))
    return out_dir / "contact_maps.npz", out_dir / "contact_maps.png"


def with_stiffness(scenario: Scenario, stiffness: float) -> Scenario:
    """A copy of ``scenario`` whose surface has stiffness ``stiffness`` (N/m)."""
    changed = copy.deepcopy(scenario)
    changed.environment.surface.stiffness = float(stiffness)
    return changed.validate()


def _continuous_rows(sweep: AdmittanceSweep, m_values, d_values, compensation):
    """(over m at the scenario's d, over d at the scenario's m), each NaN where unresolved."""
    admittance = sweep.scenario.admittance
    m_0, d_0 = float(admittance.mass[0]), float(admittance.damping[0])
    decides = deciding(sweep.scenario.polemap.marginal_tolerance)
    d_range = (min(d_values.min(), d_0), max(d_values.max(), d_0))
    over_m = np.stack([b0 + d_0 * b1 for b0, b1 in sweep.row_models(m_values, compensation, None, d_range)])
    ((b0, b1),) = sweep.row_models([m_0], compensation, None, d_range)
    over_d = b0[None] + d_values[:, None, None] * b1[None]
    tolerance = sweep.scenario.polemap.marginal_tolerance
    return tuple(guarded(*max_real_and_uncertainty(stack, decides), tolerance)[0] for stack in (over_m, over_d))


def compute_contact_maps(scenario: Scenario, stiffness: np.ndarray, m_values: np.ndarray,
                         d_values: np.ndarray, *, period: float = 0.0,
                         delay: bool = False) -> ContactMaps:
    """The ContactMaps of ``scenario`` (a surface in contact at rest) over the grids
    (``stiffness`` ascending); with ``period`` > 0 (s) also the controller sampled at
    that period (``delay``: its output applied one period late)."""
    if not scenario.environment.is_active():
        raise ConfigError("environment.surface.stiffness must be > 0 for a contact map, got 0")
    stiffness, m_values, d_values = (np.asarray(x, dtype=float) for x in (stiffness, m_values, d_values))
    admittance = scenario.admittance
    m_0, d_0 = float(admittance.mass[0]), float(admittance.damping[0])
    maps, start, notes = {}, None, []
    for k, value in enumerate(stiffness):
        # From the last stiffness's rest state: the posture presses far too deep into a stiff surface.
        sweep = AdmittanceSweep(with_stiffness(scenario, value), start)
        start = sweep.loop.plant.GetPositions(sweep.loop.plant.GetMyContextFromRoot(sweep.context))
        sampled = SampledSweep(sweep, period, delay) if period > 0 else None
        for compensation in (True, False):
            over_m, over_d = _continuous_rows(sweep, m_values, d_values, compensation)
            rows = {("m_adm", compensation, False): over_m, ("d_adm", compensation, False): over_d}
            if sampled is not None:
                try:
                    rows[("m_adm", compensation, True)] = sampled.rates(m_values, [d_0], compensation)[:, 0]
                    rows[("d_adm", compensation, True)] = sampled.rates([m_0], d_values, compensation)[0]
                except RuntimeError as error:  # the held loop's split fails: no verdict here
                    rows[("m_adm", compensation, True)] = np.full(m_values.size, np.nan)
                    rows[("d_adm", compensation, True)] = np.full(d_values.size, np.nan)
                    notes.append(f"sampled, {value:g} N/m, compensation {compensation}: unresolved ({error})")
            for key, row in rows.items():
                maps.setdefault(key, np.empty((stiffness.size, row.size)))[k] = row
    return ContactMaps(stiffness=stiffness, m_adm=m_values, d_adm=d_values, period=period, maps=maps,
                       notes=notes)


@dataclasses.dataclass
class ContactRun:
    """A run from the contact's rest state, its TCP speed's fitted Decay, and the
    rate that the linearization predicts (1/s)."""

    time: np.ndarray
    speed: np.ndarray
    decay: Decay
    predicted: float


def contact_run(scenario: Scenario, *, period: float = 0.0, kick: float = 1e-7, duration: float = 10.0,
                window: float = 0.5, log_period: float = 0.005, accuracy: float = 1e-9) -> ContactRun:
    """Simulates ``scenario``'s loop (the controller sampled at ``period`` s, or
    continuous) from its contact rest state with every velocity kicked by ``kick``
    (m/s, rad/s), and fits the growth or decay of the velocities' norm.

    The kick stays small beside the rest penetration so that the contact holds
    (the surface never pulls: a lost contact bounds a growth the linearization
    predicts); a growing run stops at 1e4 times its kick, still in contact. The
    integrator's ``accuracy`` is relative to the state, whose positions are ~1 m:
    it must sit well below the kick, or the run follows the integrator's error."""
    reference = build_closed_loop(scenario)
    rest = reference.create_context()
    state = rest.get_continuous_state_vector().CopyToVector()
    sweep = AdmittanceSweep(scenario)
    admittance = scenario.admittance
    compensation = scenario.impedance.compensation
    if period > 0:
        predicted = SampledSweep(sweep, period).rate_at(admittance.mass[0], admittance.damping[0], compensation)
    else:
        reduced = sweep.pole_filter.reduce(sweep.linearize_at(admittance.mass[0], admittance.damping[0],
                                                              compensation))
        predicted = float(np.linalg.eigvals(reduced).real.max())
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario, control_period=period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    context = simulator.get_mutable_context()
    layout = reference.state_layout(rest)
    state[layout.v] += kick
    context.SetContinuousState(state)
    for hold in systems.holds:
        hold_context = hold.GetMyMutableContextFromRoot(context)
        hold.SetVectorState(hold_context, hold.get_input_port().Eval(hold_context))
    plant = systems.plant
    plant_context = plant.GetMyContextFromRoot(context)
    times, speeds = [], []
    simulator.Initialize()
    for t in np.arange(0.0, duration + 1e-9, log_period):
        simulator.AdvanceTo(t)
        times.append(t)
        speeds.append(float(np.linalg.norm(plant.GetVelocities(plant_context))))
        if not speeds[-1] < 1e4 * kick:
            break
    time, speed = np.array(times), np.array(speeds)
    return ContactRun(time=time, speed=speed, decay=fit_decay(time, speed, 0.0, window=window),
                      predicted=predicted)
