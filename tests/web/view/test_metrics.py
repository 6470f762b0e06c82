"""The 3D view's measurements (web/view/metrics.py): what a tick records, the view server's
snapshot with its threads' CPU time, and ``GET /view/metrics`` behind ``--view-metrics``."""

from __future__ import annotations

import threading
import time

import pytest
from fastapi.testclient import TestClient

from lazytamp.db import queries
from lazytamp.server.app import create_app
from lazytamp.server.config import ServerConfig
from lazytamp.web.view import server as view_server
from lazytamp.web.view.metrics import ViewMetrics, thread_cpu
from lazytamp.web.view.server import DatabaseSource, ViewServer
from tests.web.view.conftest import FakeClient, RecordingLive

pytest.importorskip("viser")


def test_a_flush_records_each_events_latency_to_its_end():
    m = ViewMetrics()
    m.record([{"t": 10.0}, {"t": 10.5}, {"kind": "no time"}], started=10.9, done=11.0)
    m.record([], started=11.0, done=11.01)
    assert (m.flushes, m.updates, m.events) == (2, 1, 3)
    assert m.latencies == pytest.approx([1.0, 0.5])
    assert m.tick_seconds == pytest.approx(0.1)


def test_samples_beyond_the_cap_are_counted_as_dropped():
    m = ViewMetrics(max_samples=3)
    m.record([{"t": 0.0}] * 2, 0.0, 1.0)
    m.record([{"t": 0.5}] * 2, 1.0, 2.0)
    m.record([{"t": 1.0}], 2.0, 3.0)
    assert m.latencies == [1.0, 1.0, 1.5] and m.dropped == 2 and m.events == 5


def test_a_snapshot_gives_the_samples_from_an_index():
    m = ViewMetrics()
    m.record([{"t": 0.0}, {"t": 1.0}, {"t": 2.0}], 2.0, 3.0)
    snap = m.snapshot(since=1)
    assert snap["samples"] == 3 and snap["latencies"] == [2.0, 1.0]
    assert m.snapshot(since=5)["latencies"] == []


def test_thread_cpu_reads_a_busy_threads_clock():
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            sum(range(1000))

    busy = threading.Thread(target=spin, name="busy-probe")
    idle = threading.Thread(target=stop.wait, name="idle-probe")
    busy.start()
    idle.start()
    try:
        time.sleep(0.3)
        first = thread_cpu([busy, idle])
        time.sleep(0.3)
        second = thread_cpu([busy, idle])
    finally:
        stop.set()
        busy.join()
        idle.join()
    assert second["busy-probe"] > first["busy-probe"] > 0.0
    assert second["idle-probe"] < 0.05
    assert thread_cpu([busy]) == {}  # an ended thread has no clock


def test_the_view_server_measures_its_ticks(example_store, monkeypatch):
    db, _, run = example_store
    monkeypatch.setattr(view_server, "live_view_factory", lambda: RecordingLive)
    view = ViewServer(DatabaseSource(db), port=0, metrics=ViewMetrics())
    try:
        client = FakeClient(view.server)
        state = view._view_of(client)  # type: ignore[arg-type]  # a stand-in client
        view.show(state, "run", run)
        assert view.metrics_snapshot()["watching"] == [run]  # type: ignore[index]  # measured
        t = time.time() - 0.2
        with view._lock:  # the timer thread must not take the events first
            with db.write() as conn:
                queries.insert_events(conn, run, 0, [{"kind": "probe", "t": t} for _ in range(4)])
            assert view.tick(state) == 4
        snap = view.metrics_snapshot()
        assert snap is not None and snap["events"] >= 4 and snap["updates"] >= 1
        assert len(snap["latencies"]) == 4 and all(x >= 0.2 for x in snap["latencies"])
        assert "view-timer" in snap["thread_cpu"]
    finally:
        view.stop()


def test_without_metrics_nothing_is_measured(example_store):
    view = ViewServer(DatabaseSource(example_store[0]), port=0)
    try:
        assert view.metrics is None and view.metrics_snapshot() is None
    finally:
        view.stop()


@pytest.mark.parametrize("on", [False, True])
def test_the_endpoint_answers_only_with_view_metrics(tmp_path, on):
    config = ServerConfig(db_path=tmp_path / "app.db", workers=1, token=None, view_metrics=on)
    with TestClient(create_app(config)) as c:
        r = c.get("/view/metrics", params={"since": 0})
        if not on:
            assert r.status_code == 404 and "--view-metrics" in r.json()["detail"]
            return
        assert r.status_code == 200
        body = r.json()
        assert body["flushes"] >= 0 and body["latencies"] == [] and body["watching"] == []
        assert c.get("/view/metrics", params={"since": -1}).status_code in (400, 422)


def test_serve_takes_the_flag():
    import argparse

    from lazytamp.server.commands import serve

    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    assert parser.parse_args(["--view-metrics"]).view_metrics is True
    assert parser.parse_args([]).view_metrics is False
