"""Opening the workbench's SQLite file: WAL mode, foreign keys, migrations, transactions.

Every write goes through ``Database.write()`` (or ``transaction(conn)``): one
``BEGIN IMMEDIATE`` ... ``COMMIT`` block, rolled back on any exception, so a killed
process leaves the file consistent (SQLite's own journal does the rest).
"""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lazytamp.db.schema import migrate


def connect(path: str | Path, *, timeout: float = 30.0) -> sqlite3.Connection:
    """A connection in autocommit mode (explicit transactions only) with WAL and foreign keys on."""
    conn = sqlite3.connect(
        str(path), timeout=timeout, isolation_level=None, check_same_thread=False
    )
    conn.row_factory = sqlite3.Row
    conn.execute("PRAGMA journal_mode = WAL")
    conn.execute("PRAGMA foreign_keys = ON")
    conn.execute("PRAGMA synchronous = NORMAL")
    conn.execute(f"PRAGMA busy_timeout = {int(timeout * 1000)}")
    return conn


@contextmanager
def transaction(conn: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
    conn.execute("BEGIN IMMEDIATE")
    try:
        yield conn
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    conn.execute("COMMIT")


class Database:
    """The workbench's database file, shared by the threads of one process.

    Writes are serialised through one connection and a lock (no busy waiting between
    this process's threads); reads use one connection per thread, which WAL lets run
    concurrently with the writer.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._write_conn = connect(self.path)
        migrate(self._write_conn)
        self._write_lock = threading.RLock()
        self._depth = 0
        self._local = threading.local()
        self._all: list[sqlite3.Connection] = [self._write_conn]
        self._all_lock = threading.Lock()

    @contextmanager
    def write(self) -> Iterator[sqlite3.Connection]:
        """One transaction on the write connection (nested calls join the outer transaction)."""
        with self._write_lock:
            if self._depth:
                self._depth += 1
                try:
                    yield self._write_conn
                finally:
                    self._depth -= 1
                return
            self._depth = 1
            try:
                with transaction(self._write_conn) as conn:
                    yield conn
            finally:
                self._depth = 0

    def read(self) -> sqlite3.Connection:
        """This thread's read connection (autocommit: each statement sees the latest commit)."""
        conn = getattr(self._local, "conn", None)
        if conn is None:
            conn = connect(self.path)
            self._local.conn = conn
            with self._all_lock:
                self._all.append(conn)
        return conn

    @contextmanager
    def snapshot(self) -> Iterator[sqlite3.Connection]:
        """Several reads that must see one consistent state (a deferred read transaction)."""
        conn = self.read()
        conn.execute("BEGIN")
        try:
            yield conn
        finally:
            conn.execute("COMMIT")

    def integrity_check(self) -> str:
        return str(self.read().execute("PRAGMA integrity_check").fetchone()[0])

    def close(self) -> None:
        """Close every connection; waits for a write in progress in another thread (closing a
        connection while a statement runs on it would crash the interpreter)."""
        with self._write_lock, self._all_lock:
            for conn in self._all:
                try:
                    conn.close()
                except sqlite3.Error:
                    pass
            self._all.clear()
