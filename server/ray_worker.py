"""The server's runs as Ray tasks (``lazytamp serve --executor ray --ray-address HOST:PORT``).

The scheduler (server/scheduler.py) stays as it is; ``RayLauncher`` gives it, in place of a
worker process and its pipe, a ``RayWorker``: one run's Ray task of one CPU.  The task
(``run_on_node``) is a streaming generator that runs LAZY (Algorithm 1) through the local
worker's own code (``server/worker.py``'s ``_Worker.run_one``: the same event batching, Φ table
and result) in a thread, and yields the worker's messages as they come: ``("started", run_id,
pid, node)`` once the planner is imported, the event batches ``("events", run_id, rows)``
(pickled there, with the JSON-safe rendering of raw stream values that cannot be) and
``("done", run_id, result)``.  The scheduler's reader thread receives them from
``RayWorker.recv`` as it does a pipe's, so the events are stored in SQLite and relayed to the
SSE stream and the page while the run goes.

The run's document and configuration travel in the task (the ``RunSpec``), with a stored
model's checkpoint as bytes (``lazytamp.server.ray_cluster.ShippedModel``).  Killing the worker
(a cancel after the scheduler's ``cancel_grace``, a run past its deadline, the server's stop)
is ``ray.cancel(force=True)``.  A task whose Ray worker or node died says ``("lost", run_id,
reason)``, and the scheduler queues the run again once (``ServerConfig.max_requeues``).  Ray does
not retry the task itself (``max_retries=0``): the run is queued again through the database, so
the page shows it and its events start afresh.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import queue
import threading
import time
from typing import Any, NoReturn

from lazytamp.planner.events import row_to_dict
from lazytamp.server.ray_cluster import (
    ShippedModel,
    cluster_cpus,
    connect,
    ship_model,
    start_warm_up,
    unpack_model,
)
from lazytamp.server.worker import RunSpec, _warm_up, _Worker


def _pack(rows: list[Any]) -> bytes:
    """An event batch pickled; raw stream values that cannot be are sent JSON-safe."""
    try:
        return pickle.dumps(rows, pickle.HIGHEST_PROTOCOL)
    except Exception:
        rendered = [r if isinstance(r, dict) else row_to_dict(r) for r in rows]
        return pickle.dumps(rendered, pickle.HIGHEST_PROTOCOL)


class _TaskWorker(_Worker):
    """The local worker's run loop inside a Ray task: its messages go to a queue."""

    def __init__(self, settings: dict[str, Any]) -> None:
        super().__init__(None, settings)
        self.out: queue.SimpleQueue[tuple[Any, ...]] = queue.SimpleQueue()

    def send(self, message: tuple[Any, ...]) -> None:
        self.out.put(message)


def run_on_node(spec: RunSpec, settings: dict[str, Any], shipped: ShippedModel | None) -> Any:
    """The Ray task of one run (a generator): yields the worker's messages as they come."""
    import ray

    from lazytamp.domains.solve import solve_document

    _warm_up()
    if shipped is not None:
        config = spec.config.model_copy(update={"model": unpack_model(shipped)})
        spec = dataclasses.replace(spec, config=config)
    worker = _TaskWorker(settings)
    yield ("started", spec.id, os.getpid(), str(ray.get_runtime_context().get_node_id()))
    thread = threading.Thread(
        target=worker.run_one, args=(spec, solve_document), name="lazytamp-run", daemon=True
    )
    thread.start()
    while True:
        message = worker.out.get()
        if message[0] == "events":
            yield ("events", message[1], _pack(message[2]))
            continue
        yield message
        if message[0] == "done":
            break
    thread.join(30)


# the longest a Ray worker waits for the cluster's warm-up before it says "ready" anyway (a
# slow node must not keep the server from running anything)
WARM_WAIT_S = 120.0


class RayLauncher:
    """The scheduler's launcher of Ray tasks (``scheduler.Launcher``) on the cluster at
    ``address``."""

    def __init__(self, address: str | None) -> None:
        self.ray = connect(address)
        self.remote = self.ray.remote(num_cpus=1, max_retries=0)(run_on_node)
        self._warming: list[Any] = []  # the refs of warm-up tasks not yet seen ended
        self._warming_lock = threading.Lock()
        self.warm(cluster_cpus(self.ray))

    def warm(self, count: int) -> None:
        """Import the planner and the domains in ``count`` Ray worker processes ahead of the
        runs (the first, and the replacement of a killed one), as the local workers do at
        their start."""
        from lazytamp.domains.registry import domain_modules

        modules = ["lazytamp.server.worker", "lazytamp.domains.solve", *domain_modules()]
        refs = start_warm_up(self.ray, [*modules, "lazytamp.planner.lazy.skeleton"], count)
        with self._warming_lock:
            self._warming.extend(refs)

    def wait_warm(self, timeout: float = WARM_WAIT_S) -> bool:
        """Wait until the warm-up tasks sent so far have ended (at most ``timeout`` s): True when
        none is left.  A ``RayWorker`` says "ready" after it, as a local worker process says it
        after its imports: a run sent earlier would wait for a CPU behind the warm-up tasks
        (each holds one) or land on a Ray worker that still imports."""
        with self._warming_lock:
            refs = list(self._warming)
        if refs:
            done, _ = self.ray.wait(refs, num_returns=len(refs), timeout=timeout)
            ended = set(done)
            with self._warming_lock:
                self._warming = [r for r in self._warming if r not in ended]
        with self._warming_lock:
            return not self._warming

    def spawn(self, settings: dict[str, Any]) -> tuple[RayWorker, RayWorker]:
        worker = RayWorker(self, settings)
        return worker, worker


class RayWorker:
    """One run's Ray task in the scheduler's place of a worker process (``pid``,
    ``is_alive``, ``kill``, ``join``, ``exitcode``) and its pipe (``send``, ``recv``,
    ``close``).  It says "ready" once the cluster's warm-up tasks have ended
    (``RayLauncher.wait_warm``); ``("run", spec)`` submits the task, whose messages
    ``recv`` returns until the task ends (then EOFError, as a closed pipe)."""

    reports_start = True  # ("started", ...) comes when the task begins: the run's clock starts

    def __init__(self, launcher: RayLauncher, settings: dict[str, Any]) -> None:
        self._launcher = launcher
        self._ray = launcher.ray
        self._remote = launcher.remote
        self._settings = settings
        self.pid: int | None = None  # the Ray worker process running the task, once it started
        self.node: str | None = None  # the Ray node's id
        self.exitcode: int | None = None
        self._lock = threading.Lock()
        self._inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()  # the task's stream, or None
        self._stream: Any = None
        self._run_id: int | None = None
        self._ready_said = False
        self._finished = False
        self._killed = False
        self._ended = threading.Event()

    # -- the process side
    def is_alive(self) -> bool:
        return not self._ended.is_set()

    def join(self, timeout: float | None = None) -> None:
        self._ended.wait(timeout)

    def kill(self) -> None:
        """Stop the task (``ray.cancel(force=True)``: its Ray worker process is killed)."""
        with self._lock:
            self._killed = True
            stream = self._stream
        if stream is None:
            self._inbox.put(None)  # not started: the reader ends
        else:
            self._ray.cancel(stream, force=True)
            self._launcher.warm(1)  # the killed process's replacement

    # -- the pipe side
    def send(self, message: tuple[Any, ...]) -> None:
        kind = message[0]
        if kind == "run":
            spec: RunSpec = message[1]
            model = spec.config.lazy_config().model
            shipped = ship_model(None if model is None else str(model))
            with self._lock:
                if self._killed or self._stream is not None:
                    raise OSError("the Ray worker takes one run")
                self._run_id = spec.id
                self._stream = self._remote.remote(spec, self._settings, shipped)
            self._inbox.put(self._stream)
        elif kind == "exit":
            with self._lock:
                idle = self._stream is None
            if idle:
                self._inbox.put(None)
        # "cancel": a Ray task cannot be told; the scheduler kills it after its cancel_grace

    def recv(self) -> tuple[Any, ...]:
        if not self._ready_said:
            self._ready_said = True
            # after the cluster's warm-up, in slices, so that a kill meanwhile ends the wait
            deadline = time.monotonic() + WARM_WAIT_S
            while not self._killed and time.monotonic() < deadline:
                if self._launcher.wait_warm(0.25):
                    break
            return ("ready", None)
        if self._finished:
            raise EOFError
        stream = self._stream
        if stream is None:
            stream = self._inbox.get()
            if stream is None:
                self._end(0)
        while True:
            try:
                message: tuple[Any, ...] = self._ray.get(next(stream))
            except StopIteration:
                self._end(0)
            except Exception as exc:
                return self._failed(exc)
            if message[0] == "started":
                _, _, self.pid, self.node = message
                return tuple(message)
            if message[0] == "events":
                return ("events", message[1], pickle.loads(message[2]))
            return tuple(message)

    def _end(self, code: int) -> NoReturn:
        self._finished = True
        self.exitcode = code
        self._ended.set()
        raise EOFError

    def _failed(self, exc: BaseException) -> tuple[Any, ...]:
        """The task ended with ``exc``: killed by us (end of the pipe), its own code raised (a
        failed run) or its Ray worker or node died (the run is lost: queued again)."""
        exceptions = self._ray.exceptions
        if self._killed or isinstance(exc, exceptions.TaskCancelledError):
            self._end(-9)
        self._finished = True
        self._ended.set()
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        if isinstance(exc, exceptions.RayTaskError):
            self.exitcode = 1
            out = {"status": "failed", "result_status": "error", "message": first}
            return ("done", self._run_id, {**out, "phi": [], "phi_delta": []})
        self.exitcode = -9
        return ("lost", self._run_id, f"its Ray task's worker died ({type(exc).__name__})")

    def close(self) -> None:
        pass
