"""Where the reproduction deviates from the paper: the page's list, with the numbers
that can be computed here computed (not copied)."""

from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.reproduce.maps import admittance_verdicts
from wbimp_drake.studies.reproduce.passivity import modes_text, table3_modes


def _claims(entries, name):
    """[(platform section, Claim)] of every entry checking the claim ``name``."""
    return [(entry.section.removeprefix("Experiments on the ").lower(), claim)
            for entry in entries for claim in entry.claims if claim.name == name]


def _listed(entries, name, number):
    found = [f"{section}: {number(claim)}" for section, claim in _claims(entries, name)
             if claim.ours is not None]
    return "; ".join(found)


def _e1_tcp_text(entries):
    ratios = _listed(entries, "e1_tcp_error", lambda claim: f"{claim.ours:.2f}")
    measured = f" The TCP's peak error with compensation over the peak without ({ratios})." if ratios else ""
    return (
        "Fig. 6 shows the TCP oscillating significantly without compensation; the simulation "
        "does not show it." + measured + " On the ideal platform rd = rd_des exactly, so the "
        "uncompensated coupling M_qr rdd is the admittance's own smooth acceleration along a "
        "smooth trajectory: the torso absorbs it (its pitch and torque swing far more without "
        "compensation, Fig. 8, which the claims check), and the TCP's error is mostly the "
        "trajectory's tracking lag, the same in both runs. The paper names the base's "
        "velocity controller's phase delay as one cause of the robot's TCP overshoot; the "
        "platforms with a lag here do not bring the TCP's oscillation back either."
    )


def _e3_text(entries):
    rates = _listed(entries, "e3_unstable_without_compensation", lambda claim: f"{claim.ours:+.2f} 1/s")
    limits = _listed(entries, "e3_limit_time_as_on_robot", lambda claim: f"{claim.ours:.1f} s")
    measured = ""
    if rates:
        measured = (
            f" Here the unstable mode grows at ({rates}); the torso-pitch limit comes after the "
            f"grip at ({limits or 'never within the runs'}). On the ideal platform the growth "
            "(an e-folding time near 9 s) is far too slow to explain the limit at 2-3 s: the "
            "operator's 5 cm pull itself loads the torso pitch to a large share of its limit "
            "even with compensation (the runs' joint figures), and the uncompensated loop's "
            "lightly damped response to it reaches the limit. A lag platform (hardware-like) "
            "grows faster and comes closest to the robot's 1.5 s."
        )
    return (
        "On the robot, E3 without compensation reached the 230 Nm torso-pitch limit within "
        "1.5 s of a slight touch." + measured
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


def deviations(entries):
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
        ("E1's TCP", _e1_tcp_text(entries)),
        ("E3's time scale", _e3_text(entries)),
        ("Runs judged by the decay of their motion", _unjudged_text(entries)),
    ]
