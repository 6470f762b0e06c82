"""``RayWorker`` as the scheduler sees it (a process and its pipe), over a stand-in for Ray's
API: ready once the warm-up tasks ended, the task's messages in order then end of file, a killed task's end, a
lost one's ``lost``, a failed task's failed result.  No Ray cluster is needed."""

from __future__ import annotations

import pickle
import threading
import time
from types import SimpleNamespace
from typing import Any

import pytest

from lazytamp.server.models import SolverConfig
from lazytamp.server.ray_worker import RayLauncher, RayWorker
from lazytamp.server.worker import RunSpec


class TaskCancelledError(Exception):
    pass


class RayTaskError(Exception):
    pass


class WorkerCrashedError(Exception):
    pass


class FakeRay:
    """What RayWorker uses of ``ray``: a task's stream of refs, ``get``, ``cancel``."""

    exceptions = SimpleNamespace(TaskCancelledError=TaskCancelledError, RayTaskError=RayTaskError)

    def __init__(self, items: list[Any]) -> None:
        self.items = items  # what the task yields, or an exception it ends with
        self.cancelled: list[tuple[Any, bool]] = []
        self.submitted: list[tuple[Any, ...]] = []
        self.ended: set[str] = set()  # the warm-up refs (names here) whose task ended

    def wait(self, refs: list[Any], num_returns: int, timeout: float) -> tuple[list, list]:
        done = [r for r in refs if r in self.ended]
        if len(done) < num_returns:
            time.sleep(min(timeout, 0.01))
        return done, [r for r in refs if r not in self.ended]

    def get(self, ref: Any) -> Any:
        if isinstance(ref, BaseException):
            raise ref
        return ref

    def cancel(self, ref: Any, force: bool = False) -> None:
        self.cancelled.append((ref, force))

    def remote(self, *args: Any) -> Any:
        self.submitted.append(args)
        return iter(self.items)


def _worker(items: list[Any], warming: tuple[str, ...] = ()) -> tuple[RayWorker, FakeRay]:
    ray = FakeRay(items)
    launcher = RayLauncher.__new__(RayLauncher)  # without connecting
    launcher.ray = ray
    launcher.remote = SimpleNamespace(remote=ray.remote)
    launcher.warm = lambda count: None  # type: ignore[method-assign]  # no cluster to warm
    launcher._warming, launcher._warming_lock = list(warming), threading.Lock()
    return RayWorker(launcher, {"event_flush_interval": 0.02}), ray


def _spec(run_id: int = 7) -> RunSpec:
    return RunSpec(run_id, SolverConfig(), 0, 5.0, {"domain": "x"})


def test_the_tasks_messages_in_order_then_end_of_file():
    rows = [("node_expanded", (1, 2))]
    worker, ray = _worker(
        [
            ("started", 7, 4242, "node-a"),
            ("events", 7, pickle.dumps(rows)),
            ("done", 7, {"status": "solved"}),
        ]
    )
    assert worker.recv() == ("ready", None) and worker.is_alive()
    worker.send(("run", _spec()))
    assert ray.submitted and ray.submitted[0][0].id == 7  # the spec travels in the task
    assert worker.recv() == ("started", 7, 4242, "node-a")
    assert worker.pid == 4242 and worker.node == "node-a"
    assert worker.recv() == ("events", 7, rows)
    assert worker.recv() == ("done", 7, {"status": "solved"})
    with pytest.raises(EOFError):
        worker.recv()
    assert not worker.is_alive() and worker.exitcode == 0
    with pytest.raises(OSError):  # one run per worker
        worker.send(("run", _spec(8)))


def test_a_lost_task_says_lost_and_a_killed_one_just_ends():
    worker, ray = _worker([("started", 7, 1, "n"), WorkerCrashedError("worker died")])
    worker.recv()
    worker.send(("run", _spec()))
    worker.recv()
    kind, run_id, reason = worker.recv()
    assert (kind, run_id) == ("lost", 7) and "WorkerCrashedError" in reason
    with pytest.raises(EOFError):
        worker.recv()
    worker, ray = _worker([("started", 7, 1, "n"), TaskCancelledError()])
    worker.recv()
    worker.send(("run", _spec()))
    worker.recv()
    worker.kill()
    assert ray.cancelled and ray.cancelled[0][1] is True  # ray.cancel(force=True)
    with pytest.raises(EOFError):
        worker.recv()
    assert worker.exitcode == -9


def test_a_task_whose_code_raised_is_a_failed_run():
    worker, _ = _worker([RayTaskError("ImportError: no module named lazytamp")])
    worker.recv()
    worker.send(("run", _spec()))
    kind, run_id, out = worker.recv()
    assert (kind, run_id, out["status"]) == ("done", 7, "failed")
    assert "ImportError" in out["message"]


def test_an_idle_worker_ends_on_exit_or_kill():
    for stop in ("exit", "kill"):
        worker, _ = _worker([])
        assert worker.recv()[0] == "ready"
        t = threading.Timer(
            0.05, worker.kill if stop == "kill" else (lambda w=worker: w.send(("exit",)))
        )
        t.start()
        with pytest.raises(EOFError):
            worker.recv()
        t.join()
        assert not worker.is_alive()


def test_ready_only_once_the_warm_up_tasks_ended():
    """A run sent before the cluster's warm-up ends would wait behind it for a CPU: the worker
    says "ready" (and so gets a run) only after the warm-up tasks ended."""
    worker, ray = _worker([], warming=("warm-a", "warm-b"))
    t = threading.Timer(0.3, lambda: ray.ended.update({"warm-a", "warm-b"}))
    t0 = time.monotonic()
    t.start()
    assert worker.recv() == ("ready", None)
    assert time.monotonic() - t0 >= 0.3
    assert worker._launcher.wait_warm(0.0)  # nothing left to wait for: the next is ready at once
    t.join()


def test_a_kill_ends_the_wait_for_the_warm_up():
    worker, _ = _worker([], warming=("warm-a",))  # a warm-up that never ends
    threading.Timer(0.1, worker.kill).start()
    t0 = time.monotonic()
    assert worker.recv() == ("ready", None)
    assert time.monotonic() - t0 < 5
    with pytest.raises(EOFError):
        worker.recv()
