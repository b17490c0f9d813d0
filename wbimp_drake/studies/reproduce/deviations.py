"""Where the reproduction deviates from the paper: the page's list, with the numbers
that can be computed here computed (not copied)."""

import numpy as np

from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.reproduce.maps import admittance_verdicts
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.passivity import modes_text, table3_modes


def _claims(entries, name):
    """[(platform section, Claim)] of every entry checking the claim ``name``."""
    return [(entry.section.removeprefix("Experiments on the ").lower(), claim)
            for entry in entries for claim in entry.claims if claim.name == name]


def _listed(entries, name, number):
    found = [f"{section}: {number(claim)}" for section, claim in _claims(entries, name)
             if claim.ours is not None]
    return "; ".join(found)


# How the texts cite a claim's number: CITED[name](ours). tests/test_reproduce.py reads
# the page's texts against claims.json with them.
CITED = {
    "e1_tcp_oscillation": lambda ours: f"{ours:.2f}",
    "e1_kinetic_energy_oscillation": lambda ours: f"{ours:.3f}",
    "e2_base_offset": lambda ours: f"{ours:.2f} m",
    "e3_unstable_without_compensation": lambda ours: f"{ours:+.2f} 1/s",
    "e3_touch_limit_time": lambda ours: f"{ours:.2f} s",
    "e3_touch_below_limit_at_table3": lambda ours: f"{ours:.0f} Nm",
}


def _cited(entries, name, otherwise=""):
    """"(ideal platform: 0.33; ...)" of the claim ``name``'s numbers, or ``otherwise``
    where no run gave one."""
    found = _listed(entries, name, lambda claim: CITED[name](claim.ours))
    return f"({found})" if found else otherwise


def _e1_text(entries):
    duration = scenario_file("justin_e1.yaml").tcp_motion.duration
    return (
        f"The paper gives E1's 0.3 m trajectory no duration; ours is {duration:g} s (the study "
        "of durations above says why). After the trajectory compensation cuts the TCP error's "
        f"RMS to {_cited(entries, 'e1_tcp_oscillation', '(no run)')} of its value without "
        "(claim e1_tcp_oscillation), and the kinetic energy's peak to "
        f"{_cited(entries, 'e1_kinetic_energy_oscillation', '(no run)')} (claim "
        "e1_kinetic_energy_oscillation). The peak TCP error during the trajectory is tracking "
        "lag, about the same in both runs, and no claim."
    )


def _e2_text(entries):
    hand = scenario_file("justin_e2.yaml").operator_hand
    return (
        "The paper's base moves back from about r1 = 0.3 m; ours from "
        f"{_cited(entries, 'e2_base_offset', '(no run)')} (claim e2_base_offset). The base "
        "travels the impulse of the impedance force it receives over d_adm, so how far depends "
        "on how far and how long the operator pulls, which the paper does not give (ours: "
        f"{100 * np.linalg.norm(hand.displacement):g} cm, moved in {hand.move:g} s and held "
        f"{hand.hold:g} s, diagrams/justin_e2.yaml)."
    )


# First-order lag platforms (rad/s) at which the type (1,2) deviation linearizes E2
# without compensation: one in the band where Table 3's loop is unstable, one above it.
LAG_BANDWIDTHS = (20.0, 100.0)


def _lag_rates():
    """{bandwidth: the largest real part (1/s)} of E2 without compensation on lag platforms."""
    from wbimp_drake.studies.reproduce.experiments import growth_rate

    return {bandwidth: growth_rate(apply_overrides(scenario_file("justin_e2.yaml"), [
        "platform.kind=lag", f"platform.lag.bandwidth={bandwidth}", "platform.lag.delay=0",
        "impedance.compensation=false"]))[0] for bandwidth in LAG_BANDWIDTHS}


def _type12_e2_text(entries):
    """E2 without compensation on the type (1,2) platform, where the paper's Table 3 is
    stable without it; empty when that run holds its claim or did not run."""
    failed = [claim for section, claim in _claims(entries, "e2_stable_without_compensation")
              if section.startswith("type12") and not claim.holds]
    if not failed:
        return ""
    verdict = failed[0].text.rpartition(" (verdict: ")[2].removesuffix(")")
    rates = "; ".join(f"{bandwidth:g} rad/s: {rate:+.2f} 1/s" for bandwidth, rate in _lag_rates().items())
    return (
        "The paper's Table 3 gains stay stable without compensation; E2 on the type (1,2) "
        f"platform does not settle without it ({verdict}). The likely cause is the platform's lag: "
        "the type (1,2) base follows rd_des only through its wheels' steering and drives, and "
        "Table 3's uncompensated loop is unstable behind a lag of that order. Linearized at "
        f"rest on first-order lag platforms, E2 without compensation has ({rates}); the type (1,2) "
        "platform does not linearize, so its own rate is the run's."
    )


def _e3_text(entries):
    touch = np.linalg.norm(scenario_file("justin_e3_touch.yaml").operator_hand.displacement)
    return (
        "On the robot a slight touch destabilized E3's loop without compensation, and the "
        "torso pitch reached its 230 Nm limit at t = 1.5 s. Here the touch is "
        f"{100 * touch:g} cm (the touch study above). The unstable mode grows at "
        f"{_cited(entries, 'e3_unstable_without_compensation', '(no run)')}; the touch reaches "
        f"a torque limit {_cited(entries, 'e3_touch_limit_time', '(never within the runs)')} "
        "after it begins (claim e3_touch_limit_time names the joint). At Table 3's admittance "
        "the same touch peaks at "
        f"{_cited(entries, 'e3_touch_below_limit_at_table3', '(no run)')} on the torso pitch: "
        "a limit reached at E3's comes from the instability, not from the touch's load. Our "
        "model's instability grows too slowly for the robot's 1.5 s."
    )


def _unjudged_text(entries):
    """The verdict-only claims (experiment_claims.RUN_VERDICT_CLAIMS) that do not hold,
    each with its run's verdict and reason."""
    from wbimp_drake.studies.reproduce.experiment_claims import RUN_VERDICT_CLAIMS

    failed = [f"{section}: {claim.name} {claim.text.rpartition(' (verdict: ')[2].removesuffix(')')}"
              for name in RUN_VERDICT_CLAIMS for section, claim in _claims(entries, name)
              if not claim.holds]
    return (
        "A run is stable only when its motion decays after the last disturbance (the "
        "envelopes of the joint and base speeds, fitted over its later half; "
        "docs/run_verdict.md), not when its TCP error merely sits in the 1 cm band. "
        + ("Runs whose verdict claim does not hold: " + "; ".join(failed) + ". The other "
           "claims on an undetermined run do not hold either."
           if failed else "Every run whose claim rests on its verdict holds.")
    )


def deviations(entries: list[Entry]) -> list[tuple[str, str]]:
    """[(title, text)] of the modelling deviations, for the page and the README."""
    justin = scenario_file("justin.yaml")
    e3 = scenario_file("justin_e3.yaml")
    verdicts = admittance_verdicts(justin, [("Table 3", justin.admittance), ("E3", e3.admittance)])
    modes, xi = table3_modes(MANIFEST.passivity)
    nullspace = justin.impedance.nullspace
    return [
        ("Justin's torso is centred over the base",
         "The reference model mounts the torso 0.34 m off the base's centre; we centre it "
         "(models/rollin_justin/README.md). That flips E3's uncompensated verdict: stable at "
         "-0.30 1/s with the offset (the model README's figure), unstable here at "
         f"{verdicts['E3', False].max_real:+.2f} 1/s (computed now)."),
        (f"The TCP's modes are damped less than Table 3's {xi:g}",
         "Identified in the linearized loop by the share of each mode's kinetic energy that "
         "the TCP carries, and checked by scaling the TCP stiffness (analysis/modes.py). "
         + modes_text(modes, xi)),
        ("No self-collision avoidance; one null-space projector",
         "The paper's controller has self-collision avoidance and a hierarchy of null-space "
         "tasks. Here there is no collision avoidance, and the summed null-space torques "
         "(torso posture, manipulability) go through one projector."),
        ("The maps test only the M_qr part of the compensation",
         "The pole maps linearize the loop at rest, where C_qr rd vanishes: they test the "
         "compensation's M_qr rdd term only. The simulations apply both terms."),
        ("The admittance's velocity limit",
         "admittance.max_force bounds the base speed to max_force/d_adm. The paper's robot "
         "has such limits; only E2's velocity-limited run uses one (claim e2_velocity_limit), "
         "every other run and map has none."),
        ("The null-space gains are ours",
         f"Torso posture stiffness {nullspace.torso_stiffness} and damping "
         f"{nullspace.torso_damping}, manipulability gain {nullspace.manipulability_gain:g} "
         f"below {nullspace.manipulability_threshold:g}: the paper gives none."),
        ("The operator is a model",
         "E2's and E3's operator is a spring and damper gripping the TCP "
         "(control/operator_hand.py); its stiffness, damping and timing are ours."),
        ("The overall inertia matrix without compensation",
         "The paper remarks that the inertia matrix is not positive definite without "
         "compensation: the closed loop's inertia [[M_adm, 0], [M_qr, M_qq]] is not symmetric, "
         "and its symmetric part has a negative eigenvalue on Justin at E3's admittance (unstable "
         "without compensation) and at Table 3's (stable) alike, so the remark explains the "
         "risk but does not decide stability; with compensation it is diag(M_adm, M_qq), "
         "positive definite. tests/test_claims.py checks it."),
        ("E1's trajectory duration", _e1_text(entries)),
        ("E2's base offset", _e2_text(entries)),
        ("E3's touch and time scale", _e3_text(entries)),
        *([("E2 without compensation on the type (1,2) platform", type12)]
          if (type12 := _type12_e2_text(entries)) else []),
        ("Runs judged by the decay of their motion", _unjudged_text(entries)),
    ]
