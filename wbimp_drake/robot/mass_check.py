"""The robot's masses checked before any study: what a controller inverts must be invertible.

- A link that a joint moves must not have a negative mass, nor a zero mass under a
  nonzero inertia: Drake warns and puts in about 1 kg, and every result after that
  would be of another robot.
- The mass matrix in the independent coordinates must be regular at the posture.
  Where it is not, the error names the cause: a coordinate that moves no mass (a
  massless link on a moving joint), or masses so far apart (a typo of a few
  orders of magnitude) that the lightest coordinates vanish in rounding.
"""

from __future__ import annotations

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotConfig

# The mass matrix counts as singular below this share of its largest eigenvalue.
SINGULAR_MASS_RATIO = 1e-12


def check_moving_masses(plant: MultibodyPlant, config: RobotConfig,
                        nonpositive_masses: dict[str, float]) -> None:
    """Refuses links that a joint moves with a mass <= 0 in the model file, all named.

    Args:
        nonpositive_masses: link -> its <mass> (model_file.nonpositive_masses).
    """
    fixed = {body.name() for body in plant.GetBodiesWeldedTo(plant.world_body())}
    moving = {
        link: mass for link, mass in nonpositive_masses.items()
        if plant.HasBodyNamed(link) and link not in fixed
    }
    if moving:
        links = "; ".join(f"link {link!r} has mass {mass:g} kg" for link, mass in moving.items())
        raise ConfigError(
            f"robot.model {config.model!r}: {links}: a link that a joint moves needs a mass > 0 "
            "(Drake would put in about 1 kg)"
        )


def check_mass_matrix(plant: MultibodyPlant, config: RobotConfig, posture: np.ndarray,
                      S: np.ndarray, independent: np.ndarray,
                      coordinate_joint: list[str]) -> None:
    """Refuses a model whose mass matrix in y (M = S^T M_plant S) is singular at the
    posture, naming the link to look at: the controller and the simulation invert it."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, posture)
    M = S.T @ plant.CalcMassMatrix(context) @ S
    M = 0.5 * (M + M.T)
    eigenvalues = np.linalg.eigvalsh(M) if np.all(np.isfinite(M)) else np.array([np.nan])
    if np.all(np.isfinite(eigenvalues)) and eigenvalues[0] > SINGULAR_MASS_RATIO * max(
        eigenvalues[-1], 1e-300
    ):
        return
    diagonal = np.diag(M)
    if np.all(np.isfinite(M)) and np.all(diagonal > 0):
        scaled = M / np.sqrt(np.outer(diagonal, diagonal))
        scaled_eigenvalues, vectors = np.linalg.eigh(scaled)
        if scaled_eigenvalues[0] > SINGULAR_MASS_RATIO:
            raise _mass_spread_error(plant, config)
        coordinate = independent[int(np.argmax(np.abs(vectors[:, 0])))]
    else:
        finite = np.where(np.isfinite(diagonal), diagonal, -np.inf)
        coordinate = independent[int(np.argmin(np.maximum(finite, 0.0)))]
    joint = plant.GetJointByName(coordinate_joint[coordinate])
    raise ConfigError(
        f"robot.model {config.model!r}: link {joint.child_body().name()!r} on joint "
        f"{joint.name()!r} has no mass or inertia that the joint moves (the mass matrix "
        "is singular at robot.posture)"
    )


def _mass_spread_error(plant, config):
    """The error for a mass matrix that is regular but for rounding: name the heaviest link."""
    masses = {
        plant.get_body(BodyIndex(i)).name(): plant.get_body(BodyIndex(i)).default_mass()
        for i in range(1, plant.num_bodies())
    }
    heaviest = max(masses, key=masses.get)
    positive = sorted(m for m in masses.values() if m > 0)
    median = positive[len(positive) // 2]
    return ConfigError(
        f"robot.model {config.model!r}: link {heaviest!r} has mass {masses[heaviest]:.3g} kg, "
        f"{masses[heaviest] / median:.2g} times the median link mass ({median:.3g} kg): the "
        "mass matrix is singular to rounding at robot.posture; check its <mass>"
    )
