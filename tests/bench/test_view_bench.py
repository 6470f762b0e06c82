"""Smoke test of bench/view.py: ``--quick`` (one Clutter problem, once without and once with
five viser clients) against a real ``lazytamp serve``, writing its JSON.  It takes one to two
minutes (each client's tab builds the scene, robot meshes included), so it runs only with
``LAZYTAMP_BENCH_SMOKE=1``."""

from __future__ import annotations

import json
import os

import pytest

pytestmark = pytest.mark.skipif(
    os.environ.get("LAZYTAMP_BENCH_SMOKE") != "1",
    reason="slow (1-2 min): set LAZYTAMP_BENCH_SMOKE=1 to run bench/view.py --quick",
)


def test_quick_view_bench_reports_every_figure(tmp_path):
    pytest.importorskip("viser")
    pytest.importorskip("websockets")
    from bench import view

    out = tmp_path / "view.json"
    assert view.main(["--quick", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["latency_samples"] > 0
    assert 0 <= figures["latency_ms_median"] <= figures["latency_ms_p90"]
    assert figures["scene_updates_per_s_per_client"] > 0
    assert figures["planner_ratio"] is not None and figures["planner_ratio"] > 0
    assert figures["rss_mb_clients"] > 0 and figures["rss_mb_none"] > 0
    assert {r["clients"] for r in figures["runs"]} == {0, 5}
    assert all(r["status"] == "solved" for r in figures["runs"])
