"""``wbimp run``: simulate one scenario and write what a reader needs to judge it."""

import json
from pathlib import Path

import numpy as np
import yaml

from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from wbimp_drake.output import plots
from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.analysis.polemap import write_atomically
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.schema import Scenario, check_keys, dump_scenario
from wbimp_drake.loop.simulation import simulate


def apply_overrides(scenario, assignments):
    """Applies ``key.path=value`` assignments (values in YAML) on top of a scenario."""
    data = {}
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set must be key=value, got {assignment!r}")
        try:
            value = yaml_load(data=f"value: {text}")["value"]
        except (RuntimeError, yaml.YAMLError):
            raise ConfigError(f"--set {key}: not a YAML value: {text!r}") from None
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    if not data:
        return scenario
    check_keys(data, Scenario, "")
    try:
        updated = yaml_load_typed(schema=Scenario, data=yaml_dump(data), defaults=scenario)
    except (RuntimeError, ValueError, TypeError, AssertionError) as error:
        raise ConfigError(f"--set: a value has the wrong type: {str(error).splitlines()[0]}") from None
    return updated.validate()


def run_scenario(scenario, out_dir, *, html=True, meshcat=None, show_progress=True):
    """Simulates the scenario and writes summary.json, log.npz, figures, the
    recording and the resolved scenario into out_dir. Returns the summary.

    Args:
        html: record the run in Meshcat and write recording.html.
        meshcat: the Meshcat to record in (implies html); a new one if None.
    """
    out_dir = Path(out_dir)
    if meshcat is None and html:
        meshcat = _meshcat()
    log = simulate(scenario, meshcat=meshcat, show_progress=show_progress)
    robot_plants = RobotPlants(scenario.robot)
    run = analyze_run(scenario, log, robot_plants)
    summary = summarize(scenario, log, run)

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"--out: cannot create {str(out_dir)!r}: {error.strerror}") from None
    label = "with" if scenario.impedance.compensation else "without"
    title = f"{scenario.description} ({label} compensation)"

    def save_npz(tmp):
        with open(tmp, "wb") as stream:
            np.savez(stream, **log.arrays(), **{f"analysis_{k}": v for k, v in run.arrays().items()})

    write_atomically(out_dir / "log.npz", save_npz)
    write_atomically(out_dir / "tcp.png", lambda tmp: plots.plot_tcp_response(log, run, tmp, title=title))
    write_atomically(out_dir / "energy.png", lambda tmp: plots.plot_energy(log, run, tmp, title=title))
    write_atomically(out_dir / "base.png", lambda tmp: plots.plot_base(log, tmp, title=title))
    joint, joint_name = _plot_joint(scenario, robot_plants.model)
    write_atomically(
        out_dir / "joint.png",
        lambda tmp: plots.plot_joint(
            log, joint, tmp, title=f"{title}: {joint_name}",
            compensation_torque=log.tau_comp[:, joint],
        ),
    )
    write_atomically(
        out_dir / "snapshots.png",
        lambda tmp: plots.plot_snapshots(
            robot_plants.float_plant, log, run, tmp, title=title,
        ),
    )
    if meshcat is not None:
        page = meshcat.StaticHtml()
        write_atomically(out_dir / "recording.html", lambda tmp: Path(tmp).write_text(page))
    write_atomically(out_dir / "scenario.yaml", lambda tmp: dump_scenario(scenario, tmp))
    write_atomically(
        out_dir / "summary.json", lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=2) + "\n")
    )
    return summary


def _plot_joint(scenario, model):
    """Index among the upper-body joints, and name, of the joint figure's joint."""
    names = model.joint_names[model.num_base :]
    name = scenario.simulation.plot_joint or names[0]
    if name not in names:
        raise ConfigError(
            f"simulation.plot_joint: {name!r} is not a controlled upper-body joint "
            f"(one of {', '.join(names)})"
        )
    return names.index(name), name


def _meshcat():
    from pydrake.geometry import Meshcat

    return Meshcat()
