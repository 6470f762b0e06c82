"""Smoke test of bench/load.py: ``--quick`` (50 clients, 10 SSE subscribers, 2 descriptor
cycles, 5 s storage runs) against real ``lazytamp serve`` processes, writing its JSON.  It
takes about two minutes (the descriptor cycles wait out the request thread pool's idle time),
so it runs only with ``LAZYTAMP_BENCH_SMOKE=1``."""

from __future__ import annotations

import json
import os

import pytest

pytestmark = [
    pytest.mark.skipif(
        os.environ.get("LAZYTAMP_BENCH_SMOKE") != "1",
        reason="slow (about 2 min): set LAZYTAMP_BENCH_SMOKE=1 to run bench/load.py --quick",
    ),
    pytest.mark.timeout(600),
]


def test_quick_load_bench_reports_every_figure(tmp_path):
    from bench import load

    out = tmp_path / "load.json"
    assert load.main(["--quick", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    lat = figures["latency"]
    for scenario in (figures["idle_server"], lat["without_subscribers"], lat["with_subscribers"]):
        for name in ("health_alone", "runs", "health", "health_probe_during_runs_load"):
            m = scenario[name]
            assert m["n"] > 0 and 0 < m["p50_ms"] <= m["p99_ms"] <= m["max_ms"], (name, m)
        assert scenario["runs"]["errors"] == {} and scenario["health"]["errors"] == {}
    subs = lat["with_subscribers"]["subscribers"]
    assert subs["streams"] >= figures["settings"]["subscribers"] and subs["events"] > 0
    assert lat["with_subscribers"]["running_runs"] >= 1
    cycles = figures["descriptors"]
    assert len(cycles["after_each_cycle"]) == figures["settings"]["cycles"]
    assert set(cycles["replies"]) == {"200"}
    for name in ("bottleneck_no_feedback", "clutter"):
        run = figures["storage"][name]
        assert len(run["runs"]) == 1 and run["runs"][0]["events"] > 0
        assert 0 < run["run_bytes"] <= run["file_bytes"]
    assert figures["clutter_batch_runs"]["runs"] > 0
    assert set(figures["targets"]) == {
        "health_p99_ms_with_subscribers",
        "runs_p99_ms_200_clients",
        "descriptors_flat",
        "mb_per_run",
    }
    assert all(isinstance(t["met"], bool) for t in figures["targets"].values())
