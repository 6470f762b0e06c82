"""The scheduler hands a worker a typed RunSpec: the SolverConfig rebuilt once from the stored
JSON, and the scene's Φ for a warm start; an unreadable stored configuration fails its run.

No worker process: ``_assign`` is called with a stand-in for one."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest

from lazytamp.db import Database, queries
from lazytamp.server.config import ServerConfig
from lazytamp.server.models import SolverConfig
from lazytamp.server.scheduler import Scheduler, WorkerProc
from lazytamp.server.sse import EventHub
from lazytamp.server.worker import RunSpec


class _Pipe:
    def __init__(self) -> None:
        self.sent: list[tuple[Any, ...]] = []

    def send(self, message: tuple[Any, ...]) -> None:
        self.sent.append(message)


@pytest.fixture
def setup(tmp_path):
    db = Database(tmp_path / "s.db")
    config = ServerConfig(db_path=tmp_path / "s.db", workers=1, token=None, start_method="spawn")
    scheduler = Scheduler(db, EventHub(), config)
    pipe = _Pipe()
    proc = WorkerProc(process=SimpleNamespace(pid=4242), conn=pipe)
    yield db, scheduler, proc, pipe
    db.close()


def _queue(db: Database, *configs: str) -> tuple[str, list[int]]:
    doc = {"domain": "d", "name": "p", "scene": {"n": 1}, "init": [], "goal": []}
    with db.write() as conn:
        pid = queries.insert_problem(conn, doc)
        _, ids = queries.create_batch(conn, [(pid, c, 7) for c in configs], 3.0)
        scene = queries.get_problem(conn, pid)["scene_key"]
        queries.merge_phi_scene(conn, scene, [("k", 4, 1)])
    return scene, ids


def test_the_worker_gets_the_model_and_the_scenes_phi_for_a_warm_start(setup):
    db, scheduler, proc, pipe = setup
    stored = SolverConfig.model_validate({"warm_start": True, "n_max": 2}).model_dump_json()
    _, ids = _queue(db, stored, "{}")
    assert scheduler._assign(proc)
    ((kind, spec),) = pipe.sent
    assert kind == "run" and isinstance(spec, RunSpec) and spec.id == ids[0]
    assert isinstance(spec.config, SolverConfig) and spec.config.lazy_config().n_max == 2
    assert spec.phi_base == [("k", 4, 1)] and spec.seed == 7 and spec.time_limit == 3.0
    assert proc.run_id == ids[0]
    proc.run_id = None
    assert scheduler._assign(proc)
    assert pipe.sent[1][1].phi_base == []  # no warm start: Φ starts empty
    assert not scheduler._assign(proc)  # the queue is empty


def test_an_unreadable_stored_config_fails_its_run_only(setup):
    db, scheduler, proc, pipe = setup
    _, ids = _queue(db, '{"search": "dfs"}', "{}")
    assert scheduler._assign(proc) and not pipe.sent and proc.run_id is None
    run = queries.get_run(db.read(), ids[0])
    assert run["status"] == "failed" and "stored solver configuration is invalid" in run["message"]
    assert scheduler._assign(proc) and pipe.sent[0][1].id == ids[1]


def test_status_answers_while_a_dispatch_holds_the_lock(setup):
    """``/health`` asks ``status`` on the event loop: it must not wait for a dispatch."""
    import threading
    import time

    _, scheduler, proc, _ = setup
    proc.ready = True
    scheduler._procs.append(proc)
    held, release = threading.Event(), threading.Event()

    def dispatch() -> None:
        with scheduler._lock:
            held.set()
            release.wait(10)

    t = threading.Thread(target=dispatch)
    t.start()
    try:
        assert held.wait(5)
        t0 = time.monotonic()
        status = scheduler.status()  # would block here for 10 s if it took the lock
        assert time.monotonic() - t0 < 1.0
        assert status["processes"] == [{"pid": 4242, "run": None, "ready": True}]
        assert status["ready"] == 1 and status["busy"] == 0
    finally:
        release.set()
        t.join()
