"""URDF ``<mimic>`` joints as couplings of the plant, not Drake constraints.

Drake's parser makes a ``<mimic>`` a coupler constraint, which only a discrete SAP
plant holds (a continuous plant refuses it, and a plant with constraints cannot
lock joints). The toolkit leaves the tag out of the text it parses
(robot/model_file.py) and makes each mimic (q_follower = multiplier q_leader +
offset) a coupling of robot.couplings instead, the kind Justin's passive torso
joint is: a stiff spring-damper in the plant, exact in the controller, which works
in the independent coordinates only. Locking a leader locks its followers.

The mechanism's spring and damper are scaled to the coupling error's own inertia
at the posture, m_phi = 1 / (dphi/dq M^-1 dphi/dq^T), so that its mode is
critically damped at MIMIC_BANDWIDTH whatever the follower weighs: a 15 g finger
with Justin's torso mechanism (2e4, 300) would have a pole near -3000 1/s, beyond
what the explicit integrator holds at the controller's 1 ms steps. A
robot.couplings entry for the follower replaces the mimic's coupling.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from pydrake.multibody.plant import MultibodyPlant

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import JointCouplingConfig, RobotConfig
from wbimp_drake.robot.model_file import Mimic

# rad/s: the coupling error's double pole; its gravity deflection is tau_g / (m_phi w^2).
MIMIC_BANDWIDTH = 300.0


def on_root_leaders(mimics: Sequence[Mimic]) -> dict[str, Mimic]:
    """{follower: its Mimic on a leader that follows nobody}: a chain (c mimics b,
    b mimics a) composed into c = m_c (m_b a + o_b) + o_c. Refuses a cycle."""
    by_follower = {mimic.follower: mimic for mimic in mimics}
    resolved = {}
    for mimic in mimics:
        composed, visited = mimic, [mimic.follower]
        while composed.leader in by_follower:
            if composed.leader in visited:
                raise ConfigError(
                    f"robot.model: the <mimic> joints {', '.join(visited)} follow each other in a cycle"
                )
            visited.append(composed.leader)
            inner = by_follower[composed.leader]
            composed = Mimic(
                mimic.follower, inner.leader, composed.multiplier * inner.multiplier,
                composed.multiplier * inner.offset + composed.offset)
        resolved[mimic.follower] = composed
    return resolved


def mimic_lines(mimics: Sequence[Mimic]) -> tuple[str, ...]:
    """One line per mimic saying what the toolkit made of it, for the load report."""
    return tuple(
        f"<mimic>: joint {m.follower!r} follows {m.leader!r} as q = {m.multiplier:g} q_leader "
        f"+ {m.offset:g}: a coupling of the plant (robot.couplings: stiff spring-damper), "
        "not a Drake constraint; locking the leader locks it"
        for m in mimics
    )


def with_locked_followers(mimics: Sequence[Mimic],
                          locked: dict[str, float]) -> dict[str, float]:
    """``locked`` ({joint: value}) plus each follower of a locked leader, at
    multiplier * value + offset. Refuses a follower locked without its leader."""
    resolved = on_root_leaders(mimics)
    for follower, mimic in resolved.items():
        if follower in locked and mimic.leader not in locked:
            raise ConfigError(
                f"robot.locked_joints: {follower!r} mimics {mimic.leader!r}; lock "
                f"{mimic.leader!r} instead (its followers are locked with it)"
            )
    result = dict(locked)
    for follower, mimic in resolved.items():
        if mimic.leader in locked:
            result[follower] = mimic.multiplier * locked[mimic.leader] + mimic.offset
    return result


def mimic_couplings(plant: MultibodyPlant, posture: Sequence[float], mimics: Sequence[Mimic],
                    couplings: Sequence[JointCouplingConfig]) -> list[JointCouplingConfig]:
    """A JointCouplingConfig per mimic whose follower still moves in ``plant``
    (finalized), unless ``couplings`` (the scenario's robot.couplings) already has
    one for it; its gains from the mass matrix at ``posture``."""
    named = {coupling.joint for coupling in couplings}
    moving = {f: m for f, m in on_root_leaders(mimics).items() if _moves(plant, f) and f not in named}
    if not moving:
        return []
    context = plant.CreateDefaultContext()
    posture = np.asarray(posture, dtype=float)
    plant.SetPositions(context, np.where(np.isfinite(posture), posture, 0.0))
    M = plant.CalcMassMatrix(context)
    added = []
    for follower, mimic in moving.items():
        if not _moves(plant, mimic.leader):
            raise ConfigError(
                f"robot.model: joint {follower!r} mimics {mimic.leader!r}, which does not move"
            )
        gradient = np.zeros(plant.num_velocities())
        gradient[plant.GetJointByName(follower).velocity_start()] = 1.0
        gradient[plant.GetJointByName(mimic.leader).velocity_start()] -= mimic.multiplier
        coupling = JointCouplingConfig(
            joint=follower, leaders=[mimic.leader], ratios=[mimic.multiplier], offset=mimic.offset)
        inertia = _error_inertia(M, gradient)
        if inertia is not None:  # else a massless link, which describe_robot names
            coupling.stiffness = inertia * MIMIC_BANDWIDTH * MIMIC_BANDWIDTH
            coupling.damping = 2.0 * inertia * MIMIC_BANDWIDTH
        added.append(coupling)
    return added


def _error_inertia(M, gradient):
    """m_phi = 1 / (g M^-1 g^T), or None where M is singular."""
    try:
        mobility = gradient @ np.linalg.solve(M, gradient)
    except np.linalg.LinAlgError:
        return None
    return 1.0 / mobility if np.isfinite(mobility) and mobility > 0 else None


def couplings_with_mimics(plant: MultibodyPlant, config: RobotConfig,
                          mimics: Sequence[Mimic]) -> RobotConfig:
    """``config`` with its robot.couplings followed by those of the model's mimics
    (``config.posture`` in the plant's order)."""
    extra = mimic_couplings(plant, config.posture, mimics, config.couplings)
    if not extra:
        return config
    return dataclasses.replace(config, couplings=[*config.couplings, *extra])


def _moves(plant, name):
    return plant.HasJointNamed(name) and plant.GetJointByName(name).num_velocities() == 1
