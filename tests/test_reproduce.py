"""``wbimp reproduce`` end to end, on a small manifest: one map per map study, one
experiment on one platform, cut short."""

import json

from claim_records import cited_number_problems, claims_json_problems, page_deviations


def test_reproduce_writes_every_study_and_the_index(small_reproduction):
    tmp_path, groups, (out, err) = small_reproduction
    # Drake's INFO lines (each worker's Meshcat address) stay quiet without --verbose;
    # the printed text also holds what the spawned workers wrote.
    assert "Meshcat listening" not in err + out
    assert out.strip().splitlines()[-1].endswith(f"open {tmp_path / 'index.html'}")
    assert (tmp_path / "fig4" / "stiffness_1" / "polemap.npz").exists()
    assert not (tmp_path / "fig4" / "stiffness_2").exists()
    assert (tmp_path / "justin_polemap" / "nominal_posture" / "polemap.png").exists()
    for name in ("tcp.png", "energy.png", "joint.png", "snapshots.png", "recording.html"):
        assert (tmp_path / "experiments" / "e3_ideal_with" / name).exists()
    assert (tmp_path / "experiments" / "e3_ideal_comparison.png").stat().st_size > 10_000
    assert sorted(p.name for p in (tmp_path / "justin_lag_polemap").iterdir()) == ["bandwidth_20_delay_0.2"]
    page = (tmp_path / "index.html").read_text()
    for path in ("fig4/stiffness_1/polemap.png", "experiments/e3_ideal_comparison.png",
                 "experiments/e3_ideal_without/recording.html",
                 "justin_lag_polemap/bandwidth_20_delay_0.2/polemap.png"):
        assert path in page
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert claims == groups
    assert claims_json_problems(claims) == []
    sections = [c["section"].split(":")[0] for c in claims]
    assert sections[:4] == [
        "Fig. 4", "Stability maps of Rollin' Justin (ideal platform)",
        "Experiments on the ideal platform", "Beyond the paper",
    ]
    assert set(sections[4:]) == {"Beyond the paper"}  # the hardware region, the observers
    # The maps' claims hold on the coarse grid; the run was cut before its settle
    # window, so no claim on it holds.
    for group in (claims[0], claims[1]):
        assert all(claim["holds"] for claim in group["claims"]), group
    for group in (claims[0], claims[1]):
        assert all(claim["kind"] == "paper" for claim in group["claims"])
    assert [c["name"] for c in claims[2]["claims"]] == [
        "e3_transient_duration", "e3_back_fast_after_release", "e3_unstable_without_compensation",
        "e3_touch_limit_time", "e3_touch_below_limit_at_table3",
    ]
    assert [c["holds"] for c in claims[2]["claims"]] == [False] * 5
    # The paper's numbers beside ours; the growth rate comes from the linearization.
    transient, _, growth, limit, _ = claims[2]["claims"]
    assert (transient["paper"], transient["tolerance"], transient["unit"]) == (1.5, 0.75, "s")
    assert growth["ours"] > 0 and (limit["paper"], limit["tolerance"]) == (1.5, 0.5)
    # The page's texts cite the run's numbers as claims.json has them.
    texts = page_deviations(page)
    assert cited_number_problems(texts, claims) == []
    assert f"grows at (ideal platform: {growth['ours']:+.2f} 1/s)" in texts["E3's touch and time scale"]
    assert {c["kind"] for c in claims[3]["claims"]} == {"regression"}
    assert "undetermined" in page
    held = sum(all(c["holds"] for c in group["claims"]) for group in claims)
    assert f"Claims held in {held} of {len(claims)} result groups" in page
    assert page.count("<tr class=") == sum(len(group["claims"]) for group in claims)
    # The summary first: its cards link to every section, the first figure before any claim.
    assert page.index("<h2>Summary</h2>") < page.index("<img") < page.index("<table class='claims'>")
    assert "Where this reproduction deviates from the paper" in page
    assert "damping ratio" in page
