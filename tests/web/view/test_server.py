"""The 3D view's server: viser on a free 127.0.0.1 port, reported by the REST API and the log;
a problem drawn per client; the live-view hook fed the run's stored events; ``--headless``
imports no viser."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import textwrap

import httpx
import pytest
from fastapi.testclient import TestClient

from lazytamp.db import queries
from lazytamp.domains.registry import load_document
from lazytamp.server.app import create_app
from lazytamp.server.config import ServerConfig
from lazytamp.web.view import server as view_server
from lazytamp.web.view.server import DatabaseSource, ViewServer, requested_view, view_url
from tests.web.view.conftest import EXAMPLE, FakeClient, RecordingLive

pytest.importorskip("viser")


@pytest.fixture
def view(example_store):
    v = ViewServer(DatabaseSource(example_store[0]), port=0)
    yield v
    v.stop()


def test_viser_listens_on_a_free_loopback_port(view):
    assert view.port > 0 and view.url == f"http://127.0.0.1:{view.port}/"
    r = httpx.get(view.url, timeout=10)
    assert r.status_code == 200 and "<html" in r.text.lower()


def test_a_client_asks_through_its_websocket_path():
    assert requested_view("/run/7") == ("run", 7)
    assert requested_view("/problem/3") == ("problem", 3)
    assert requested_view("/?run=12") == ("run", 12)
    assert requested_view("/?problem=4&x=1") == ("problem", 4)
    assert requested_view("/") is None and requested_view(None) is None
    assert requested_view("/run/x") is None
    assert (
        view_url("127.0.0.1", 9, "run", 7) == "http://127.0.0.1:9/?websocket=ws://127.0.0.1:9/run/7"
    )


def test_show_problem_draws_the_documents_bodies(view):
    checked, plugin = load_document(json.loads(EXAMPLE.read_text()))
    client = FakeClient(view.server)
    assert view.show_problem(client, checked, plugin)  # type: ignore[arg-type]  # a stand-in
    state = view._view_of(client)  # type: ignore[arg-type]  # a stand-in
    assert state.handles is not None
    assert set(state.handles.nodes) == {b.name for b in plugin.draw(checked).bodies}


def test_without_the_live_module_the_panel_says_so(view, example_store, monkeypatch):
    monkeypatch.setattr(view_server, "LIVE_MODULE", "lazytamp.web.view.no_such_module")
    client = FakeClient(view.server)
    _, _, run = example_store
    view.show(view._view_of(client), "run", run)  # type: ignore[arg-type]  # a stand-in
    state = view._view_of(client)  # type: ignore[arg-type]  # a stand-in
    assert state.live is None and "live view not available" in state.note_text()


def test_the_live_view_is_fed_the_runs_events_and_flushed(view, example_store, monkeypatch):
    db, _, run = example_store
    monkeypatch.setattr(view_server, "live_view_factory", lambda: RecordingLive)
    client = FakeClient(view.server)
    view.show(view._view_of(client), "run", run)  # type: ignore[arg-type]  # a stand-in
    state = view._view_of(client)  # type: ignore[arg-type]  # a stand-in
    live = state.live
    assert isinstance(live, RecordingLive) and live.drawing is state.drawing
    with db.write() as conn:
        queries.insert_events(conn, run, 1, [{"kind": "probe", "t": 0.0, "i": i} for i in range(5)])
    view.tick(state)
    assert [r["i"] for r in live.rows] == list(range(5))
    assert [r["seq"] for r in live.rows] == [1, 2, 3, 4, 5]
    with db.write() as conn:
        queries.insert_events(conn, run, 6, [{"kind": "probe", "t": 0.0, "i": 5}])
    view.tick(state)
    assert [r["i"] for r in live.rows] == list(range(6)) and live.flushes >= 2


def test_the_api_reports_the_port_and_the_log_says_where(tmp_path, caplog):
    config = ServerConfig(db_path=tmp_path / "app.db", workers=1, token=None)
    with caplog.at_level(logging.INFO, logger="lazytamp.view"), TestClient(create_app(config)) as c:
        port = c.get("/workbench/config").json()["viser_port"]
        assert isinstance(port, int) and port > 0
        assert c.get("/health").json()["viser_port"] == port
        assert httpx.get(f"http://127.0.0.1:{port}/", timeout=10).status_code == 200
    assert f"3D view: http://127.0.0.1:{port}/" in caplog.text


def test_headless_imports_no_viser(tmp_path):
    script = textwrap.dedent(
        f"""
        import sys
        from fastapi.testclient import TestClient
        from lazytamp.server.app import create_app
        from lazytamp.server.config import ServerConfig
        config = ServerConfig(db_path={str(tmp_path / "h.db")!r}, workers=1, headless=True)
        with TestClient(create_app(config)) as c:
            assert c.get("/workbench/config").json() == {{"headless": True, "viser_port": None}}
            assert c.get("/health").json()["viser_port"] is None
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("viser", "yourdfpy"))
        assert not loaded, loaded
        print("ok")
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
