"""``wbimp polemap``: the pole map over (m_adm, d_adm) of the scenario a command's
arguments name, with and without compensation (or its contact maps), written and
summarized in a few lines."""

import argparse
from collections.abc import Callable
from pathlib import Path

from wbimp_drake.analysis.contact_maps import compute_contact_maps, save_contact_maps
from wbimp_drake.analysis.polemap import PoleMap, check_grid_size, compute_polemap, save_polemap
from wbimp_drake.output.files import atomic_directory, check_replaceable, output_directory
from wbimp_drake.scenario.command_line import map_scenario, map_title
from wbimp_drake.scenario.schema import parse_grid

POLEMAP_FILES = ("polemap.npz", "polemap.png")


def run_polemap_command(args: argparse.Namespace) -> int:
    """``wbimp polemap``: the pole map of the scenario the arguments name, or its contact
    maps with ``--environment-stiffness``; prints what it wrote and the summary."""
    out = output_directory(args.out)
    if args.environment_stiffness is not None:
        return run_contact_maps(args, out)
    check_replaceable(out, POLEMAP_FILES, "wbimp polemap")
    scenario = map_scenario(args)
    check_grid_size(scenario, args.max_points)
    polemap = compute_polemap(scenario, exact=args.exact)
    with atomic_directory(out, POLEMAP_FILES, "wbimp polemap") as tmp:
        save_polemap(polemap, tmp, title=map_title(scenario))
    print(f"wrote {out / 'polemap.npz'} and {out / 'polemap.png'}")
    for line in polemap_summary(polemap):
        print(line)
    return 0


def run_contact_maps(args: argparse.Namespace, out: Path) -> int:
    """``wbimp polemap --environment-stiffness``: the contact maps (analysis/contact_maps.py)."""
    files = ("contact_maps.npz", "contact_maps.png")
    check_replaceable(out, files, "wbimp polemap")
    scenario = map_scenario(args)
    stiffness = parse_grid(args.environment_stiffness, "--environment-stiffness", log=True)
    period = scenario.simulation.control_period if scenario.polemap.sampled else 0.0
    maps = compute_contact_maps(scenario, stiffness.values(), scenario.polemap.m_adm.values(),
                                scenario.polemap.d_adm.values(), period=period,
                                delay=scenario.polemap.computation_delay)
    with atomic_directory(out, files, "wbimp polemap") as tmp:
        save_contact_maps(maps, tmp, title=f"In contact: {scenario.description}")
    print(f"wrote {out / files[0]} and {out / files[1]}")
    for line in maps.summary():
        print(line)
    return 0


def polemap_summary(polemap: PoleMap) -> list[str]:
    """The lines wbimp polemap prints: the unstable share, and the marginal share and
    the unresolved points wherever there are any."""
    def pair(share: Callable[[bool], float]) -> str:
        return f"{100 * share(False):.1f} % of the grid without compensation, " \
               f"{100 * share(True):.1f} % with compensation"

    lines = [f"unstable: {pair(polemap.unstable_share)}"]
    if polemap.marginal_share(False) or polemap.marginal_share(True):
        lines.append(f"marginal (|max_real| <= {polemap.tolerance:g} 1/s, neither stable nor "
                     f"unstable): {pair(polemap.marginal_share)}")
    counts = [polemap.unresolved_count(c) for c in (False, True)]
    if any(counts):
        lines.append(f"unresolved (no verdict: beyond what double precision resolves, "
                     f"docs/architecture.md section 4): {counts[0]} points without "
                     f"compensation, {counts[1]} with compensation, of "
                     f"{polemap.max_real(False).size}")
    if polemap.sampled_rate is not None:
        sampled = [polemap.unresolved_count(c, sampled=True) for c in (False, True)]
        lines.append(f"sampled at {polemap.control_period:g} s: the verdict differs from the "
                     f"continuous one on {int(polemap.disagreement(False).sum())} points without "
                     f"compensation, {int(polemap.disagreement(True).sum())} with compensation"
                     + (f"; unresolved sampled: {sampled[0]} and {sampled[1]} points"
                        if any(sampled) else ""))
    return lines
