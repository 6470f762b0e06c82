"""Opening the workbench's SQLite file: WAL mode, foreign keys, migrations, transactions.

Every write goes through ``Database.write()`` (or ``transaction(conn)``): one
``BEGIN IMMEDIATE`` ... ``COMMIT`` block, rolled back on any exception, so a killed
process leaves the file consistent (SQLite's own journal does the rest).

A file the process cannot write (a read-only file, or a folder where SQLite cannot create the
file's ``-wal`` and ``-shm`` companions) is refused when it is opened (``NotWritable``, naming
the file), not found out by the first write.
"""

from __future__ import annotations

import sqlite3
import tempfile
import threading
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lazytamp.db.schema import migrate


class NotWritable(RuntimeError):
    """The database file (or its folder) cannot be written by this process."""


def check_writable(path: str | Path) -> None:
    """Raise ``NotWritable`` naming ``path`` unless this process can write the database: the
    folder must take new files (the database, ``-wal``, ``-shm``), the file (when it exists)
    must open for writing, and SQLite must be able to write it (a rolled-back header write)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise NotWritable(f"database {path}: folder {folder} does not exist")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise NotWritable(
            f"database {path}: folder {folder} is not writable ({exc.strerror}); SQLite"
            " creates the file and its -wal and -shm files there"
        ) from None
    if path.exists():
        if not path.is_file():
            raise NotWritable(f"database {path} is not a file")
        try:
            with open(path, "r+b"):
                pass
        except OSError as exc:
            raise NotWritable(f"database {path} is read-only ({exc.strerror})") from None
    _probe_write(path)


def _probe_write(path: Path) -> None:
    """A header write SQLite rolls back: refused on a file SQLite opened read-only (a busy
    file is not refused: another process writing it is no fault of the file)."""
    conn = sqlite3.connect(str(path), timeout=5.0, isolation_level=None)
    try:
        conn.execute("BEGIN IMMEDIATE")
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        conn.execute(f"PRAGMA user_version = {version}")
        conn.execute("ROLLBACK")
    except sqlite3.Error as exc:
        if getattr(exc, "sqlite_errorname", "") not in ("SQLITE_BUSY", "SQLITE_LOCKED"):
            raise NotWritable(f"database {path}: {exc}") from None
    finally:
        conn.close()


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


class _ReadSlot:
    """A thread's read connection, held by that thread's ``threading.local`` only: when the
    thread ends, the slot goes and a finalizer closes the connection."""

    __slots__ = ("conn", "__weakref__")

    def __init__(self, conn: sqlite3.Connection) -> None:
        self.conn = conn


class Database:
    """The workbench's database file, shared by the threads of one process.

    Writes are serialised through one connection and a lock (no busy waiting between
    this process's threads); reads use one connection per thread, which WAL lets run
    concurrently with the writer.  A thread's read connection is closed when the thread
    ends, so the open connections (and descriptors: the file and its ``-wal``) are bounded
    by the live threads, however many threads a server's pools start and retire.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        check_writable(self.path)
        self._write_conn = connect(self.path)
        migrate(self._write_conn)
        self._write_lock = threading.RLock()
        self._depth = 0
        self._local = threading.local()
        self._readers: set[sqlite3.Connection] = set()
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
        """This thread's read connection (autocommit: each statement sees the latest commit);
        use it in this thread only.  Closed when the thread ends."""
        slot = getattr(self._local, "slot", None)
        if slot is None:
            conn = connect(self.path)
            slot = _ReadSlot(conn)
            with self._all_lock:
                self._readers.add(conn)
            weakref.finalize(slot, _close_reader, self._readers, self._all_lock, conn)
            self._local.slot = slot
        return slot.conn

    def open_readers(self) -> int:
        """Read connections open now (one per live thread that has read)."""
        with self._all_lock:
            return len(self._readers)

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
            for conn in [self._write_conn, *self._readers]:
                try:
                    conn.close()
                except sqlite3.Error:
                    pass
            self._readers.clear()


def _close_reader(
    readers: set[sqlite3.Connection], lock: threading.Lock, conn: sqlite3.Connection
) -> None:
    """Finalizer of a thread's read slot: close its connection (the thread has ended)."""
    with lock:
        readers.discard(conn)
    try:
        conn.close()
    except sqlite3.Error:
        pass
