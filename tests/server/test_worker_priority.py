"""A worker process plans at ``ServerConfig.worker_niceness`` below the server's CPU priority,
so that the API and the event streams answer while every core plans."""

from __future__ import annotations

import os

import pytest

from lazytamp.server.config import ServerConfig
from lazytamp.server.scheduler import ProcessLauncher, Scheduler


def _ready_priority(settings: dict) -> int:
    """The CPU priority (nice value) of a real worker process once it says it is ready."""
    process, conn = ProcessLauncher("spawn").spawn(settings)
    try:
        assert conn.poll(120), "the worker never said it was ready"
        kind, pid = conn.recv()
        assert kind == "ready" and pid == process.pid
        return os.getpriority(os.PRIO_PROCESS, process.pid)
    finally:
        conn.close()
        process.kill()
        process.join(10)


def test_a_worker_plans_below_the_servers_priority():
    own = os.getpriority(os.PRIO_PROCESS, 0)
    assert _ready_priority({"niceness": 5}) == min(19, own + 5)
    assert _ready_priority({"niceness": 0}) == own


def test_the_scheduler_hands_its_workers_the_configured_niceness(tmp_path):
    from lazytamp.db import Database
    from lazytamp.server.sse import EventHub

    db = Database(tmp_path / "s.db")
    try:
        config = ServerConfig(db_path=tmp_path / "s.db", workers=1, token=None, worker_niceness=7)
        assert Scheduler(db, EventHub(), config)._settings["niceness"] == 7
        assert ServerConfig(db_path=tmp_path / "t.db").worker_niceness == 10
    finally:
        db.close()


@pytest.mark.parametrize("bad", [-1, 20])
def test_a_niceness_outside_0_to_19_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="worker_niceness must be in 0..19"):
        ServerConfig(worker_niceness=bad)
