"""The posture against the model's limits: every offending joint named in one error.

A posture is checked as a whole so that a user fixing it sees every joint at once:

- values are finite (a NaN on a locked joint would reach Drake's rotation code);
- each controlled coordinate and each locked joint's value lies within the joint's
  position limits (a locked joint keeps the limits its URDF gave it);
- the torque that holds the posture against gravity stays within each joint's
  torque limit.
"""

from __future__ import annotations

import numpy as np

from pydrake.multibody.plant import MultibodyPlant

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotConfig, RobotModel

# Room for rounding when a posture sits exactly on a limit (rad or m).
LIMIT_TOLERANCE = 1e-9


def require_finite_posture(config: RobotConfig) -> None:
    """Refuses NaN or infinite values in robot.posture and robot.posture_by_joint, all named."""
    bad = [
        f"robot.posture[{i}] = {value}" for i, value in enumerate(config.posture)
        if not np.isfinite(value)
    ] + [
        f"robot.posture_by_joint[{name!r}] = {value}"
        for name, value in config.posture_by_joint.items()
        if not np.isfinite(value)
    ]
    if bad:
        raise ConfigError(f"the posture must be finite, got {', '.join(bad)}")


def outside_limits(name: str, value: float, lower: float, upper: float) -> str | None:
    """``name = value (limits [lower, upper])`` if value is outside them, else None."""
    if lower - LIMIT_TOLERANCE <= value <= upper + LIMIT_TOLERANCE:
        return None
    return f"{name} = {value:.4g} (limits [{lower:.4g}, {upper:.4g}])"


def check_posture_in_limits(plant: MultibodyPlant, model: RobotModel,
                            locked_limits: dict[str, tuple[float, float, float]]) -> None:
    """Refuses a posture with controlled coordinates or locked joints outside their limits.

    Args:
        plant: the finalized robot plant.
        model: its RobotModel (the posture in plant coordinates).
        locked_limits: locked joint name -> (value, lower, upper), from the load.
    """
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    offending = []
    for k, i in enumerate(model.independent[model.num_base:], start=model.num_base):
        found = outside_limits(model.joint_names[k], model.posture[i], lower[i], upper[i])
        if found:
            offending.append(found)
    for name, (value, low, high) in locked_limits.items():
        found = outside_limits(f"{name} (locked)", value, low, high)
        if found:
            offending.append(found)
    if offending:
        raise ConfigError(
            f"robot.posture: {len(offending)} joint{'s' if len(offending) > 1 else ''} outside "
            f"the position limits: {'; '.join(offending)} (wbimp robot SCENARIO "
            "--suggest-posture finds one inside)"
        )


def over_torque_limits(plant: MultibodyPlant, model: RobotModel,
                       holding: np.ndarray) -> list[str]:
    """``|tau_g| at joint 'name', over its torque limit of limit`` for each upper-body
    joint whose gravity torque at the posture is over its limit."""
    over = []
    names = model.joint_names[model.num_base:]
    for name, torque, limit in zip(names, holding, model.torque_limits):
        if abs(torque) > limit:
            unit = "N" if plant.GetJointByName(name).type_name() == "prismatic" else "Nm"
            over.append(f"{abs(torque):.3g} {unit} at joint {name!r}, over its torque limit "
                        f"of {limit:.3g} {unit}")
    return over


def gravity_error(over: list[str]) -> ConfigError:
    """The one error for every joint whose gravity torque is over its limit."""
    return ConfigError(
        f"robot.posture: holding it against gravity takes {'; '.join(over)} "
        "(robot.torque_limits; wbimp robot SCENARIO --suggest-posture finds one that holds)"
    )
