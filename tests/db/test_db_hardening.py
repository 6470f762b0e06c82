"""The store under a long-lived server: read connections closed with their threads, ids never
reused after a DELETE (AUTOINCREMENT, migrated from version 2 keeping every row), and a file
the process cannot write refused when it is opened, naming the file."""

from __future__ import annotations

import contextlib
import gc
import os
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import lazytamp.db.schema as schema
from lazytamp.db import SCHEMA_VERSION, Database, connect, connection, migrate, queries
from tests.db.unprivileged import shared_folder, unprivileged


def _open_fds(path: Path) -> int:
    """Descriptors of this process on the database file and its -wal / -shm."""
    target = str(path.resolve())
    count = 0
    for fd in os.listdir("/proc/self/fd"):
        with contextlib.suppress(OSError):
            if os.readlink(f"/proc/self/fd/{fd}").startswith(target):
                count += 1
    return count


def _doc(name: str = "p") -> dict:
    return {"domain": "d", "name": name, "scene": {"n": 1}, "init": [], "goal": []}


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_read_connections_close_when_their_threads_end(tmp_path):
    db = Database(tmp_path / "x.db")
    with db.write() as conn:
        pid = queries.insert_problem(conn, _doc())
    assert queries.get_problem(db.read(), pid) is not None
    before = _open_fds(db.path)

    def reader() -> None:
        assert queries.get_problem(db.read(), pid) is not None

    def wave() -> int:
        """30 threads that read and end, as in a server's thread pools; the fds after."""
        threads = [threading.Thread(target=reader) for _ in range(30)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        deadline = time.monotonic() + 5  # a joined thread's locals go an instant after
        while db.open_readers() > 1 and time.monotonic() < deadline:
            gc.collect()
            time.sleep(0.02)
        return _open_fds(db.path)

    # SQLite keeps the descriptor of a closed connection for reuse while another connection
    # locks the file (in WAL mode: always), so up to one wave's worth stay open: never more.
    for _ in range(8):
        assert wave() <= before + 30
        assert db.open_readers() == 1  # the main thread's; every ended thread's is closed
    db.close()
    assert _open_fds(db.path) == 0


def test_ids_are_never_reused_after_delete(tmp_path):
    db = Database(tmp_path / "x.db")
    with db.write() as conn:
        first = queries.insert_problem(conn, _doc())
        batch, runs = queries.create_batch(conn, [(first, "{}", 0), (first, "{}", 1)], 5.0)
        queries.delete_problem(conn, first)  # its runs go by cascade
        conn.execute("DELETE FROM batches WHERE id = ?", (batch,))
        second = queries.insert_problem(conn, _doc())
        batch2, runs2 = queries.create_batch(conn, [(second, "{}", 0)], 5.0)
    assert second > first and batch2 > batch and min(runs2) > max(runs)
    db.close()


def _version_2_file(path: Path) -> None:
    """A file of the schema before AUTOINCREMENT, with rows in every table with an id."""
    conn = connect(path)
    conn.execute("BEGIN")
    for script in schema.MIGRATIONS[:2]:
        for statement in schema._split(script):
            conn.execute(statement)
    conn.execute("PRAGMA user_version = 2")
    conn.execute("COMMIT")
    for i in (1, 2, 3):
        queries.insert_problem(conn, _doc(f"p{i}"))
    queries.create_batch(conn, [(1, "{}", 0), (2, "{}", 1), (3, "{}", 2)], 5.0)
    queries.insert_events(conn, 1, 0, [{"kind": "tick", "t": 1.0}])
    conn.execute(
        "INSERT INTO models (name, kind, path, metadata, created) VALUES ('m', 'k', 'f', '{}', 0)"
    )
    conn.execute("UPDATE runs SET worker_pid = 42 WHERE id = 2")
    queries.delete_problem(conn, 3)  # id 3 (and its run 3) were given: never again
    conn.close()


def test_version_2_file_migrates_to_ids_never_reused_keeping_its_rows(tmp_path):
    path = tmp_path / "old.db"
    _version_2_file(path)
    db = Database(path)
    conn = db.read()
    assert schema.user_version(conn) == SCHEMA_VERSION >= 3
    assert [r[0] for r in conn.execute("SELECT id FROM problems ORDER BY id")] == [1, 2]
    runs = conn.execute("SELECT id, problem_id, batch_id, worker_pid FROM runs ORDER BY id")
    assert [tuple(r) for r in runs] == [(1, 1, 1, None), (2, 2, 1, 42)]
    assert [(s, k) for s, k, _ in queries.events_since(conn, 1)] == [(0, "tick")]
    assert conn.execute("SELECT count(*) FROM models").fetchone()[0] == 1
    assert conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    assert conn.execute("PRAGMA foreign_key_check").fetchall() == []
    sql = conn.execute("SELECT sql FROM sqlite_master WHERE name = 'runs'").fetchone()[0]
    assert "AUTOINCREMENT" in sql
    names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'index'")}
    assert {"problems_family", "runs_status", "runs_batch", "runs_problem"} <= names
    with db.write() as w:
        queries.delete_problem(w, 2)  # cascades still work on the rebuilt tables
        assert w.execute("SELECT count(*) FROM runs WHERE problem_id = 2").fetchone()[0] == 0
        new = queries.insert_problem(w, _doc("new"))
        _, (run,) = queries.create_batch(w, [(new, "{}", 0)], 5.0)
    # Problem 2 and run 2 were deleted: their ids are not given again.  (Ids deleted before
    # the migration, as problem 3, left no trace in the old schema to keep them from reuse.)
    assert new == 3 and run == 3
    assert db.integrity_check() == "ok"
    db.close()
    reopened = connect(path)
    assert migrate(reopened) == SCHEMA_VERSION
    reopened.close()


# ------------------------------------------------------------------ files that cannot be written


@pytest.fixture
def shared_dir() -> Iterator[Path]:
    with shared_folder() as folder:
        yield folder


def _stored_file(folder: Path) -> Path:
    path = folder / "x.db"
    Database(path).close()
    return path


def test_read_only_file_is_refused_naming_it(shared_dir):
    path = _stored_file(shared_dir)
    shared_dir.chmod(0o777)
    path.chmod(0o444)
    with (
        unprivileged(),
        pytest.raises(connection.NotWritable, match=re.escape(f"{path} is read-only")),
    ):
        Database(path)


def test_read_only_folder_is_refused_naming_it(shared_dir):
    path = _stored_file(shared_dir)
    path.chmod(0o666)
    shared_dir.chmod(0o555)
    try:
        with (
            unprivileged(),
            pytest.raises(connection.NotWritable, match=re.escape(f"folder {shared_dir}")),
        ):
            connection.check_writable(path)
    finally:
        shared_dir.chmod(0o755)


def test_writable_file_passes(tmp_path):
    connection.check_writable(tmp_path / "new.db")
    connection.check_writable(_stored_file(tmp_path))
