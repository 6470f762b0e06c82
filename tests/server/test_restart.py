"""Crash safety: kill -9 of the server while runs are running, restart on the same file."""

from __future__ import annotations

import os
import signal
import sqlite3
import time

import httpx
import pytest

from tests.server.conftest import free_port, server_process, wait_runs
from tests.server.test_runs_live import generate, impossible_problem

pytestmark = pytest.mark.timeout(240)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (dead, not yet reaped) counts as dead
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("start_method", ["spawn", "forkserver"])
def test_kill_9_then_restart_requeues_interrupted_runs(tmp_path, start_method):
    db = tmp_path / "crash.db"
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    with (
        server_process(db, port, "--workers", "2", "--start-method", start_method) as proc,
        httpx.Client(base_url=url, timeout=30) as c,
    ):
        slow = impossible_problem(c)  # runs until its 2 s deadline: surely running at the kill
        fast = generate(c, 4, seed=7)
        runs = c.post(
            "/runs", json={"problems": [slow], "seeds": [0, 1], "time_limit": 2.0}
        ).json()["runs"]
        runs += c.post("/runs", json={"problems": fast, "time_limit": 20}).json()["runs"]
        deadline = time.monotonic() + 60
        while True:
            health = c.get("/health").json()["scheduler"]
            running = [p for p in health["processes"] if p["run"] is not None]
            if len(running) == 2:
                break
            assert time.monotonic() < deadline, health
            time.sleep(0.05)
        time.sleep(0.3)  # events are being written
        interrupted = {p["run"] for p in running}
        workers = [p["pid"] for p in health["processes"]]
        before = {
            r["id"]: r["status"] for r in c.get("/runs", params={"limit": 1000}).json()["runs"]
        }
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)

    # the workers die with the server (no orphans keep writing)
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers):
        assert time.monotonic() < deadline, [p for p in workers if _alive(p)]
        time.sleep(0.05)

    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert conn.execute("SELECT count(*) FROM problems").fetchone()[0] == 5
    stored = dict(conn.execute("SELECT id, status FROM runs").fetchall())
    conn.close()
    assert set(stored) == set(runs) == set(before)
    assert {stored[r] for r in interrupted} == {"running"}  # as the killed server left them

    with server_process(db, port, "--workers", "2"), httpx.Client(base_url=url, timeout=30) as c:
        done = {r["id"]: r for r in wait_runs(c, runs, timeout=120)}
        assert c.get("/problems").json()["total"] == 5
    for rid in interrupted:
        r = done[rid]
        assert r["interruptions"] == 1 and r["attempts"] == 2, r
        assert r["status"] in ("solved", "failed") and r["finished"] is not None, r
        assert r["message"] != "" and r["status"] != "interrupted"
    for rid in runs:
        if rid not in interrupted and done[rid]["status"] != "solved":
            assert done[rid]["result_status"] == "deadline", done[rid]
    assert all(done[r]["status"] == "solved" for r in runs[2:]), [done[r] for r in runs[2:]]
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    # the re-run's events start afresh at seq 0, without gaps
    for rid in interrupted:
        seqs = [
            s
            for (s,) in conn.execute("SELECT seq FROM events WHERE run_id = ? ORDER BY seq", (rid,))
        ]
        assert seqs == list(range(len(seqs)))
    conn.close()


def test_ctrl_c_requeues_running_runs_without_spending_their_requeue(tmp_path):
    db = tmp_path / "stop.db"
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    run = None
    for _ in range(3):  # stopped three times (budget 1): still queued, never "interrupted"
        with (
            server_process(db, port, "--workers", "1", "--max-requeues", "1") as proc,
            httpx.Client(base_url=url, timeout=30) as c,
        ):
            if run is None:
                slow = impossible_problem(c)
                run = c.post("/runs", json={"problem": slow, "time_limit": 3.0}).json()["runs"][0]
            deadline = time.monotonic() + 60
            while c.get(f"/runs/{run}").json()["status"] != "running":
                assert time.monotonic() < deadline
                time.sleep(0.05)
            proc.send_signal(signal.SIGINT)  # what Ctrl-C sends
            assert proc.wait(30) == 0
        conn = sqlite3.connect(db)
        row = conn.execute("SELECT status, interruptions, message FROM runs WHERE id = ?", (run,))
        status, interruptions, message = row.fetchone()
        conn.close()
        assert (status, interruptions) == ("queued", 0) and "queued again" in message
    with server_process(db, port, "--workers", "1") as proc:
        with httpx.Client(base_url=url, timeout=30) as c:
            final = wait_runs(c, [run], timeout=60)[0]
    assert final["status"] == "failed" and final["result_status"] == "deadline", final
    assert final["interruptions"] == 0 and final["attempts"] == 4
