"""``lazytamp db stats`` and ``lazytamp db prune`` through the CLI entry point, and every
command that opens a store refusing a file that is no store of this version (exit 2, the
file named, no traceback, the file left as it was)."""

from __future__ import annotations

import hashlib
import json
import sqlite3
import time
from pathlib import Path

import pytest

from lazytamp.db import Database, queries
from lazytamp.server.cli import main
from lazytamp.server.lock import SchedulerLock
from tests.db.test_bad_files import KINDS, bad_files

DOC = {"domain": "d", "name": "p", "scene": {"n": 1}, "init": [], "goal": []}


def _store(path: Path, events_per_run: list[int], statuses: list[str]) -> list[int]:
    """A store with one run per entry (its events, a node and a Φ row each, its status)."""
    db = Database(path)
    with db.write() as conn:
        problem = queries.insert_problem(conn, DOC)
        _, runs = queries.create_batch(conn, [(problem, "{}", i) for i in range(len(statuses))], 9)
        for run, n, status in zip(runs, events_per_run, statuses, strict=True):
            queries.claim_next_run(conn)
            events = [{"kind": "tick", "t": float(i), "pad": "x" * 200} for i in range(n)]
            events.append(
                {
                    "kind": "node_expanded",
                    "t": 0.0,
                    "node_id": 0,
                    "parent_id": None,
                    "action": None,
                    "depth": 0,
                    "priority": 1.0,
                    "children": 0,
                }
            )
            queries.insert_events(conn, run, 0, events)
            queries.upsert_phi_run(conn, run, [("k", 2, 1)])
            queries.merge_phi_scene(conn, "scene", [("k", 2, 1)])
            if status != "running":
                queries.finish_run(conn, run, status=status, message=status)
        # the last run is queued again by hand: prune must leave queued runs alone too
        conn.execute("UPDATE runs SET status = 'queued' WHERE id = ?", (runs[-1],))
    db.close()
    return runs


def _count(path: Path, sql: str) -> int:
    conn = sqlite3.connect(path)
    try:
        return int(conn.execute(sql).fetchone()[0])
    finally:
        conn.close()


def test_stats_names_sizes_rows_and_the_biggest_runs(tmp_path, capsys):
    path = tmp_path / "s.db"
    runs = _store(path, [10, 300, 40, 5], ["solved", "failed", "solved", "queued"])
    before = _digest(path)
    assert main(["db", "stats", "--db", str(path), "--json", "--top", "2"]) == 0
    assert _digest(path) == before and not Path(f"{path}-wal").exists()  # it only read
    stats = json.loads(capsys.readouterr().out)
    assert stats["rows"]["events"] == 10 + 300 + 40 + 5 + 4 and stats["rows"]["runs"] == 4
    assert stats["pages"] > 0 and stats["page_size"] > 0 and stats["file_bytes"] > 0
    assert [r["run"] for r in stats["top_runs_by_events"]] == [runs[1], runs[2]]
    assert stats["top_runs_by_bytes"][0]["bytes"] > 300 * 200
    assert stats["phi"] == {"run_rows": 4, "scene_rows": 1, "scenes": 1, "sample_rows": 0}
    assert stats["runs_by_status"] == {"failed": 1, "queued": 1, "solved": 2}
    assert main(["db", "stats", "--db", str(path)]) == 0
    text = capsys.readouterr().out
    assert str(path) in text and f"run {runs[1]:>8}" in text and "events 359" in text
    server = Database(path)  # a server has the store open: its -wal holds the latest rows
    try:
        with server.write() as conn:
            conn.execute("DELETE FROM events WHERE run_id = ?", (runs[1],))
        assert main(["db", "stats", "--db", str(path), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["rows"]["events"] == 10 + 40 + 5 + 3
    finally:
        server.close()


def test_prune_keep_last_removes_older_finished_runs_and_gives_bytes_back(tmp_path, capsys):
    path = tmp_path / "p.db"
    runs = _store(
        path, [3000, 3000, 3000, 10, 10], ["solved", "failed", "cancelled", "running", "queued"]
    )
    size = path.stat().st_size
    assert main(["db", "prune", "--db", str(path), "--keep-last", "1", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "would remove 2 finished run(s)" in out and path.stat().st_size == size
    assert _count(path, "SELECT count(*) FROM runs") == 5
    assert main(["db", "prune", "--db", str(path), "--keep-last", "1"]) == 0
    out = capsys.readouterr().out
    assert "removed 2 finished run(s) (1 failed, 1 solved), 6,002 events, 2 tree nodes" in out
    assert "reclaimed" in out
    left = {r[0] for r in sqlite3.connect(path).execute("SELECT id FROM runs")}
    assert left == {runs[2], runs[3], runs[4]}  # the newest finished, the running, the queued
    assert _count(path, "SELECT count(*) FROM events") == 3001 + 11 + 11
    assert _count(path, "SELECT count(*) FROM phi_run") == 3
    assert _count(path, "SELECT attempts FROM phi_scene") == 10  # the scene's Φ is kept whole
    assert path.stat().st_size < size / 2  # VACUUM gave the pages back


def test_prune_before_a_date(tmp_path, capsys):
    path = tmp_path / "d.db"
    runs = _store(path, [5, 5, 5], ["solved", "solved", "queued"])
    conn = sqlite3.connect(path)
    conn.execute("UPDATE runs SET finished = ? WHERE id = ?", (time.time() - 10 * 86400, runs[0]))
    conn.commit()
    conn.close()
    day = time.strftime("%Y-%m-%d", time.localtime(time.time() - 5 * 86400))
    assert main(["db", "prune", "--db", str(path), "--before", day]) == 0
    assert "removed 1 finished run(s) (1 solved)" in capsys.readouterr().out
    assert {r[0] for r in sqlite3.connect(path).execute("SELECT id FROM runs")} == {
        runs[1],
        runs[2],
    }
    assert main(["db", "prune", "--db", str(path), "--before", "next tuesday"]) == 2
    assert "--before: 'next tuesday' is not an ISO date" in capsys.readouterr().err
    assert main(["db", "prune", "--db", str(path), "--keep-last", "-1"]) == 2


def test_prune_is_refused_while_a_server_holds_the_store(tmp_path, capsys):
    path = tmp_path / "busy.db"
    _store(path, [5, 5], ["solved", "solved"])
    lock = SchedulerLock(path)
    lock.acquire()
    try:
        assert main(["db", "prune", "--db", str(path), "--keep-last", "0"]) == 2
    finally:
        lock.release()
    assert "already served by another lazytamp server" in capsys.readouterr().err
    assert _count(path, "SELECT count(*) FROM runs") == 2


def _digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


COMMANDS = {
    "serve": lambda p, out: ["serve", "--db", str(p), "--headless"],
    "db stats": lambda p, out: ["db", "stats", "--db", str(p)],
    "db prune": lambda p, out: ["db", "prune", "--db", str(p), "--keep-last", "0"],
    "policy dataset": lambda p, out: ["policy", "dataset", "--from-db", str(p), "--out", out],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_that_opens_a_store_refuses_a_bad_file(
    tmp_path, capsys, monkeypatch, command
):
    monkeypatch.setattr("uvicorn.run", lambda *a, **k: pytest.fail("serve started"))
    files = bad_files(tmp_path)
    for kind in KINDS:
        path, says = files[kind]
        if command == "policy dataset" and kind == "folder":
            continue  # policy dataset refuses a folder as no such file, before opening it
        before = _digest(path)
        argv = COMMANDS[command](path, str(tmp_path / f"out-{kind}"))
        assert main(argv) == 2, (command, kind)
        err = capsys.readouterr().err
        assert f"database {path}" in err and says in err, (command, kind, err)
        assert "Traceback" not in err
        assert _digest(path) == before
        assert not Path(f"{path}-wal").exists() and not Path(f"{path}.lock").exists()
