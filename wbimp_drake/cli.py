"""The ``wbimp`` command line: pole maps, and the paper's results in one go."""

from __future__ import annotations

import argparse
import errno
import sys
from typing import NoReturn

from wbimp_drake.common.errors import ConfigError


class _OneLineParser(argparse.ArgumentParser):
    """Reports bad arguments in one line, like every other input error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _add_polemap_arguments(parser):
    from wbimp_drake.scenario.map_arguments import add_map_scenario_arguments

    add_map_scenario_arguments(parser)
    parser.add_argument("--exact", action="store_true", help="call Linearize at every grid point (slow; for verification)")
    parser.add_argument("--out", required=True, help="output directory")
    _add_max_points_argument(parser, "largest grid N_m x N_d of the map")
    parser.add_argument("--sampled", action="store_true",
                        help="also the verdict of the controller sampled at "
                        "simulation.control_period (zero-order hold)")
    parser.add_argument("--computation-delay", action="store_true",
                        help="with --sampled: the controller's output applied one period late")
    parser.add_argument("--environment-stiffness", metavar="LO:HI:N",
                        help="map in contact over the surface's stiffness (N/m, geometric) against "
                        "the m_adm and d_adm grids (needs an environment: section)")


# The default of --max-points is wbimp_drake.analysis.polemap.MAX_GRID_POINTS, which
# the parser does not import (that loads pydrake); tests/test_sweep_plan.py checks
# that the help says the same number.
_MAX_POINTS_HELP = "4,000,000"


def _add_max_points_argument(parser, what):
    parser.add_argument("--max-points", type=int, default=None, metavar="N",
                        help=f"{what} (default: {_MAX_POINTS_HELP}); a larger one is refused "
                        "with its memory estimate")


def _add_sweep_arguments(parser):
    parser.add_argument("sweep", metavar="SWEEP.yaml",
                        help="sweep file (see diagrams/sweep_*.yaml)")
    parser.add_argument("--out", required=True, metavar="FILE.h5",
                        help="result file; an unfinished one of the same sweep is continued")
    backend = parser.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=int, metavar="N",
                         help="local worker processes (default: the core count); 1 computes "
                         "in this process")
    backend.add_argument("--dask", metavar="ADDRESS",
                         help="send the variants to this dask.distributed scheduler, e.g. "
                         "tcp://host:8786")
    parser.add_argument("--dask-timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for the scheduler, and for a worker while it has "
                        "none; then the sweep stops, what is done saved (default: 10)")
    _add_max_points_argument(parser, "largest grid N_m x N_d of one variant")


def _add_robot_arguments(parser):
    parser.add_argument("scenario", help="scenario YAML (see diagrams/)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario field, e.g. --set robot.tcp_frame=arm_7_link")
    parser.add_argument("--suggest-posture", action="store_true",
                        help="find a posture within the position limits that holds itself "
                        "against gravity; print it as a robot.posture_by_joint block")
    parser.add_argument("--effort-fraction", type=float, default=0.5, metavar="F",
                        help="with --suggest-posture: the largest gravity torque as a share of "
                        "each torque limit (default: 0.5)")
    parser.add_argument("--min-manipulability", type=float, default=1e-3, metavar="W",
                        help="with --suggest-posture: the smallest manipulability of the "
                        "TCP in the axes the impedance commands (default: 0.001)")
    parser.add_argument("--tcp-at", metavar="X,Y,Z",
                        help="with --suggest-posture: the TCP's position in the world (m)")
    parser.add_argument("--write", metavar="PATH",
                        help="with --suggest-posture: write the scenario at the posture to PATH "
                        "instead of printing the block")


def _add_margin_arguments(parser, *, tune):
    from wbimp_drake.scenario.map_arguments import add_map_scenario_arguments

    add_map_scenario_arguments(parser)
    if tune:
        parser.add_argument("--delay-margin", type=float, required=True, metavar="S",
                            help="the delay margin to keep (s), e.g. 0.05")
        parser.add_argument("--out", help="output directory for tune.json and tune.png")
    else:
        parser.add_argument("--out", required=True, help="output directory")


def make_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="wbimp",
        description="Whole-body impedance control of wheeled mobile manipulators "
        "(Dietrich et al. 2016) in Drake.",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    polemap = commands.add_parser(
        "polemap", help="stability map over (m_adm, d_adm), with and without compensation (Fig. 4)"
    )
    _add_polemap_arguments(polemap)
    run = commands.add_parser("run", help="simulate a scenario; write summary, log, figures, recording")
    run.add_argument("scenario", help="scenario YAML (see diagrams/)")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario field, e.g. --set admittance.mass=[3.0]")
    run.add_argument("--no-html", action="store_true", help="skip the Meshcat recording")
    run.add_argument("--verbose", action="store_true",
                     help="also Drake's INFO messages (Meshcat's address, say)")
    _add_sweep_arguments(commands.add_parser(
        "sweep", help="pole maps over a list of scenario variants, into one resumable HDF5 file"
    ))
    robot = commands.add_parser(
        "robot", help="the robot as the toolkit sees it: coordinates in order, limits, frames, "
        "masses, gravity torques, manipulability, fastest closed-loop pole")
    _add_robot_arguments(robot)
    _add_margin_arguments(commands.add_parser(
        "margins", help="delay and bandwidth margin maps, and gain, phase and delay margins "
        "at the scenario's admittance (Bode, Nyquist)"), tune=False)
    _add_margin_arguments(commands.add_parser(
        "tune", help="the lightest admittance that keeps a delay margin with compensation"),
        tune=True)
    reproduce = commands.add_parser("reproduce", help="regenerate the paper's results into --out")
    reproduce.add_argument("--out", default="out", help="output directory (default: out)")
    reproduce.add_argument("--quick", action="store_true",
                           help="coarse grids and shortened experiments, for a first look")
    reproduce.add_argument("--full", action="store_true",
                           help="the beyond-paper sections at their full resolution, not the "
                           "coarser defaults their page entries state (slower)")
    reproduce.add_argument("--workers", type=int, metavar="N",
                           help="studies run side by side on N processes (default: the core "
                           "count); 1 runs them one after the other in this process")
    reproduce.add_argument("--sections", metavar="LIST",
                           help="comma-separated sections to run (default: all): paper (fig4, "
                           "justin_maps, experiments, passivity), beyond (lag_maps, hardware_region, "
                           "observers, robustness, sampled_margins, another_robot, damping_design, "
                           "contact, stack), or any of these")
    reproduce.add_argument("--verbose", action="store_true",
                           help="also Drake's INFO messages (Meshcat's addresses, say)")
    commands.add_parser(
        "warm-up", help="compile the fast simulation path into numba's cache now (a first "
        "simulation otherwise starts this in the background)")
    return parser


def _run_polemap(args: argparse.Namespace) -> int:
    from wbimp_drake.studies.polemap_run import run_polemap_command

    return run_polemap_command(args)


def run_run(args: argparse.Namespace) -> int:
    from wbimp_drake.common.drake_logging import drake_log_level, set_drake_log_level
    from wbimp_drake.output.files import output_directory, output_lock

    set_drake_log_level(drake_log_level(args.verbose))
    # One run at a time into one --out, from its check to its last file.
    with output_lock(output_directory(args.out), "wbimp run"):
        return _run_locked(args)


def _run_locked(args: argparse.Namespace) -> int:
    from wbimp_drake.analysis.run_summary import verdict_line
    from wbimp_drake.scenario.overrides import apply_overrides
    from wbimp_drake.environment.wiping import contact_line
    from wbimp_drake.studies.whole_body_run import run_scenario
    from wbimp_drake.scenario.loading import load_scenario

    scenario = apply_overrides(load_scenario(args.scenario), args.set)
    if scenario.study == "platform":
        from wbimp_drake.studies.platform_run import platform_result_line, run_platform_scenario

        summary = run_platform_scenario(scenario, args.out, html=not args.no_html)
        print(f"wrote {args.out}: {platform_result_line(summary)}")
        return 0
    summary = run_scenario(scenario, args.out, html=not args.no_html).summary
    verdict = verdict_line(summary)
    # A run that stopped has no final TCP error to speak of.
    error = "" if summary["diverged"] else f", final TCP error {1000 * summary['tcp_error_final']:.1f} mm"
    print(f"wrote {args.out}: {verdict}{error}, "
          f"real-time factor {summary['sim_time'] / max(summary['wall_time'], 1e-9):.2f}")
    if contact_line(summary):
        print(f"  in contact: {contact_line(summary)}")
    return 0


def run_robot(args: argparse.Namespace) -> int:
    from wbimp_drake.studies.robot_report import describe_model, format_report, refuse_if_refused, report_json
    from wbimp_drake.scenario.loading import load_scenario
    from wbimp_drake.scenario.overrides import apply_overrides

    if not args.suggest_posture and (args.write is not None or args.tcp_at is not None):
        raise ConfigError("--write and --tcp-at go with --suggest-posture")
    scenario = load_scenario(args.scenario)
    if not hasattr(scenario, "robot"):
        raise ConfigError(
            f"{args.scenario} is a {scenario.study}-only scenario: it has no robot to describe")
    scenario = apply_overrides(scenario, args.set)
    if args.suggest_posture:
        from wbimp_drake.studies.suggest_posture import run_suggest_posture

        return run_suggest_posture(scenario, args)
    report = describe_model(scenario)
    print(report_json(report) if args.json else format_report(report), end="" if args.json else "\n")
    refuse_if_refused(report)
    return 0


def run_reproduce(args: argparse.Namespace) -> int:
    from wbimp_drake.output.files import output_directory
    from wbimp_drake.studies.reproduce import reproduce
    from wbimp_drake.studies.reproduce.manifest import parse_sections

    sections = None if args.sections is None else parse_sections(args.sections)
    reproduce(output_directory(args.out), quick=args.quick, full=args.full, workers=args.workers,
              sections=sections, show_progress=True, verbose=args.verbose)
    return 0


def run_sweep_command(args: argparse.Namespace) -> int:
    """``wbimp sweep``: runs the sweep and prints one line of what it did."""
    from wbimp_drake.studies.sweep import load_sweep_config, run_sweep, saved_count

    config = load_sweep_config(args.sweep)
    try:
        result = run_sweep(
            config, args.out, workers=args.workers, dask_address=args.dask,
            dask_timeout=args.dask_timeout, max_points=args.max_points,
        )
    except KeyboardInterrupt:
        saved = saved_count(args.out)
        if saved is not None:
            print(f"wbimp sweep: {saved[0]} of {saved[1]} variants are saved in {args.out}; "
                  "run the same command again to continue", file=sys.stderr)
        raise
    print(result.summary())
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = make_parser().parse_args(argv)
    except KeyboardInterrupt:  # Ctrl+C before the command started
        print("wbimp: interrupted", file=sys.stderr)
        return 130
    handlers = {
        "polemap": _run_polemap,
        "run": run_run,
        "sweep": run_sweep_command,
        "reproduce": run_reproduce,
        "robot": run_robot,
        "margins": _run_margins,
        "tune": _run_tune,
        "warm-up": _run_warm_up,
    }
    try:
        return handlers[args.command](args)
    except ConfigError as error:
        print(f"wbimp {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        # A full disk, a read-only or unwritable folder, a name too long, wherever it
        # was met: one line naming the path, like any other input the command cannot use.
        if error.errno not in _FILE_SYSTEM_ERRORS:
            raise
        where = f" {error.filename!r}:" if error.filename else ""
        print(f"wbimp {args.command}: error:{where} {error.strerror}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ImportError) as error:
        # Ctrl+C while pydrake's extension modules load surfaces as an ImportError.
        if isinstance(error, ImportError) and not _interrupted(error):
            raise
        print(f"wbimp {args.command}: interrupted; nothing was written for the unfinished step",
              file=sys.stderr)
        return 130


_FILE_SYSTEM_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.ENAMETOOLONG, errno.EACCES, errno.EPERM,
                       errno.EROFS)


def _run_margins(args: argparse.Namespace) -> int:
    from wbimp_drake.studies.tune import run_margins_command

    return run_margins_command(args)


def _run_tune(args: argparse.Namespace) -> int:
    from wbimp_drake.studies.tune import run_tune_command

    return run_tune_command(args)


def _run_warm_up(args: argparse.Namespace) -> int:
    from wbimp_drake.studies.warm_up import main as warm_up

    return warm_up()


def _interrupted(error):
    """Whether a KeyboardInterrupt is in the chain of causes of ``error``."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


if __name__ == "__main__":
    sys.exit(main())
