"""The per-run event budget on the scheduler's ingest path (db/event_budget.py): a synthetic
high-volume run fed through ``Scheduler._ingest`` in worker-sized batches stays within its
budget, its tree and Φ equal those of the same run stored unbudgeted, its summaries count
exactly what was left out, what is published is what is stored, and the stored stream
replays as well-formed Server-Sent Events."""

from __future__ import annotations

import collections
import json
import sqlite3
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from fastapi.testclient import TestClient

from lazytamp.db import Database, queries
from lazytamp.db.event_budget import SUMMARY, row_bytes
from lazytamp.server.config import ServerConfig
from lazytamp.server.scheduler import Scheduler
from lazytamp.server.sse import EventHub
from tests.db.flood import flood_events, phi_of

pytestmark = pytest.mark.timeout(300)

BATCH = 500  # events per batch, as the worker's EventBatcher sends them


class RecordingHub(EventHub):
    """An event hub that keeps what was published per run, in order."""

    def __init__(self) -> None:
        super().__init__()
        self.published: list[tuple[int, str, str]] = []
        self.ended: list[str] = []

    def publish(self, run_id: int, events: list[tuple[int, str, str]]) -> None:
        self.published.extend(events)
        super().publish(run_id, events)

    def end(self, run_id: int, status: str) -> None:
        self.ended.append(status)
        super().end(run_id, status)


def ingest(path: Path, events: list[dict[str, Any]], **budget: Any) -> tuple[Database, Any]:
    """A store at ``path`` with one run whose events are ``events``, ingested and finished
    as the scheduler does it; returns the store and the scheduler's hub."""
    db = Database(path)
    doc = {"domain": "d", "name": "p", "scene": {"n": 1}, "init": [], "goal": []}
    with db.write() as conn:
        problem = queries.insert_problem(conn, doc)
        queries.create_batch(conn, [(problem, "{}", 0)], 60.0)
        claimed = queries.claim_next_run(conn)
    assert claimed is not None
    config = ServerConfig(db_path=path, workers=1, token=None, start_method="spawn", **budget)
    hub = RecordingHub()
    scheduler = Scheduler(db, hub, config)  # not started: no worker, no lock
    for i in range(0, len(events), BATCH):
        scheduler._ingest(claimed.id, events[i : i + BATCH])
    phi = phi_of(events)
    proc = SimpleNamespace(
        scene_key=claimed.scene_key, run_id=claimed.id, deadline=0.0, runs_done=0
    )
    out = {"status": "solved", "message": "solved", "phi": phi, "phi_delta": phi}
    scheduler._finish(proc, claimed.id, out)  # type: ignore[arg-type]  # a stand-in worker
    return db, hub


def _stored(db: Database) -> list[tuple[int, str, str]]:
    return queries.events_since(db.read(), 1, 0, 10**9)


def _table(db: Database, sql: str) -> list[tuple[Any, ...]]:
    return [tuple(r) for r in db.read().execute(sql)]


@pytest.fixture(scope="module")
def flood() -> list[dict[str, Any]]:
    return list(flood_events(4_500))  # about 122,000 events, 12 s of the run


@pytest.fixture(scope="module")
def stores(flood, tmp_path_factory) -> dict[str, tuple[Database, RecordingHub]]:
    folder = tmp_path_factory.mktemp("budget")
    out = {
        "all": ingest(folder / "all.db", flood, event_budget=0),
        "budget": ingest(
            folder / "budget.db", flood, event_budget=10_000, event_budget_bytes=4 << 20
        ),
    }
    yield out
    for db, _ in out.values():
        db.close()


def test_a_flood_stays_within_its_budget_unbudgeted_it_does_not(flood, stores):
    everything = _stored(stores["all"][0])
    assert len(everything) == len(flood) > 100_000
    kept = _stored(stores["budget"][0])
    assert len(kept) <= 10_000
    assert sum(row_bytes((k, 0.0, p)) for _, k, p in kept) <= 4 << 20
    assert len(kept) > 5_000  # the first half stored whole, then sampled refinements


def test_the_tree_and_phi_equal_the_unbudgeted_ones(stores):
    (full, _), (thin, _) = stores["all"], stores["budget"]
    nodes = "SELECT * FROM nodes ORDER BY run_id, node_id"
    assert _table(thin, nodes) == _table(full, nodes)
    assert len(_table(full, nodes)) > 80  # the nodes grown past the budget are there
    phi = "SELECT * FROM phi_run ORDER BY run_id, key"
    assert _table(thin, phi) == _table(full, phi) and _table(full, phi)
    scene = "SELECT * FROM phi_scene ORDER BY scene_key, key"
    assert _table(thin, scene) == _table(full, scene)


def test_summaries_count_exactly_what_was_not_stored(flood, stores):
    kept = _stored(stores["budget"][0])
    fed = collections.Counter(e["kind"] for e in flood)
    stored: collections.Counter[str] = collections.Counter()
    summarized: collections.Counter[str] = collections.Counter()
    per_key: collections.Counter[str] = collections.Counter()
    failures: collections.Counter[str] = collections.Counter()
    summaries = 0
    for _, kind, payload in kept:
        e = json.loads(payload)
        if kind == SUMMARY:
            summaries += 1
            summarized.update(e["kinds"])
            assert e["streams_omitted"] == 0 and e["count"] == sum(e["kinds"].values())
            for s in e["streams"]:
                per_key[s["cg_key"]] += s["evaluations"]
                failures[s["cg_key"]] += s["failures"]
        elif not e.get("coalesced") and not e.get("summarized"):
            stored[kind] += 1
            if kind == "stream_evaluated":
                per_key[e["cg_key"]] += 1
                failures[e["cg_key"]] += e["outputs"] is None
    assert summaries >= 5  # about one per second of the run past half the budget
    assert stored + summarized == fed
    assert summarized["stream_evaluated"] > 50_000
    fed_keys = collections.Counter(e["cg_key"] for e in flood if e["kind"] == "stream_evaluated")
    fed_failures = collections.Counter(
        e["cg_key"] for e in flood if e["kind"] == "stream_evaluated" and e["outputs"] is None
    )
    assert per_key == fed_keys and failures == fed_failures


def test_stored_refinements_are_whole_and_the_solution_is_readable(stores):
    db, _ = stores["budget"]
    conn = db.read()
    kept = _stored(db)
    kinds = [k for _, k, _ in kept]
    assert kinds[-1] in (SUMMARY, "solved") and SUMMARY in kinds
    i = kinds.index("solved")
    assert kinds[i - 1] == "skeleton_found"  # the solved skeleton, held back and stored
    solved_sid = json.loads(kept[i][2])["skeleton_id"]
    assert json.loads(kept[i - 1][2])["skeleton_id"] == solved_sid
    # every stored refinement is whole: its evaluations, then its outcome
    found = [json.loads(p)["skeleton_id"] for _, k, p in kept if k == "skeleton_found"]
    for sid in found[-5:]:
        record = queries.skeleton_record(conn, 1, sid)
        assert record is not None and record.outcome in ("failed", "refined")
        if record.outcome == "failed":
            assert record.evaluations == 12 and {f.cg_key for f in record.failures}
    refined = queries.tree_skeletons(conn, 1)[0]
    refined = [n for n in refined if n["status"] == "refined"]
    assert len(refined) == 1 and refined[0]["skeleton_id"] == solved_sid
    # a node whose latest skeleton was counted is told by its latest stored one
    for node in queries.tree_skeletons(conn, 1)[0]:
        record = queries.skeleton_record(conn, 1, int(node["skeleton_id"]))
        assert record is not None and record.node_id == node["node_id"]


def test_what_is_published_is_what_is_stored(stores):
    for db, hub in stores.values():
        assert hub.published == _stored(db)
        assert [seq for seq, _, _ in hub.published] == list(range(len(hub.published)))
        assert hub.ended == ["solved"]


def test_the_stored_stream_replays_as_well_formed_sse(stores, tmp_path):
    from fastapi import FastAPI

    from lazytamp.server import deps
    from lazytamp.server.errors import install_error_handlers
    from lazytamp.server.routes import events

    db, _ = stores["budget"]
    app = FastAPI()
    install_error_handlers(app)
    app.include_router(events.router)
    config = ServerConfig(db_path=db.path, workers=1, token=None)
    app.dependency_overrides[deps.get_db] = lambda: db
    app.dependency_overrides[deps.get_hub] = EventHub
    app.dependency_overrides[deps.get_config] = lambda: config
    with TestClient(app) as client:
        text = client.get("/runs/1/events").text
    frames = text.split("\n\n")
    assert frames[-1] == ""
    ids = []
    for frame in frames[:-2]:
        lines = frame.split("\n")
        assert lines[0].startswith("id: ") and lines[1].startswith("event: ")
        assert lines[2].startswith("data: ") and len(lines) == 3
        kind = json.loads(lines[2][6:])["kind"]
        assert lines[1] == f"event: {kind}"
        ids.append(int(lines[0][4:]))
    assert ids == list(range(len(_stored(db))))
    assert frames[-2].startswith("event: end\ndata: ") and '"status": "solved"' in frames[-2]


def test_the_byte_budget_bounds_the_file_the_events_take(tmp_path):
    """Events of 2 kB (each overflows its b-tree page): the bytes counted are the file's."""
    pad = "x" * 2000
    events = [
        {**e, "error": pad} if e["kind"] == "stream_evaluated" else e
        for e in flood_events(3_000, dt=1e-2)
    ]
    limit = 3_000_000
    db, _ = ingest(tmp_path / "big.db", events, event_budget=10**6, event_budget_bytes=limit)
    try:
        conn = db.read()
        try:
            (size,) = conn.execute(
                "SELECT sum(pgsize) FROM dbstat WHERE name = 'events'"
            ).fetchone()
        except sqlite3.OperationalError:
            pytest.skip("this SQLite has no dbstat table")
        stored = _stored(db)
        assert sum(row_bytes((k, 0.0, p)) for _, k, p in stored) <= limit
        assert 0.8 * limit <= size <= 1.05 * limit, size  # the budget reached, and kept
        assert stored[-1][1] == SUMMARY or stored[-1][1] == "solved"
    finally:
        db.close()
