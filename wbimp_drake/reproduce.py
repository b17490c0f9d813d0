"""``wbimp reproduce``: regenerate the paper's results and say which claims held."""

import copy
import html
import json
from pathlib import Path

import numpy as np

from wbimp_drake.polemap import compute_polemap, save_polemap, write_atomically
from wbimp_drake.scenarios import GridConfig, preset

# Table 1's K is not legible in our copy of the paper: show the map for several.
FIG4_STIFFNESSES = (0.5, 1.0, 2.0, 5.0)
FIG4_GRID = GridConfig(lo=0.01, hi=10.0, n=81, log=True)


def fig4_claims(polemap):
    """Sect. 3.5: compensated, every m_adm, d_adm > 0 is stable; uncompensated, some are not."""
    tolerance = polemap.tolerance
    return {
        "compensated: stable on the whole grid": bool(
            np.all(polemap.max_real_compensated < -tolerance)
        ),
        "uncompensated: an unstable region exists": bool(
            np.any(polemap.max_real_uncompensated > tolerance)
        ),
    }


def reproduce_fig4(out_dir):
    """Fig. 4 for each stiffness in FIG4_STIFFNESSES; returns the figure entries."""
    entries = []
    for stiffness in FIG4_STIFFNESSES:
        scenario = copy.deepcopy(preset("linear3dof"))
        scenario.impedance.stiffness = [stiffness]
        scenario.polemap.m_adm = copy.copy(FIG4_GRID)
        scenario.polemap.d_adm = copy.copy(FIG4_GRID)
        polemap = compute_polemap(scenario)
        target = out_dir / "fig4" / f"stiffness_{stiffness:g}"
        _, png = save_polemap(
            polemap, target, title=f"Fig. 4: 3-DOF linear robot, K = {stiffness:g} N/m"
        )
        entries.append(
            {
                "figure": str(png.relative_to(out_dir)),
                "caption": f"Fig. 4, K = {stiffness:g} N/m: max real part of the closed-loop "
                "poles over (m_adm, d_adm), without (left) and with (right) compensation.",
                "claims": fig4_claims(polemap),
            }
        )
    return entries


def write_index(out_dir, entries):
    """out/index.html: every figure with a one-line caption and the claims it checks."""
    rows = []
    for entry in entries:
        claims = "".join(
            f"<li>{'held' if held else '<b>did not hold</b>'}: {html.escape(claim)}</li>"
            for claim, held in entry["claims"].items()
        )
        rows.append(
            f"<figure><img src='{html.escape(entry['figure'])}' width='900'>"
            f"<figcaption>{html.escape(entry['caption'])}<ul>{claims}</ul></figcaption></figure>"
        )
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>wbimp-drake: reproduction"
        "</title></head><body><h1>Dietrich et al. (2016), reproduced with wbimp-drake</h1>"
        + "".join(rows)
        + "</body></html>\n"
    )
    write_atomically(out_dir / "index.html", lambda tmp: Path(tmp).write_text(page))


def reproduce(out_dir):
    """Runs every study and writes figures, claims.json and index.html into out_dir."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    entries = reproduce_fig4(out_dir)
    claims = {entry["figure"]: entry["claims"] for entry in entries}
    write_atomically(
        out_dir / "claims.json", lambda tmp: Path(tmp).write_text(json.dumps(claims, indent=2))
    )
    write_index(out_dir, entries)
    held = sum(all(c.values()) for c in claims.values())
    print(f"wrote {len(entries)} figures to {out_dir}; claims held in {held} of {len(entries)}")
    print(f"open {out_dir / 'index.html'}")
    return claims
