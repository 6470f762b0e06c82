"""One scheduler per database file (server/lock.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from lazytamp.db.connection import Database
from lazytamp.server.config import ServerConfig
from lazytamp.server.lock import DatabaseInUse, SchedulerLock, check_free, lock_path
from lazytamp.server.scheduler import Scheduler
from lazytamp.server.sse import EventHub
from tests.server.conftest import REPO, free_port, lazytamp, server_process


def test_second_lock_is_refused_with_the_holders_pid(tmp_path):
    db = tmp_path / "a.db"
    first = SchedulerLock(db)
    first.acquire()
    assert first.held and lock_path(db).read_text().strip() == str(os.getpid())
    with pytest.raises(DatabaseInUse, match=rf"a\.db is already served .*pid {os.getpid()}"):
        SchedulerLock(db).acquire()
    with pytest.raises(DatabaseInUse):
        check_free(db)
    first.release()
    assert not first.held
    check_free(db)  # free again
    again = SchedulerLock(db)
    again.acquire()
    again.release()


def test_a_killed_holder_leaves_the_lock_free(tmp_path):
    db = tmp_path / "k.db"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(
                f"""
                import sys, time
                from lazytamp.server.lock import SchedulerLock
                SchedulerLock({str(db)!r}).acquire()
                print("held", flush=True)
                time.sleep(60)
                """
            ),
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(DatabaseInUse, match=f"pid {holder.pid}"):
            check_free(db)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    check_free(db)


def test_two_schedulers_on_one_file(tmp_path):
    db = Database(tmp_path / "s.db")
    config = ServerConfig(db_path=tmp_path / "s.db", workers=1)
    first = Scheduler(db, EventHub(), config)
    first.start()
    try:
        with pytest.raises(DatabaseInUse):
            Scheduler(db, EventHub(), config).start()
    finally:
        first.stop()
    second = Scheduler(db, EventHub(), config)
    second.start()  # the first one's stop let go
    second.stop()
    db.close()


def test_serve_refuses_a_database_another_server_serves(tmp_path):
    db = tmp_path / "busy.db"
    with server_process(db, free_port()) as proc:
        out = lazytamp("serve", "--headless", "--db", str(db), "--port", str(free_port()))
        assert proc.poll() is None  # the first server is untouched
    assert out.returncode == 2, out.stderr
    assert f"already served by another lazytamp server (pid {proc.pid})" in out.stderr
    assert "Traceback" not in out.stderr
