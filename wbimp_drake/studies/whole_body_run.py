"""``wbimp run``: simulate one scenario and write what a reader needs to judge it."""

import dataclasses
import json
from pathlib import Path

import numpy as np

from pydrake.geometry import Meshcat

from wbimp_drake.output import plots
from wbimp_drake.analysis.energy import RunAnalysis, analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.files import atomic_directory, check_replaceable, output_directory, write_atomically
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.robot.parsing import model_load_summary
from wbimp_drake.studies.contact_study import contact_summary
from wbimp_drake.scenario.loading import dump_scenario
from wbimp_drake.loop.simulation import SimulationLog, simulate
from wbimp_drake.scenario.schema import Scenario

# Every file wbimp run writes, for a whole-body study (the first line) or a platform
# study (the second), recording.html only with html=True: an --out that holds nothing
# else is a previous run's output and is replaced as a whole.
RUN_FILES = ("log.npz", "tcp.png", "energy.png", "base.png", "joint.png", "snapshots.png",
             "path.png", "steering.png", "wheel_speeds.png",
             "recording.html", "scenario.yaml", "summary.json")


@dataclasses.dataclass
class RunResult:
    """What one whole-body run produced: its summary.json, its log and their analysis."""

    summary: dict
    log: SimulationLog
    analysis: RunAnalysis


def run_scenario(scenario: Scenario, out_dir: str | Path, *, html: bool = True,
                 meshcat: Meshcat | None = None, show_progress: bool = True) -> RunResult:
    """Simulates the scenario and writes summary.json, log.npz, figures, the
    recording and the resolved scenario into out_dir, as a whole: the files appear
    together once all are written (see wbimp_drake.output.files.atomic_directory).

    Everything that can be checked (the scenario, out_dir, simulation.plot_joint) is
    checked before the simulation starts.

    Parameters
    ----------
    scenario : Scenario
        A whole-body scenario.
    out_dir : str or Path
        The output directory (``wbimp run --out``).
    html : bool
        Record the run in Meshcat and write recording.html.
    meshcat : Meshcat, optional
        The Meshcat to record in (implies html); a new one if None.
    show_progress : bool
        A progress bar on a terminal.

    Returns
    -------
    RunResult
        summary.json's content, the log and its analysis.

    Examples
    --------
    >>> import tempfile
    >>> from wbimp_drake import preset, run_scenario
    >>> scenario = preset("linear3dof")
    >>> scenario.simulation.duration = 0.05
    >>> with tempfile.TemporaryDirectory() as out:
    ...     result = run_scenario(scenario, f"{out}/run", html=False, show_progress=False)
    >>> result.summary["verdict"], result.summary["all_finite"]
    ('undetermined', True)
    """
    scenario.validate()
    out_dir = output_directory(out_dir)
    check_replaceable(out_dir, RUN_FILES, "wbimp run")
    robot_plants = RobotPlants(scenario.robot)
    joint, joint_name = _plot_joint(scenario, robot_plants.model)
    if meshcat is None and html:
        meshcat = _meshcat()
    log = simulate(scenario, meshcat=meshcat, show_progress=show_progress)
    run = analyze_run(scenario, log, robot_plants)
    summary = summarize(scenario, log, run)
    summary.update(model_load_summary(scenario.robot))
    summary.update(contact_summary(scenario, log, run))
    with atomic_directory(out_dir, RUN_FILES, "wbimp run") as tmp:
        _write_run(tmp, scenario, log, run, summary, robot_plants, (joint, joint_name), meshcat)
    return RunResult(summary=summary, log=log, analysis=run)


def _write_run(out_dir, scenario, log, run, summary, robot_plants, plot_joint, meshcat):
    label = "with" if scenario.impedance.compensation else "without"
    title = f"{scenario.description} ({label} compensation)"
    joint, joint_name = plot_joint

    def save_npz(tmp: str) -> None:
        with open(tmp, "wb") as stream:
            np.savez(stream, **log.arrays(), **{f"analysis_{k}": v for k, v in run.arrays().items()})

    write_atomically(out_dir / "log.npz", save_npz)
    write_atomically(out_dir / "tcp.png", lambda tmp: plots.plot_tcp_response(log, run, tmp, title=title))
    write_atomically(out_dir / "energy.png", lambda tmp: plots.plot_energy(log, run, tmp, title=title))
    write_atomically(out_dir / "base.png", lambda tmp: plots.plot_base(log, tmp, title=title))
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
