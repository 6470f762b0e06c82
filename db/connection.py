"""Opening the workbench's SQLite file: WAL mode, foreign keys, migrations, transactions.

Every write goes through ``Database.write()`` (or ``transaction(conn)``): one
``BEGIN IMMEDIATE`` ... ``COMMIT`` block, rolled back on any exception, so a killed
process leaves the file consistent (SQLite's own journal does the rest).

A file the process cannot write (a read-only file, or a folder where SQLite cannot create the
file's ``-wal`` and ``-shm`` companions) is refused when it is opened (``NotWritable``, naming
the file), not found out by the first write.  So is a file that is no store of this version
(``BadDatabase``, naming the file): not an SQLite file (garbage, truncated, a folder), an
SQLite file of another program (tables but no schema version), or a schema newer than this
version's.  That check reads the file only (its header, then a read-only connection), before
anything writes it: a refused file is left byte for byte as it was, and no ``-wal`` is made.
"""

from __future__ import annotations

import sqlite3
import tempfile
import threading
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lazytamp.db.queries import RunJSONCache
from lazytamp.db.schema import SCHEMA_VERSION, migrate, user_version


class StoreRefused(RuntimeError):
    """A file that cannot be opened as the workbench's store; the message names the file."""


class NotWritable(StoreRefused):
    """The database file (or its folder) cannot be written by this process."""


class BadDatabase(StoreRefused):
    """The file is no store of this version: not SQLite, another program's, or a newer schema."""


SQLITE_MAGIC = b"SQLite format 3\x00"  # the first 16 bytes of every SQLite 3 file
_HEADER = 100  # bytes of an SQLite file's header; the schema version is at 60..63 (big-endian)


def check_database(path: str | Path) -> None:
    """Raise ``BadDatabase`` naming ``path`` unless it is absent, empty (a new store) or an
    SQLite store whose schema this version can open.  Reads only: the header first (a newer
    schema is refused on it, before SQLite opens the file), then a read-only connection (the
    version as SQLite sees it, a ``-wal`` included, and whether the file holds another
    program's tables)."""
    path = Path(path)
    if not path.exists():
        return
    if not path.is_file():
        kind = "a folder" if path.is_dir() else "not a regular file"
        raise BadDatabase(f"database {path} is {kind}, not an SQLite database file")
    try:
        with open(path, "rb") as f:
            head = f.read(_HEADER)
    except OSError as exc:
        raise BadDatabase(f"database {path} cannot be read ({exc.strerror})") from None
    if not head:
        return
    if not head.startswith(SQLITE_MAGIC):
        raise BadDatabase(f"database {path} is not an SQLite database (no SQLite header)")
    if len(head) < _HEADER:
        raise BadDatabase(
            f"database {path} is not an SQLite database (truncated: {len(head)} bytes)"
        )
    _refuse_newer(path, int.from_bytes(head[60:64], "big", signed=True))
    _refuse_truncated(path, head)
    try:
        conn = connect_readonly(path, timeout=5.0, immutable=None)
        try:
            version = user_version(conn)
            tables = [
                str(r[0])
                for r in conn.execute(
                    "SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name"
                )
            ]
        finally:
            conn.close()
    except sqlite3.Error as exc:
        raise BadDatabase(f"database {path} is not a usable SQLite database ({exc})") from None
    _refuse_newer(path, version)
    if version <= 0 and tables:
        shown = ", ".join(tables[:5]) + (", ..." if len(tables) > 5 else "")
        raise BadDatabase(
            f"database {path} is an SQLite database of another program (tables {shown};"
            " no lazytamp schema version): pass another --db"
        )


def _refuse_truncated(path: Path, head: bytes) -> None:
    """A file shorter than the pages its header counts was cut off (the count is valid when
    its "version-valid-for" number equals the file's change counter)."""
    page_size = int.from_bytes(head[16:18], "big")
    page_size = 65536 if page_size == 1 else page_size
    pages = int.from_bytes(head[28:32], "big")
    if head[92:96] != head[24:28] or not pages:
        return
    size = path.stat().st_size
    if size < pages * page_size:
        raise BadDatabase(
            f"database {path} is not an SQLite database (truncated: {size:,} bytes of the"
            f" {pages * page_size:,} its header counts)"
        )


def _refuse_newer(path: Path, version: int) -> None:
    if version > SCHEMA_VERSION:
        raise BadDatabase(
            f"database {path} has schema version {version}, newer than this lazytamp's"
            f" ({SCHEMA_VERSION}): open it with a newer lazytamp, or pass another --db"
        )
    if version < 0:
        raise BadDatabase(f"database {path} has schema version {version}: not a lazytamp store")


def connect_readonly(
    path: str | Path, *, timeout: float = 30.0, immutable: bool | None = False
) -> sqlite3.Connection:
    """A read-only connection (SQLite's ``mode=ro``): it changes nothing in the file, not even
    its journal mode; rows as ``sqlite3.Row``.  ``immutable``: the file is known not to change
    while it is open (no locks; SQLite makes no ``-wal`` / ``-shm`` beside a WAL-mode file);
    None: immutable when the file has no ``-wal`` -- then no connection has it open in WAL
    mode, lazytamp's only mode (for a short look, not for a long read beside a server that
    may start meanwhile)."""
    path = Path(path)
    if immutable is None:
        immutable = not Path(f"{path}-wal").exists()
    uri = f"{path.resolve().as_uri()}?mode=ro" + ("&immutable=1" if immutable else "")
    conn = sqlite3.connect(uri, uri=True, timeout=timeout, isolation_level=None)
    conn.row_factory = sqlite3.Row
    return conn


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
        check_database(self.path)
        check_writable(self.path)
        self._write_conn = connect(self.path)
        migrate(self._write_conn)
        self._write_lock = threading.RLock()
        self._depth = 0
        self._local = threading.local()
        self._readers: set[sqlite3.Connection] = set()
        self._all_lock = threading.Lock()
        # finished runs' JSON for the listing (queries.list_runs_json), shared by the threads
        self.run_json = RunJSONCache()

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
