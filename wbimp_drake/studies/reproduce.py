"""``wbimp reproduce``: regenerate the paper's results and say which claims held.

Fig. 4 on the 3-DOF robot; pole maps of Rollin' Justin at two configurations; the
experiments E1-E3 with and without compensation, on the ideal and the type (1,2)
platform; beyond the paper, Justin's maps on platforms of finite bandwidth.
Everything lands in one directory with an index.html.
"""

import copy
import dataclasses
import html
import json
import time
from pathlib import Path

import numpy as np

from wbimp_drake.output import plots
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.analysis.polemap import compute_polemap, save_polemap, write_atomically
from wbimp_drake.studies.whole_body_run import run_scenario
from wbimp_drake.scenario.schema import GridConfig, load_scenario, preset, shipped_scenario
from wbimp_drake.analysis.stability import closed_loop_poles

# Table 1's K is not legible in our copy of the paper: show the map for several.
FIG4_STIFFNESSES = (0.5, 1.0, 2.0, 5.0)
FIG4_GRID = GridConfig(lo=0.01, hi=10.0, n=81, log=True)
# --quick: coarse grids and experiments cut short, for a first look (claims that
# need the whole run may then not hold).
QUICK_GRID_POINTS = 9
QUICK_DURATION = 1.5  # s
EXPERIMENTS = ("justin_e1.yaml", "justin_e2.yaml", "justin_e3.yaml")
PLATFORMS = ("ideal", "type12")
# The lag platforms of the study beyond the paper: bandwidth (rad/s), delay (s), and
# whether compensation keeps the whole map stable there (what we found).
LAG_PLATFORMS = ((20.0, 0.0, True), (5.0, 0.0, True), (2.0, 0.0, True),
                 (20.0, 0.1, True), (20.0, 0.2, False))
# E2: without compensation the paper's base "changes its moving direction
# repeatedly" after the release; slower base motion than this does not count.
BASE_SPEED_FLOOR = 0.005  # m/s: slower base motion does not count as moving


@dataclasses.dataclass
class Entry:
    """One result on the index page."""

    section: str
    caption: str
    figures: list
    claims: dict
    recording: str = ""


def _coarse(grid, quick):
    return dataclasses.replace(grid, n=min(grid.n, QUICK_GRID_POINTS)) if quick else copy.copy(grid)


def reproduce_fig4(out_dir, quick=False):
    """Fig. 4 for each stiffness in FIG4_STIFFNESSES."""
    entries = []
    for stiffness in FIG4_STIFFNESSES:
        scenario = preset("linear3dof")
        scenario.impedance.stiffness = [stiffness]
        scenario.polemap.m_adm = _coarse(FIG4_GRID, quick)
        scenario.polemap.d_adm = _coarse(FIG4_GRID, quick)
        polemap = compute_polemap(scenario)
        target = out_dir / "fig4" / f"stiffness_{stiffness:g}"
        _, png = save_polemap(
            polemap, target, title=f"Fig. 4: 3-DOF linear robot, K = {stiffness:g} N/m"
        )
        tolerance = polemap.tolerance
        entries.append(
            Entry(
                section="Fig. 4: the 3-DOF linear robot (Sect. 3.5)",
                caption=f"K = {stiffness:g} N/m: max real part of the closed-loop poles over "
                "(m_adm, d_adm), without (left) and with (right) compensation.",
                figures=[str(png.relative_to(out_dir))],
                claims={
                    "with compensation every m_adm, d_adm > 0 of the grid is stable": bool(
                        np.all(polemap.max_real_compensated < -tolerance)
                    ),
                    "without compensation an unstable region exists at small m_adm, d_adm": bool(
                        polemap.max_real_uncompensated[0, 0] > tolerance
                    ),
                },
            )
        )
    return entries


def reproduce_justin_maps(out_dir, postures, quick=False):
    """Justin's pole maps (ideal platform) at each named posture.

    Returns (entries, the PoleMap of each posture).
    """
    entries = []
    polemaps = {}
    for name, posture in postures.items():
        scenario = preset("justin")
        scenario.robot.posture = list(map(float, posture))
        scenario.polemap.m_adm = _coarse(scenario.polemap.m_adm, quick)
        scenario.polemap.d_adm = _coarse(scenario.polemap.d_adm, quick)
        polemap = compute_polemap(scenario)
        polemaps[name] = polemap
        target = out_dir / "justin_polemap" / name
        _, png = save_polemap(
            polemap, target,
            title=f"Rollin' Justin ({name.replace('_', ' ')}): M_adm, D_adm scaled at "
            "Table 3's ratios",
            markers={"Table 3": (7.5, 24.0), "E3": (3.0, 21.0)},
        )
        # The two admittances of the paper, linearized exactly (not read off the grid).
        verdicts = {}
        loop = build_closed_loop(scenario)
        context = loop.create_context()
        admittance = loop.admittance.GetMyMutableContextFromRoot(context)
        controller = loop.controller.GetMyMutableContextFromRoot(context)
        for label, mass, damping in [
            ("Table 3", [7.5, 7.5, 2.5], [24.0, 24.0, 8.0]),
            ("E3", [3.0, 3.0, 1.0], [21.0, 21.0, 7.0]),
        ]:
            loop.admittance.set_mass(admittance, mass)
            loop.admittance.set_damping(admittance, damping)
            for compensation in (True, False):
                loop.controller.set_compensation(controller, compensation)
                verdicts[label, compensation] = closed_loop_poles(loop, context)
        tolerance = polemap.tolerance
        describe = {key: f"{report.verdict} ({report.max_real:+.3f} 1/s)" for key, report in verdicts.items()}
        entries.append(
            Entry(
                section="Stability maps of Rollin' Justin (ideal platform)",
                caption=f"{name.replace('_', ' ')}: max real part of the closed-loop poles; "
                f"Table 3 without/with compensation: {describe['Table 3', False]} / "
                f"{describe['Table 3', True]}; E3 without/with: {describe['E3', False]} / "
                f"{describe['E3', True]}.",
                figures=[str(png.relative_to(out_dir))],
                claims={
                    "with compensation the whole grid is stable": bool(
                        np.all(polemap.max_real_compensated < -tolerance)
                    ),
                    "without compensation an unstable region exists": bool(
                        np.any(polemap.max_real_uncompensated > tolerance)
                    ),
                    "Table 3's admittance is stable even without compensation (E1)": (
                        verdicts["Table 3", False].verdict == "stable"
                    ),
                    "E3's critical admittance: stable with compensation": (
                        verdicts["E3", True].verdict == "stable"
                    ),
                    "E3's critical admittance: unstable without compensation": (
                        verdicts["E3", False].verdict == "unstable"
                    ),
                },
            )
        )
    return entries, polemaps


def reproduce_lag_maps(out_dir, ideal, quick=False):
    """Beyond the paper (DESIGN 3.2, 9): Justin's maps on platforms of finite bandwidth
    and delay, against the ideal platform's map ``ideal`` (nominal posture)."""
    entries = []
    ideal_share = ideal.unstable_share(compensated=False)
    for bandwidth, delay, compensation_suffices in LAG_PLATFORMS:
        scenario = preset("justin")
        scenario.platform.kind = "lag"
        scenario.platform.lag.bandwidth = bandwidth
        scenario.platform.lag.delay = delay
        scenario.polemap.m_adm = _coarse(scenario.polemap.m_adm, quick)
        scenario.polemap.d_adm = _coarse(scenario.polemap.d_adm, quick)
        polemap = compute_polemap(scenario)
        name = f"bandwidth_{bandwidth:g}" + (f"_delay_{delay:g}" if delay else "")
        _, png = save_polemap(
            polemap, out_dir / "justin_lag_polemap" / name,
            title=f"Rollin' Justin on a {scenario.platform.describe()}: M_adm, D_adm scaled "
            "at Table 3's ratios",
            markers={"Table 3": (7.5, 24.0), "E3": (3.0, 21.0)},
        )
        loop = build_closed_loop(scenario)
        context = loop.create_context()
        controller = loop.controller.GetMyMutableContextFromRoot(context)
        table3 = {}
        for compensation in (True, False):
            loop.controller.set_compensation(controller, compensation)
            table3[compensation] = closed_loop_poles(loop, context)
        share = polemap.unstable_share(compensated=False)
        compensated_share = polemap.unstable_share(compensated=True)
        whole_grid_stable = bool(np.all(polemap.max_real_compensated < -polemap.tolerance))
        claims = {
            "without compensation the unstable region is larger than on the ideal platform": (
                share > ideal_share
            ),
        }
        if compensation_suffices:
            claims["with compensation the whole grid is stable"] = whole_grid_stable
        else:
            claims["compensation no longer keeps the whole grid stable"] = not whole_grid_stable
        entries.append(
            Entry(
                section="Beyond the paper: Rollin' Justin on a platform of finite bandwidth",
                caption=f"rd follows rd_des through a lag ({scenario.platform.lag.describe()}): "
                "max real part of the "
                f"closed-loop poles. Unstable without compensation: {100 * share:.0f} % of "
                f"the grid (ideal platform: {100 * ideal_share:.0f} %), with compensation: "
                f"{100 * compensated_share:.0f} %. Table 3 without/with compensation: "
                f"{table3[False].verdict} ({table3[False].max_real:+.3f} 1/s) / "
                f"{table3[True].verdict} ({table3[True].max_real:+.3f} 1/s).",
                figures=[str(png.relative_to(out_dir))],
                claims=claims,
            )
        )
    return entries


def _base_reversals(out_dir, after):
    """How often the base's forward velocity changes sign after ``after`` (E2)."""
    with np.load(out_dir / "log.npz") as log:
        moving = (log["time"] > after) & (np.abs(log["v"][:, 0]) > BASE_SPEED_FLOOR)
        signs = np.sign(log["v"][moving, 0])
    return int(np.sum(signs[1:] != signs[:-1]))


def _experiment_claims(name, summaries, scenario):
    on, off = summaries[True], summaries[False]
    if name == "justin_e1.yaml":
        return {
            "with compensation the TCP reaches its target (1 cm band)": on["stable"],
            "without compensation the loop still stays stable at Table 3's gains": off["stable"],
        }
    if name == "justin_e2.yaml":
        return {
            "with compensation the TCP error converges after the release": on["stable"],
            "without compensation the base reverses its direction more often": (
                off["base_reversals"] > on["base_reversals"]
            ),
        }
    return {
        "with compensation the TCP is back within 1 cm in under 3 s": (
            on["stable"] and on["settle_time"] is not None
            and on["settle_time"] - (scenario.push.start + scenario.push.duration) < 3.0
        ),
        "without compensation the loop is unstable": not off["stable"],
    }


def _comparison_entry(out_dir, stem, platform, scenario, claims):
    """The paper's view of an experiment: with and without compensation overlaid."""
    runs = out_dir / "experiments"
    logs = {}
    for label in ("with", "without"):
        with np.load(runs / f"{stem}_{platform}_{label}" / "log.npz") as data:
            logs[f"{label} compensation"] = {key: data[key] for key in data.files}
    target = runs / f"{stem}_{platform}_comparison.png"
    joint = scenario.simulation.plot_joint or str(next(iter(logs.values()))["joint_names"][0])
    write_atomically(
        target,
        lambda tmp: plots.plot_comparison(
            logs, tmp, title=f"{scenario.description} ({platform} platform)", joint_name=joint
        ),
    )
    return Entry(
        section=f"Experiments on the {platform} platform",
        caption=f"{scenario.description}: with and without compensation overlaid "
        "(TCP, energy of eq. (24), base, torso pitch joint).",
        figures=[str(target.relative_to(out_dir))],
        claims=claims,
    )


def reproduce_experiments(out_dir, quick=False):
    """E1-E3 with and without compensation on each platform model."""
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()  # one server for every recording
    entries = []
    finals = {}
    for platform in PLATFORMS:
        for name in EXPERIMENTS:
            summaries = {}
            scenario = load_scenario(shipped_scenario(name))
            scenario.platform.kind = platform
            if quick:
                scenario.simulation.duration = min(scenario.simulation.duration, QUICK_DURATION)
            stem = name.removesuffix(".yaml").removeprefix("justin_")
            for compensation in (True, False):
                run = copy.deepcopy(scenario)
                run.impedance.compensation = compensation
                label = "with" if compensation else "without"
                target = out_dir / "experiments" / f"{stem}_{platform}_{label}"
                meshcat.Delete()
                summary = run_scenario(run, target, meshcat=meshcat).summary
                release = run.push.start + run.push.duration if run.push.is_active() else 0.0
                summary["base_reversals"] = _base_reversals(target, release)
                summaries[compensation] = summary
                if platform == "ideal" and compensation and stem == "e1":
                    with np.load(target / "log.npz") as log:
                        finals["after_E1"] = log["q"][-1].copy()
                entries.append(
                    Entry(
                        section=f"Experiments on the {platform} platform",
                        caption=f"{run.description} ({platform} platform), {label} compensation: "
                        f"{'stable' if summary['stable'] else 'NOT stable'}"
                        + (f", stopped at {summary['diverged_at']:.2f} s ({summary['diverged_because']})"
                           if summary["diverged"] else "")
                        + f"; max TCP error {100 * summary['tcp_error_max']:.1f} cm; "
                        f"base reversals after release {summary['base_reversals']}.",
                        figures=[
                            str((target / f).relative_to(out_dir))
                            for f in ("tcp.png", "energy.png", "joint.png", "base.png", "snapshots.png")
                        ],
                        claims={},
                        recording=str((target / "recording.html").relative_to(out_dir)),
                    )
                )
            claims = _experiment_claims(name, summaries, scenario)
            entries.append(_comparison_entry(out_dir, stem, platform, scenario, claims))
    return entries, finals


def write_index(out_dir, entries, elapsed):
    """out/index.html: every figure and recording with its caption and claims."""
    held = sum(all(e.claims.values()) for e in entries if e.claims)
    checked = sum(1 for e in entries if e.claims)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        "<title>wbimp-drake: Dietrich et al. (2016) reproduced</title>",
        "<style>body{font-family:sans-serif;max-width:1300px;margin:auto}"
        "img{max-width:100%;border:1px solid #ddd;margin:4px 0}"
        ".held{color:#176117}.failed{color:#a01010;font-weight:bold}"
        "figure{margin:1.2em 0;border-bottom:1px solid #eee}</style></head><body>",
        "<h1>Whole-body impedance control of wheeled mobile manipulators, reproduced</h1>",
        f"<p>Dietrich et al., Autonomous Robots 2016, regenerated by <code>wbimp reproduce</code> "
        f"in {elapsed:.0f} s. Claims held in {held} of {checked} result groups.</p>",
    ]
    section = None
    for entry in entries:
        if entry.section != section:
            section = entry.section
            parts.append(f"<h2>{html.escape(section)}</h2>")
        claims = "".join(
            f"<li class='{'held' if ok else 'failed'}'>{'held' if ok else 'did not hold'}: "
            f"{html.escape(claim)}</li>"
            for claim, ok in entry.claims.items()
        )
        images = "".join(f"<img src='{html.escape(f)}' loading='lazy'>" for f in entry.figures)
        recording = ""
        if entry.recording:
            recording = (
                f"<details><summary>Meshcat recording (<a href='{html.escape(entry.recording)}'>"
                "open</a>)</summary><iframe loading='lazy' width='100%' height='520' "
                f"src='{html.escape(entry.recording)}'></iframe></details>"
            )
        parts.append(
            f"<figure><figcaption>{html.escape(entry.caption)}</figcaption>{images}{recording}"
            f"{'<ul>' + claims + '</ul>' if claims else ''}</figure>"
        )
    parts.append("</body></html>\n")
    page = "".join(parts)
    write_atomically(out_dir / "index.html", lambda tmp: Path(tmp).write_text(page))


def reproduce(out_dir, quick=False):
    """Runs every study; writes figures, recordings, claims.json and index.html."""
    start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    entries = reproduce_fig4(out_dir, quick)
    experiments, finals = reproduce_experiments(out_dir, quick)
    postures = {"nominal_posture": preset("justin").robot.posture, **finals}
    maps, polemaps = reproduce_justin_maps(out_dir, postures, quick)
    entries += maps
    entries += experiments
    entries += reproduce_lag_maps(out_dir, polemaps["nominal_posture"], quick)
    claims = [
        {"section": e.section, "result": e.caption, "claims": e.claims} for e in entries if e.claims
    ]
    write_atomically(
        out_dir / "claims.json", lambda tmp: Path(tmp).write_text(json.dumps(claims, indent=2) + "\n")
    )
    elapsed = time.perf_counter() - start
    write_index(out_dir, entries, elapsed)
    held = sum(all(c["claims"].values()) for c in claims)
    print(f"wrote {out_dir}: claims held in {held} of {len(claims)} result groups "
          f"({elapsed:.0f} s); open {out_dir / 'index.html'}")
    return claims
