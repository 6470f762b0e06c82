"""The view server woken by the event hub (web/view/server.py): a watched run's events are
drawn as soon as the hub announces them, while without an announcement the store is read only
on the slow catch-up poll; the listener goes when the view stops."""

from __future__ import annotations

import time
from typing import Any

import pytest

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.server.sse import EventHub
from lazytamp.web.view import server as view_server
from lazytamp.web.view.server import DatabaseSource, ViewServer
from tests.web.view.conftest import FakeClient, RecordingLive

pytest.importorskip("viser")


def _store(db: Database, run: int, seq: int, n: int) -> list[tuple[int, str, str]]:
    with db.write() as conn:
        return queries.insert_events(conn, run, seq, [{"kind": "probe", "t": 0.0}] * n)


def _until(check: Any, timeout: float) -> float | None:
    """Seconds until ``check()`` held, None when it did not within ``timeout``."""
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        if check():
            return time.monotonic() - start
        time.sleep(0.01)
    return None


def test_an_announced_run_is_drawn_at_once_and_the_rest_waits_for_the_poll(
    example_store, monkeypatch
):
    db, _, run = example_store
    monkeypatch.setattr(view_server, "live_view_factory", lambda: RecordingLive)
    monkeypatch.setattr(view_server, "POLL", 3600.0)  # no catch-up poll within this test
    hub = EventHub()
    view = ViewServer(DatabaseSource(db), port=0, hub=hub)
    try:
        state = view._view_of(FakeClient(view.server))  # type: ignore[arg-type]  # a stand-in
        view.show(state, "run", run)
        live = state.live
        assert isinstance(live, RecordingLive)
        time.sleep(0.3)  # the timer's first round (every tab) is over
        _store(db, run, 0, 3)  # stored, not announced: not read before the poll
        assert _until(lambda: live.rows, 1.0) is None
        hub.publish(run, _store(db, run, 3, 2))
        assert _until(lambda: len(live.rows) == 5, 10.0) is not None
        assert [r["seq"] for r in live.rows] == [0, 1, 2, 3, 4]
        hub.publish(run + 1, [(0, "probe", "{}")])  # another run's events: nothing to read
        hub.end(run, "solved")
        assert _until(lambda: len(live.rows) > 5, 0.5) is None
    finally:
        view.stop()
    assert hub._listeners == ()


def test_without_a_hub_the_store_is_polled_every_tick(example_store, monkeypatch):
    db, _, run = example_store
    monkeypatch.setattr(view_server, "live_view_factory", lambda: RecordingLive)
    view = ViewServer(DatabaseSource(db), port=0)
    try:
        state = view._view_of(FakeClient(view.server))  # type: ignore[arg-type]  # a stand-in
        view.show(state, "run", run)
        live = state.live
        assert isinstance(live, RecordingLive)
        _store(db, run, 0, 4)
        assert _until(lambda: len(live.rows) == 4, 10.0) is not None
    finally:
        view.stop()
