"""``wbimp robot SCENARIO --suggest-posture``: a posture that fits, found by optimization.

Drake's InverseKinematics over the plant's positions, with:

- the joints' position limits (the box InverseKinematics adds);
- the base where the scenario's posture has it, and each coupled passive joint
  where its mechanism puts it (q_dep = S_dep y);
- |tau_g,i(q)| <= fraction * limit_i for every upper-body joint with a torque
  limit (the URDF's effort or robot.torque_limits);
- the task's manipulability (the product of the singular values of the TCP's
  Jacobian over the upper-body joints, in the axes the impedance commands) at
  least ``min_manipulability``;
- optionally, the TCP at a point of the world (``--tcp-at x,y,z``);

and the cost |q - q_0|^2, so that a posture that already fits comes back as it is.
The solver starts from the scenario's posture, then from random postures within
the limits until one satisfies every condition, checked again on the posture as
printed (rounded to DECIMALS); the solver's torque bound keeps TORQUE_MARGIN of
room for that rounding.
"""

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.files import write_atomically
from wbimp_drake.robot import coordinates, posture_check, tcp_check
from wbimp_drake.robot.config import DEFAULT_POSTURE
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.schema import Scenario

# Central-difference step of the constraints' gradients (rad or m).
_STEP = 1e-6
# Room the result's checks leave for the solver's feasibility tolerance.
_SLACK = 1e-6
# Where a joint has no finite limit (continuous joints), random starts are drawn in +/- pi.
_UNLIMITED_RANGE = np.pi
# The suggestion keeps this far inside each position limit (rad or m), so that the
# printed values, rounded to DECIMALS, stay inside too.
LIMIT_MARGIN = 1e-3
DECIMALS = 4
TORQUE_MARGIN = 0.01  # share of the torque bound


@dataclasses.dataclass(frozen=True)
class PostureTargets:
    """What a suggested posture must satisfy.

    Attributes:
        translation_axes, rotation: the axes the impedance commands (its task).
        effort_fraction: the largest |gravity torque| as a share of each torque limit.
        min_manipulability: the smallest manipulability of the task.
        tcp_at: the TCP's position in the world (m), or None for anywhere.
        attempts: solver runs at most (the first from the scenario's posture).
        seed: of the random starting postures.
    """

    translation_axes: str = "xyz"
    rotation: bool = False
    effort_fraction: float = 0.5
    min_manipulability: float = 1e-3
    tcp_at: tuple[float, ...] | None = None
    attempts: int = 30
    seed: int = 0

    def validate(self) -> "PostureTargets":
        """Returns self, or raises a ConfigError naming the first target with a bad value."""
        if not (np.isfinite(self.effort_fraction) and 0 < self.effort_fraction <= 1):
            raise ConfigError(f"--effort-fraction must be in (0, 1], got {self.effort_fraction}")
        if not (np.isfinite(self.min_manipulability) and self.min_manipulability >= 0):
            raise ConfigError(f"--min-manipulability must be >= 0, got {self.min_manipulability}")
        if self.tcp_at is not None and not (len(self.tcp_at) == 3 and np.all(np.isfinite(self.tcp_at))):
            raise ConfigError(f"--tcp-at must be three finite numbers x,y,z (m), got {self.tcp_at}")
        return self


@dataclasses.dataclass(frozen=True)
class SuggestedPosture:
    """A posture found, in the plant's coordinates, and what it achieves."""

    posture: np.ndarray
    posture_by_joint: dict[str, float]  # coordinate name -> value, to paste as robot.posture_by_joint
    gravity_torques: np.ndarray  # per upper-body independent coordinate
    manipulability: float
    attempts: int


def suggest_posture(plants: RobotPlants, targets: PostureTargets) -> SuggestedPosture:
    """A posture of ``plants``' robot satisfying ``targets``; ConfigError if none is found."""
    targets.validate()
    plant, model = plants.float_plant, plants.model
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    start = np.clip(model.posture, lower, upper)
    rng = np.random.default_rng(targets.seed)
    for attempt in range(1, targets.attempts + 1):
        q = _solve(plants, targets, start if attempt == 1 else _random_posture(model, lower, upper, rng))
        if q is None:
            continue
        q[model.independent] = np.round(q[model.independent], DECIMALS)
        if _fits(plants, targets, q):
            return _suggestion(plants, targets, q, attempt)
    raise ConfigError(
        f"--suggest-posture: no posture within the limits holds itself with "
        f"{targets.effort_fraction:g} of the torque limits at a manipulability >= "
        f"{targets.min_manipulability:g} in {targets.attempts} attempts; raise --effort-fraction "
        "or lower --min-manipulability"
    )


def _solve(plants, targets, initial):
    """One solver run from ``initial``: the plant positions found, or None."""
    plant, model = plants.float_plant, plants.model
    ik = InverseKinematics(plant, with_joint_limits=True)
    prog, q = ik.get_mutable_prog(), ik.q()
    coupled = np.setdiff1d(np.arange(model.num_positions), model.independent)
    base, upper_body = model.independent[:model.num_base], model.independent[model.num_base:]
    prog.AddBoundingBoxConstraint(model.posture[base], model.posture[base], q[base])
    low, high = _inner_limits(plant, upper_body)
    prog.AddBoundingBoxConstraint(low, high, q[upper_body])
    if coupled.size:
        A = np.zeros((coupled.size, model.num_positions))
        A[:, coupled] = np.eye(coupled.size)
        A[:, model.independent] -= model.coupling_matrix[coupled]
        prog.AddLinearEqualityConstraint(A, np.zeros(coupled.size), q)
    context = plant.CreateDefaultContext()
    limited = np.flatnonzero(np.isfinite(model.torque_limits))
    if limited.size:
        bound = (1 - TORQUE_MARGIN) * targets.effort_fraction * model.torque_limits[limited]
        prog.AddConstraint(
            _differentiated(lambda x: _gravity(plants, x, context)[limited]), -bound, bound, q)
    if targets.min_manipulability > 0:
        rows = tcp_check.task_rows(targets.translation_axes, targets.rotation)
        prog.AddConstraint(
            _differentiated(lambda x: np.array([tcp_check.manipulability(plant, model, x, context, rows)])),
            [targets.min_manipulability], [np.inf], q)
    if targets.tcp_at is not None:
        tcp = plant.GetFrameByName(model.tcp_frame)
        point = np.asarray(targets.tcp_at, dtype=float)
        ik.AddPositionConstraint(tcp, np.zeros(3), plant.world_frame(), point - 1e-4, point + 1e-4)
    prog.AddQuadraticErrorCost(np.eye(model.num_positions), model.posture, q)
    result = Solve(prog, initial)
    return result.GetSolution(q) if result.is_success() else None


def _inner_limits(plant, coordinates):
    """The position limits of ``coordinates`` moved LIMIT_MARGIN inwards where there is room."""
    low = plant.GetPositionLowerLimits()[coordinates]
    high = plant.GetPositionUpperLimits()[coordinates]
    room = (high - low) > 4 * LIMIT_MARGIN
    return np.where(room, low + LIMIT_MARGIN, low), np.where(room, high - LIMIT_MARGIN, high)


def _differentiated(function):
    """``function`` of a float vector, evaluable on AutoDiffXd vectors by central differences
    (the solvers ask for gradients; the plant's float evaluations are what is cheap here)."""

    def evaluate(x: np.ndarray) -> np.ndarray:
        if x.dtype != object:
            return function(x)
        values, gradient = ExtractValue(x).ravel(), ExtractGradient(x)
        value = function(values)
        jacobian = np.empty((value.size, values.size))
        for k in range(values.size):
            step = np.zeros(values.size)
            step[k] = _STEP
            jacobian[:, k] = (function(values + step) - function(values - step)) / (2 * _STEP)
        return InitializeAutoDiff(value, jacobian @ gradient).ravel()

    return evaluate


def _gravity(plants, q, context):
    """The torque per upper-body independent coordinate that holds the plant positions q."""
    plant, model = plants.float_plant, plants.model
    plant.SetPositions(context, q)
    holding = -(model.coupling_matrix.T @ plant.CalcGravityGeneralizedForces(context))
    return holding[model.num_base:]


def _random_posture(model, lower, upper, rng):
    q = model.posture.copy()
    for i in model.independent[model.num_base:]:
        low = lower[i] if np.isfinite(lower[i]) else -_UNLIMITED_RANGE
        high = upper[i] if np.isfinite(upper[i]) else _UNLIMITED_RANGE
        q[i] = rng.uniform(low, high)
    return q


def _fits(plants, targets, q):
    """Whether q satisfies every target, checked on the float plant."""
    plant, model = plants.float_plant, plants.model
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    upper_body = model.independent[model.num_base:]
    if np.any(q[upper_body] < lower[upper_body] - posture_check.LIMIT_TOLERANCE) or np.any(
        q[upper_body] > upper[upper_body] + posture_check.LIMIT_TOLERANCE
    ):
        return False
    torques = _gravity(plants, q, plant.CreateDefaultContext())
    if np.any(np.abs(torques) > targets.effort_fraction * model.torque_limits + _SLACK):
        return False
    return _task_manipulability(plants, targets, q) >= targets.min_manipulability * (1 - _SLACK)


def _task_manipulability(plants, targets, q):
    rows = tcp_check.task_rows(targets.translation_axes, targets.rotation)
    return tcp_check.manipulability(plants.float_plant, plants.model, q, rows=rows)


def _suggestion(plants, targets, q, attempts):
    plant, model = plants.float_plant, plants.model
    names = coordinates.coordinate_names(plant)
    by_joint = {
        names[i]: float(q[i]) for i in model.independent
        if i >= model.num_base or q[i] != 0.0
    }
    for name, value in (model.config.posture_by_joint or {}).items():
        if name not in names:  # a locked joint keeps its value
            by_joint[name] = float(value)
    return SuggestedPosture(
        posture=q,
        posture_by_joint=by_joint,
        gravity_torques=_gravity(plants, q, plant.CreateDefaultContext()),
        manipulability=_task_manipulability(plants, targets, q),
        attempts=attempts,
    )


def posture_block(suggestion: SuggestedPosture, replaces_posture: bool = False) -> str:
    """The suggestion as a ``robot:`` YAML block to paste into the scenario
    (``replaces_posture``: the scenario has a robot.posture, which must then go)."""
    entries = ", ".join(f"{name}: {value:g}" for name, value in suggestion.posture_by_joint.items())
    note = "  # in place of robot.posture: delete that line\n" if replaces_posture else ""
    return f"robot:\n{note}  posture_by_joint: {{{entries}}}\n"


def with_suggested_posture(scenario: Scenario, suggestion: SuggestedPosture) -> Scenario:
    """A copy of ``scenario`` whose robot stands at the suggestion (posture_by_joint only)."""
    robot = dataclasses.replace(
        scenario.robot, posture=list(DEFAULT_POSTURE),
        posture_by_joint=dict(suggestion.posture_by_joint))
    return dataclasses.replace(scenario, robot=robot)


def run_suggest_posture(scenario: Scenario, args: argparse.Namespace) -> int:
    """The ``--suggest-posture`` branch of ``wbimp robot``: print the block or write a copy."""
    targets = PostureTargets(
        translation_axes=scenario.impedance.translation_axes,
        rotation=scenario.impedance.rotation, effort_fraction=args.effort_fraction, min_manipulability=args.min_manipulability,
        tcp_at=_parse_point(args.tcp_at)).validate()
    if args.write is not None:
        _require_writable_file(args.write)
    plants = RobotPlants(scenario.robot, check_posture=False)
    suggestion = suggest_posture(plants, targets)
    worst = np.max(np.abs(suggestion.gravity_torques) / plants.model.torque_limits, initial=0.0)
    print(f"wbimp robot: a posture found in {suggestion.attempts} attempt(s): gravity takes at "
          f"most {worst:.3f} of a torque limit, task manipulability {suggestion.manipulability:.4g}",
          file=sys.stderr)
    if args.write is None:
        print(posture_block(suggestion, coordinates.posture_written(scenario.robot)), end="")
        return 0
    text = yaml_dump_typed(with_suggested_posture(scenario, suggestion))
    write_atomically(args.write, lambda tmp: Path(tmp).write_text(text))
    print(f"wrote {args.write}: the scenario at the suggested posture")
    return 0


def _parse_point(text):
    if text is None:
        return None
    try:
        return tuple(float(value) for value in text.split(","))
    except ValueError:
        raise ConfigError(f"--tcp-at must be three numbers x,y,z (m), got {text!r}") from None


def _require_writable_file(path):
    folder = Path(path).absolute().parent
    if not folder.is_dir():
        raise ConfigError(f"--write: no such folder {str(folder)!r}")
    if Path(path).is_dir():
        raise ConfigError(f"--write: {str(path)!r} is a directory; give a file name")
