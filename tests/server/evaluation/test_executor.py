"""The local executor: one process per run, W at a time; overdue runs killed, dead ones
recorded."""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from pathlib import Path

from lazytamp.domains.registry import get_domain
from lazytamp.server.evaluation.executor import EXECUTORS, LocalExecutor
from lazytamp.server.evaluation.runs import RunTask
from lazytamp.server.models import SolverConfig


def _task(document: Path, seed: int, time_limit: float = 10.0) -> RunTask:
    return RunTask(
        "growing",
        document.stem,
        1,
        "c",
        SolverConfig().model_dump_json(),
        seed,
        time_limit,
        str(document),
    )


def test_local_runs_each_task_in_its_own_process(tmp_path):
    doc = get_domain("pickplace2d").generate("growing", "test", 1, 0)[0]
    path = tmp_path / "p.json"
    path.write_text(doc.model_dump_json())
    executor = EXECUTORS.get("local")(workers=2)
    rows = list(executor.run([_task(path, s) for s in range(3)]))
    assert sorted(r.seed for r in rows) == [0, 1, 2]
    assert all(r.status == "solved" and r.validated for r in rows)


def test_an_overdue_run_is_killed_and_a_dead_one_is_crashed(tmp_path):
    fifo = tmp_path / "blocks.json"
    os.mkfifo(fifo)  # reading it blocks: a run that never returns
    rows = list(LocalExecutor(workers=1, grace=0.0).run([_task(fifo, 0, time_limit=0.5)]))
    assert [r.status for r in rows] == ["killed"] and "killed" in rows[0].message

    def kill_the_run() -> None:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            runs = [
                p for p in multiprocessing.active_children() if p.name.startswith("evaluate-run")
            ]
            if runs:
                runs[0].kill()
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_the_run)
    killer.start()
    rows = list(LocalExecutor(workers=1).run([_task(fifo, 1, time_limit=60.0)]))
    killer.join()
    assert [r.status for r in rows] == ["crashed"] and "exit code -9" in rows[0].message
