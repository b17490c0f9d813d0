"""The mutation table: each of four broken terms of the controller fails a named
experiment claim by at least MIN_MARGIN of its tolerance, where the unbroken
controller holds it.

A mutation scales one term through ``impedance.compensation_scales`` (0 drops it),
which both simulation paths apply. A term of the compensation (17), M_qr rdd or
C_qr rd, is broken in the runs with compensation (a run without has none to
break); g_q in every run. Each claim reads its runs cut to what it reads, on the
ideal platform and on the fast path (where numba's cache holds it):

- M_qr rdd dropped and halved: E1 cut 2.5 s after its trajectory, with and without
  compensation; Fig. 8's torque claim (e1_torso_pitch_torque_oscillation): halving
  the term leaves about half the oscillation, which the claims that ask for a
  halving do not notice.
- C_qr rd dropped: the base turn; its storage balance (turn_storage_balance), where
  E1-E3 barely notice the term.
- g_q dropped: E1 as above; the TCP sags with and without compensation alike
  (e1_tcp_oscillation).

The margin is claims.failure_margin in %: how far ours lies past the claim's check,
as a share of its tolerance (a one-sided bound's tolerance counted from zero).
"""

import dataclasses
import typing
from pathlib import Path

import wbimp_drake.studies.reproduce.experiment_claims as experiment_claims
from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import REGRESSION, Claim, ExperimentRuns, Run, failure_margin
from wbimp_drake.studies.reproduce.experiments import _release, base_reversals, run_metrics
from wbimp_drake.studies.reproduce.manifest import Manifest
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.shipped import scenario_file

SECTION = "Mutations: the experiment claims against a broken controller"
# A mutation must fail its claim by this much (% of the claim's tolerance): away from
# its threshold, not at it.
MIN_MARGIN = 20.0


@dataclasses.dataclass(frozen=True)
class MutationRuns:
    """An experiment as the mutations' claims read it: a scenario file of diagrams/,
    cut by ``overrides``, run with compensation and, if ``without``, without."""

    scenario: str
    overrides: tuple = ()
    without: bool = True


# E1's trajectory ends at 1.5 s: 2.5 s after it the oscillation has shown. E1 without
# the null-space stack: with it, the run without g_q leaves e1_tcp_oscillation no value.
RUNS = {
    "E1": MutationRuns("justin_e1_no_stack.yaml", ("simulation.duration=4.0",)),
    "base turn": MutationRuns("justin_base_turn.yaml", without=False),
}


@dataclasses.dataclass(frozen=True)
class Mutation:
    """One broken term: ``term`` of impedance.compensation_scales at ``scale``, and the
    claim (of experiment_claims) on RUNS[``runs``] that must fail."""

    label: str
    term: str  # "inertia", "coriolis" or "gravity"
    scale: float
    runs: str
    claim: typing.Callable[[ExperimentRuns], Claim]

    @property
    def name(self) -> str:
        """The name of the claim that the mutation is caught."""
        return self.label.lower().replace(" rdd", "").replace(" rd", "").replace(" ", "_") + "_caught"

    def overrides(self, compensation: bool) -> tuple:
        """The mutation's overrides of a run with (or without) compensation."""
        if compensation or self.term == "gravity":
            return (f"impedance.compensation_scales.{self.term}={self.scale:g}",)
        return ()


MUTATIONS = (
    Mutation("M_qr rdd dropped", "inertia", 0.0, "E1", experiment_claims.e1_torso_pitch_torque_oscillation),
    Mutation("M_qr rdd halved", "inertia", 0.5, "E1", experiment_claims.e1_torso_pitch_torque_oscillation),
    Mutation("C_qr rd dropped", "coriolis", 0.0, "base turn", experiment_claims.turn_storage_balance),
    Mutation("g_q dropped", "gravity", 0.0, "E1", experiment_claims.e1_tcp_oscillation),
)


@dataclasses.dataclass
class MutationResult:
    """A mutation's claim on the unbroken and on the broken controller."""

    mutation: Mutation
    unmutated: Claim
    mutated: Claim

    @property
    def margin(self) -> float | None:
        """How far the broken controller's number lies past the claim's check, in % of
        its tolerance (failure_margin)."""
        margin = failure_margin(self.mutated)
        return None if margin is None else 100.0 * margin

    def caught(self) -> Claim:
        """The claim that the mutation is caught: the claim holds unbroken and fails
        broken by at least MIN_MARGIN of its tolerance."""
        margin, mutated = self.margin, self.mutated
        return Claim(
            name=self.mutation.name,
            text=f"regression check: with {self.mutation.label} {mutated.name} fails by at least "
            f"{MIN_MARGIN:g} % of its tolerance, where the unbroken controller holds it",
            holds=bool(self.unmutated.holds and not mutated.holds and margin is not None
                       and margin >= MIN_MARGIN),
            kind=REGRESSION, ours=margin, bound=MIN_MARGIN, sense="at least",
            unit="% of the tolerance",
        )

    def row(self) -> dict:
        """The mutation's row of the page's table and of claims.json."""
        mutated = self.mutated
        tolerance = mutated.tolerance if mutated.tolerance is not None else (
            None if mutated.bound is None else abs(mutated.bound))
        return {
            "mutation": self.mutation.label, "claim": mutated.name, "ours": mutated.ours,
            "paper": mutated.paper, "bound": mutated.bound, "sense": mutated.sense,
            "tolerance": tolerance, "margin_percent": self.margin, "unmutated": self.unmutated.ours,
            "unit": mutated.unit,
        }


def _simulated(scenario: Scenario) -> Run:
    """What the claims read of one simulation of ``scenario``."""
    log = simulate(scenario)
    analysis = analyze_run(scenario, log)
    summary = summarize(scenario, log, analysis, predict=False)
    return Run(summary, base_reversals(log, _release(scenario)), run_metrics(scenario, log, analysis))


def chosen(labels: tuple) -> tuple:
    """The Mutations of MUTATIONS with these labels, in their order; an unknown label is
    a ConfigError."""
    known = {mutation.label: mutation for mutation in MUTATIONS}
    unknown = [label for label in labels if label not in known]
    if unknown:
        raise ConfigError(f"experiments.mutations: {unknown} (choose from {', '.join(known)})")
    return tuple(known[label] for label in labels)


def mutation_results(manifest: Manifest) -> list:
    """[MutationResult] of each of the manifest's mutations (experiments.mutations, labels
    of MUTATIONS); a run two mutations share is simulated once."""
    done = {}

    def run(key: str, compensation: bool, overrides: tuple) -> Run:
        spec = RUNS[key]
        if (key, compensation, overrides) not in done:
            scenario = manifest.sized(apply_overrides(scenario_file(spec.scenario), [
                *spec.overrides, f"impedance.compensation={str(compensation).lower()}", *overrides]))
            done[key, compensation, overrides] = _simulated(scenario)
        return done[key, compensation, overrides]

    def claim(mutation: Mutation, broken: bool) -> Claim:
        spec = RUNS[mutation.runs]
        runs = {compensation: run(mutation.runs, compensation, mutation.overrides(compensation) if broken else ())
                for compensation in ((True, False) if spec.without else (True,))}
        return mutation.claim(ExperimentRuns(scenario_file(spec.scenario), runs))

    return [MutationResult(m, claim(m, False), claim(m, True)) for m in chosen(manifest.experiments.mutations)]


def _caption(results):
    lines = []
    for result in results:
        margin = result.margin
        lines.append(f"{result.mutation.label}: {result.mutated.name} "
                     f"{'fails' if not result.mutated.holds else 'holds'}"
                     + (f" by {margin:.0f} % of its tolerance" if margin is not None else ""))
    return (
        "Each term of the controller broken in turn (impedance.compensation_scales; a term of the "
        "compensation (17) in the runs with compensation, g_q in every run), on the ideal platform, "
        "the runs cut to what the claim reads: E1 to 2.5 s after its trajectory, the base turn. "
        "The margin is how far ours lies past the check, as a share of the claim's tolerance (of a "
        "one-sided bound: the bound). " + "; ".join(lines) + "."
    )


def mutation_entries(manifest: Manifest, out_dir: Path) -> list:
    """The section's entry: the table of the mutations and a claim per mutation."""
    results = mutation_results(manifest)
    return [Entry(section=SECTION, caption=_caption(results), figures=[],
                  claims=[result.caught() for result in results],
                  table=[result.row() for result in results])]
