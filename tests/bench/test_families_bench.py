"""bench/families.py: the A* variants "H/C" (heuristic and the relaxed operators' costs) solve the
same problems side by side and report per variant."""

from __future__ import annotations

import json

from bench import families


def test_a_variant_names_its_heuristic_and_its_costs():
    assert families.variant_label("hadd/feedback") == "LAZY(A*, h_add), h feedback costs"
    assert families.variant_label("hff/unit") == "LAZY(A*, h_ff), h unit costs"


def test_each_heuristic_solves_the_same_problems(tmp_path):
    out = tmp_path / "families.json"
    argv = ["--count", "1", "--time-limit", "30", "--families", "random", "--workers", "2"]
    argv += ["--heuristics", "hadd", "hff", "--heuristic-costs", "feedback", "--json", str(out)]
    assert families.main(argv) == 0
    report = json.loads(out.read_text())
    assert report["config"]["variants"] == ["hadd/feedback", "hff/feedback"]
    assert list(report["variants"]) == ["hadd/feedback", "hff/feedback"]
    rows = report["problems"]
    assert [r["variant"] for r in rows] == ["hadd/feedback", "hff/feedback"]
    assert rows[0]["name"] == rows[1]["name"] == "random-test-0000"
    for r in rows:  # random-test-0000 takes under a second
        assert r["solved"] and r["valid"], r
    assert report["families"] == report["variants"]["hadd/feedback"]
