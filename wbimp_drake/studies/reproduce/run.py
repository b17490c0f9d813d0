"""The driver of ``wbimp reproduce``: runs a manifest's studies, checks their claims,
writes claims.json and index.html."""

import dataclasses
import json
import time
from pathlib import Path

from wbimp_drake.output.files import make_directory, output_directory, write_atomically
from wbimp_drake.studies.reproduce.claims import claim_groups
from wbimp_drake.studies.reproduce.deviations import deviations
from wbimp_drake.studies.reproduce.experiments import experiment_entries
from wbimp_drake.studies.reproduce.another_robot import another_robot_entries
from wbimp_drake.studies.reproduce.hardware_region import hardware_region_entries
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.maps import MapCache, fig4_entries, justin_entries, lag_entries
from wbimp_drake.studies.reproduce.observers import observer_entries
from wbimp_drake.studies.reproduce.robustness import robustness_entries
from wbimp_drake.studies.reproduce.sampled_margins import sampled_margins_entries
from wbimp_drake.studies.reproduce.page import write_index


def reproduce(out_dir, quick=False, *, manifest=MANIFEST):
    """Runs every study of ``manifest`` (quickly if ``quick``, or if the manifest says
    so); writes figures, recordings, claims.json and index.html into out_dir.

    Returns:
        the claims.json groups: [{"section", "result", "claims": [Claim.record()]}].
    """
    start = time.perf_counter()
    if quick:
        manifest = dataclasses.replace(manifest, quick=True)
    manifest.validate()
    out_dir = make_directory(output_directory(out_dir))
    maps = MapCache()
    entries = fig4_entries(manifest, maps, out_dir)
    # The experiments run first: Justin's maps are also drawn at their last postures.
    experiments = experiment_entries(manifest, out_dir)
    postures = {
        posture.name: experiments.last_postures[posture.scenario, posture.platform]
        for posture in manifest.justin_maps.run_postures
    }
    entries += justin_entries(manifest, maps, out_dir, postures)
    for platform_entries in experiments.entries.values():
        entries += platform_entries
    entries += lag_entries(manifest, maps, out_dir)
    entries += hardware_region_entries(manifest, out_dir)
    entries += observer_entries(manifest, out_dir)
    entries += robustness_entries(manifest, out_dir)
    entries += sampled_margins_entries(manifest, out_dir)
    entries += another_robot_entries(manifest, out_dir)
    claims = claim_groups(entries)
    write_atomically(
        out_dir / "claims.json", lambda tmp: Path(tmp).write_text(json.dumps(claims, indent=2) + "\n")
    )
    found = deviations(entries)
    elapsed = time.perf_counter() - start
    write_index(out_dir, entries, elapsed, found)
    held = sum(all(claim["holds"] for claim in group["claims"]) for group in claims)
    print(f"wrote {out_dir}: claims held in {held} of {len(claims)} result groups "
          f"({elapsed:.0f} s); open {out_dir / 'index.html'}")
    return claims
