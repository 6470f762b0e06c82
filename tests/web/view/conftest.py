"""Fixtures of the 3-D view's tests: a real viser server (bound to 127.0.0.1, a free port) and
a recorded Clutter run: a small problem LAZY solves after one failed refinement, its events as
the server stores them (``row_to_dict`` of each ``event_row``, through JSON) and its plan."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import viser

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.domains.solve import solve_document
from lazytamp.planner.events import Event, event_row, row_to_dict
from lazytamp.planner.structs import LazyConfig


@dataclass(frozen=True)
class Recorded:
    checked: Any
    rows: list[dict[str, Any]]
    solution: dict[str, Any]


@pytest.fixture(scope="package")
def server() -> Iterator[Any]:
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


@pytest.fixture(scope="package")
def clutter_run() -> Recorded:
    docs = PLUGIN.generate("clutter", "train", 8, 0)
    doc = sorted(docs, key=lambda d: (len(d.scene["blocks"]), len(d.goal)))[1]
    events: list[Event] = []
    result, solution = solve_document(
        doc.model_dump(mode="json"),
        LazyConfig(priority="astar", heuristic="hadd"),
        seed=1,
        time_limit=30,
        on_event=events.append,
    )
    assert result.solved and solution is not None
    rows = [json.loads(json.dumps(row_to_dict(event_row(e)))) for e in events]
    assert any(r["kind"] == "refinement_failed" for r in rows)
    return Recorded(PLUGIN.check(doc), rows, solution)


EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "pickplace2d.json"


@dataclass
class FakeClient:
    """A stand-in for one viser client that draws into the server's shared scene."""

    server: Any
    client_id: int = 99

    @property
    def scene(self) -> Any:
        return self.server.scene

    @property
    def gui(self) -> Any:
        return self.server.gui


class RecordingLive:
    """A live view that records the rows it is fed and counts its flushes."""

    def __init__(self, scene: Any, gui: Any, drawing: Any, plugin: Any, checked: Any) -> None:
        self.drawing = drawing
        self.rows: list[dict[str, Any]] = []
        self.flushes = 0

    def feed(self, rows: list[dict[str, Any]]) -> None:
        self.rows += rows

    def flush(self) -> None:
        self.flushes += 1

    def remove(self) -> None:
        pass


@pytest.fixture
def example_store(tmp_path: Path) -> Iterator[tuple[Database, int, int]]:
    """A store holding the pickplace2d example and one queued run of it: (db, problem, run)."""
    db = Database(tmp_path / "view.db")
    with db.write() as conn:
        pid = queries.insert_problem(conn, json.loads(EXAMPLE.read_text()))
        _, (run,) = queries.create_batch(conn, [(pid, "{}", 0)], 60.0)
    yield db, pid, run
    db.close()
