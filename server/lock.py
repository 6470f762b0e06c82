"""One scheduler per database file, so that nothing queued is lost or run twice.

On start a scheduler marks the runs a killed server left ``running`` as interrupted and
queues them again.  A second server on the same file would do that to runs the first one
is running, and both would then run them.  So the scheduler holds an exclusive advisory
lock (``flock``) on ``<database>.lock`` for as long as it runs.  The kernel drops the lock
when the holding process dies, also on ``kill -9``, so a restart after a crash is never
refused; the file keeps the holder's pid for the error message.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

if sys.platform != "win32":  # flock is POSIX; on Windows the queue is not locked
    import fcntl


class DatabaseInUse(RuntimeError):
    """Another live process serves this database file."""


def lock_path(db_path: str | Path) -> Path:
    return Path(f"{db_path}.lock")


class SchedulerLock:
    """The exclusive lock of one database file's run queue."""

    def __init__(self, db_path: str | Path) -> None:
        self.db_path = Path(db_path)
        self.path = lock_path(db_path)
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock, or raise `DatabaseInUse` naming the file and the holder's pid."""
        if self._fd is not None or sys.platform == "win32":
            return
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise DatabaseInUse(
                f"database {self.db_path} is already served by another lazytamp server"
                f" (pid {holder}); stop it or pass another --db"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        os.ftruncate(fd, 0)
        os.close(fd)  # closing the descriptor drops the lock

    @property
    def held(self) -> bool:
        return self._fd is not None


def check_free(db_path: str | Path) -> None:
    """Raise `DatabaseInUse` if a live server holds ``db_path``'s lock (takes it and lets go)."""
    probe = SchedulerLock(db_path)
    probe.acquire()
    probe.release()
