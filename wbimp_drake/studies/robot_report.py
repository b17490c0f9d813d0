"""``wbimp robot SCENARIO``: the model as the toolkit sees it, before any study.

Everything a scenario author needs and cannot read off the URDF: the coordinates
in the plant's order (the order of ``robot.posture``) with their limits, the base
and the locked joints, the frames a TCP can be, the link masses, the gravity
torque the posture takes against each limit, the posture's manipulability, and
the fastest closed-loop pole against the control period.

The report is made even where the posture is outside the position limits, fails
the gravity check or has a TCP that cannot move in a commanded axis, so that the
table shows every joint over its limit; ``refusal`` then says why the studies would refuse the scenario.
"""

import json

import numpy as np

from pydrake.multibody.tree import BodyIndex, FrameIndex

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import coordinates, parsing, posture_check, tcp_check
from wbimp_drake.robot.model import RobotPlants, locked_limits
from wbimp_drake.scenario.schema import Scenario

# A sampled loop behaves like the continuous one while |lambda| T stays below this.
SAMPLING_MARGIN = 0.2


def describe_model(scenario: Scenario, *, poles: bool = True) -> dict:
    """The report as a JSON-ready dict (``poles``: also linearize the closed loop)."""
    plants = RobotPlants(scenario.robot, check_posture=False)
    plant, model = plants.float_plant, plants.model
    config = model.config  # resolved: base joints, posture, torque limits
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    names = coordinates.coordinate_names(plant)
    holding = dict(zip(model.joint_names[model.num_base:], coordinates.gravity_torques(plant, model)))
    limits = dict(zip(model.joint_names[model.num_base:], model.torque_limits))
    rows = []
    for i, name in enumerate(names):
        joint = _joint_of_coordinate(plant, i)
        rows.append({
            "index": i,
            "name": name,
            "joint_type": joint.type_name(),
            "role": "base" if i < model.num_base else (
                "controlled" if i in model.independent else "coupled"),
            "posture": float(model.posture[i]),
            "lower": _number(lower[i]),
            "upper": _number(upper[i]),
            "torque_limit": _number(limits.get(joint.name(), np.inf)) if i >= model.num_base else None,
            "gravity_torque": float(holding[joint.name()]) if joint.name() in holding and i >= model.num_base else None,
        })
    report = {
        "model": config.model,
        "tcp_frame": model.tcp_frame,
        "coordinates": rows,
        "base_joints": list(config.base_joints),
        "locked_joints": _locked_joints(config),
        "tcp_candidates": _tcp_candidates(plant, model),
        "link_masses": _link_masses(plant),
        "manipulability": tcp_check.manipulability(plant, model, model.posture),
        "load_warnings": list(parsing.load_report(config).warnings),
        "repaired_inertias": list(parsing.load_report(config).repaired_inertias),
    }
    report["total_mass"] = float(sum(report["link_masses"].values()))
    report["self_collision"] = self_collision_pairs(plants, scenario)
    report["refusal"] = _refusal(plants, scenario)
    if poles and report["refusal"] is None:
        try:
            report["fastest_pole"] = fastest_pole(scenario)
        except ConfigError as error:  # gains not chosen yet: the model is still worth a look
            report["fastest_pole"] = {"skipped": str(error)}
    return report


def self_collision_pairs(plants: RobotPlants, scenario: "Scenario") -> dict:
    """The self-collision pairs the avoidance considers and their distances (m,
    negative: overlap) at the posture, closest first."""
    from wbimp_drake.control.impedance_law import collision_points
    from wbimp_drake.control.self_collision import SelfCollisionAvoidance, pair_distances, pair_names

    config = scenario.impedance.nullspace.self_collision
    task = SelfCollisionAvoidance.from_config(plants.model, scenario.impedance.nullspace)
    plant = plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plants.model.posture)
    distances = (pair_distances(task, collision_points(plant, context, task._replace(gain=1.0))[0])
                 if task.has_geometry() else np.zeros(0))
    pairs = sorted(zip(pair_names(config, plants.model.config), distances.tolist()), key=lambda item: item[1])
    return {"source": "the model's collision geometry" if config.from_model else "the scenario",
            "gain": float(config.gain), "activation_distance": float(config.activation_distance),
            "pairs": [{"pair": name, "distance": distance} for name, distance in pairs]}


def _refusal(plants, scenario):
    """Why the studies would refuse this robot at its posture (one line), or None."""
    over = posture_check.over_torque_limits(
        plants.float_plant, plants.model, coordinates.gravity_torques(plants.float_plant, plants.model))
    try:
        posture_check.check_posture_in_limits(
            plants.float_plant, plants.model, locked_limits(plants.model.config))
        if over:
            raise posture_check.gravity_error(over)
        tcp_check.check_tcp_moves(plants, scenario.impedance)
    except ConfigError as error:
        return str(error)
    return None


def refuse_if_refused(report: dict) -> None:
    """Raises the report's refusal (after it was printed) as the command's error."""
    if report.get("refusal"):
        raise ConfigError(report["refusal"])


def _number(value):
    return float(value) if np.isfinite(value) else None


def _joint_of_coordinate(plant, i):
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_positions() and joint.position_start() <= i < joint.position_start() + joint.num_positions():
            return joint
    raise AssertionError(f"no joint owns coordinate {i}")


def _locked_joints(config):
    report = parsing.load_report(config)
    return [{"joint": name, "value": value} for name, value in report.locked_joints]


def _tcp_candidates(plant, model):
    """Frames that some controlled joint moves, by name."""
    upper = [
        plant.GetJointByName(name).index()
        for name in dict.fromkeys(model.joint_names[model.num_base:])
    ]
    moved = set(plant.GetBodiesKinematicallyAffectedBy(upper))
    frames = []
    for i in range(plant.num_frames()):
        frame = plant.get_frame(FrameIndex(i))
        generated = frame.name().endswith(("_parent", "_child")) or frame.name().startswith("_")
        if frame.body().index() in moved and frame.name() and not generated:
            frames.append(frame.name())
    return sorted(set(frames))


def _link_masses(plant):
    masses = {}
    for index in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        masses[body.name()] = float(body.default_mass())  # welded links merge only in the tree
    return masses


def fastest_pole(scenario: Scenario) -> dict:
    """The closed loop's fastest pole (compensated, at the scenario's admittance)."""
    from wbimp_drake.analysis.stability import closed_loop_poles
    from wbimp_drake.loop.closed_loop import build_closed_loop

    loop = build_closed_loop(scenario)
    report = closed_loop_poles(loop, loop.create_context())
    remaining = report.remaining
    fastest = float(np.max(np.abs(remaining))) if remaining.size else 0.0
    period = float(scenario.simulation.control_period)
    return {
        "magnitude": fastest,  # rad/s
        "control_period": period,
        "product": fastest * period,
        "max_real": float(report.max_real),
        "verdict": report.verdict,
        "unresolved_because": report.unresolved_because,
    }


def format_report(report: dict) -> str:
    """The report as text, one section per topic."""
    lines = [f"model: {report['model']}", "coordinates (the order of robot.posture):"]
    lines.append(f"  {'#':>3} {'name':<28} {'type':<10} {'role':<10} {'posture':>9} "
                 f"{'lower':>9} {'upper':>9} {'|tau_g|':>9} {'limit':>9}")
    for row in report["coordinates"]:
        lines.append(
            f"  {row['index']:>3} {row['name']:<28} {row['joint_type']:<10} {row['role']:<10} "
            f"{row['posture']:>9.4g} {_text(row['lower'])} {_text(row['upper'])} "
            f"{_text(None if row['gravity_torque'] is None else abs(row['gravity_torque']))} "
            f"{_text(row['torque_limit'])}{_over_mark(row)}"
        )
    lines.append(f"base joints: {', '.join(report['base_joints'])}")
    locked = ", ".join(f"{item['joint']} = {item['value']:g}" for item in report["locked_joints"])
    lines.append(f"locked joints ({len(report['locked_joints'])}): {locked or 'none'}")
    lines.append(f"tcp frame: {report['tcp_frame']}; candidates: {', '.join(report['tcp_candidates'])}")
    heaviest = sorted(report["link_masses"].items(), key=lambda item: -item[1])[:12]
    masses = ", ".join(f"{name} {mass:.3g}" for name, mass in heaviest)
    lines.append(f"link masses (kg), total {report['total_mass']:.2f}; the heaviest: {masses}")
    lines.append(f"manipulability at the posture: {report['manipulability']:.4g}")
    lines.extend(_self_collision_lines(report["self_collision"]))
    pole = report.get("fastest_pole")
    if pole is not None and "skipped" in pole:
        lines.append(f"fastest closed-loop pole: not computed ({pole['skipped']})")
    elif pole is not None:
        advice = "fine" if pole["product"] < SAMPLING_MARGIN else (
            f"above {SAMPLING_MARGIN}: the sampled loop may differ from the continuous one; "
            "lower the gains or simulation.control_period")
        lines.append(
            f"fastest closed-loop pole: {pole['magnitude']:.4g} rad/s; x control period "
            f"{pole['control_period']:g} s = {pole['product']:.3g} ({advice}); "
            f"max real part {pole['max_real']:.3g} ({pole['verdict']}"
            + (f": {pole['unresolved_because']})" if pole.get("unresolved_because") else ")")
        )
    if report["load_warnings"]:  # listed on stderr as the model loaded
        lines.append(f"parser warnings: {len(report['load_warnings'])} (listed above, on stderr)")
    for repair in report["repaired_inertias"]:
        lines.append(f"repaired inertia: {repair['link']}")
    return "\n".join(lines)


def _self_collision_lines(found):
    if not found["pairs"]:
        return ["self-collision pairs: none (impedance.nullspace.self_collision)"]
    state = (f"gain {found['gain']:g} N/m" if found["gain"] > 0 else "gain 0: measured, not avoided")
    lines = [f"self-collision pairs ({len(found['pairs'])}, capsules from {found['source']}; {state}; "
             f"d_0 {found['activation_distance']:g} m), distance at the posture, closest first:"]
    width = max(len(item["pair"]) for item in found["pairs"])
    lines += [f"  {item['pair']:<{width}} {item['distance']:>8.4f} m"
              + ("  <- inside d_0" if item["distance"] < found["activation_distance"] else "")
              for item in found["pairs"]]
    return lines


def _over_mark(row):
    torque, limit = row["gravity_torque"], row["torque_limit"]
    return "  <- over the limit" if torque is not None and limit is not None and abs(torque) > limit else ""


def _text(value):
    return f"{'-':>9}" if value is None else f"{value:>9.4g}"


def report_json(report: dict) -> str:
    return json.dumps(report, indent=2) + "\n"
