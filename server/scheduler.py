"""The run scheduler: a queue in SQLite and a pool of worker processes.

A run is (problem, solver configuration, seed, time limit).  Runs wait in the ``runs`` table
with status ``queued``; the dispatch thread claims the oldest one in a transaction (it becomes
``running``) and hands it to an idle worker process (server/worker.py, started with
multiprocessing ``forkserver`` or ``spawn``).  At most ``workers`` runs execute at once; with
the default ``runs_per_process = 1`` every run gets a fresh process, and up to ``workers``
spare processes are started ahead of time so their start-up overlaps running runs.  The
workers come from a ``Launcher``: local processes (``ProcessLauncher``), or with
``ServerConfig.executor = "ray"`` one Ray task per run (server/ray_worker.py), which speaks the
same messages; a Ray task lost with its worker or node says so (``lost``), and its run is
queued again up to ``max_requeues`` times.

One reader thread per worker process receives its messages in order: event batches are
stored (events, search-tree nodes, the run's Φ rows) in one transaction each and then
published to live subscribers (server/sse.py); the final message stores the result and merges
the run's own Φ counts into its scene's Φ in one transaction.  The tree and Φ are built from
every event; which events are stored (and so relayed) is the run's event budget's choice
(db/event_budget.py: past half of it, thinned out and summarized).  When a worker process dies
without a result its run is marked ``failed`` with the reason (exit code or signal), or
``cancelled`` when a cancel killed it.  A run past its time limit plus a grace period has its
worker killed.  On start, runs left ``running`` by a killed server become ``interrupted`` and
are queued again (``max_requeues`` times); the scheduler holds the database's lock
(server/lock.py) while it runs, so a second server on the same file is refused instead of
re-queueing the first one's runs.
"""

from __future__ import annotations

import logging
import multiprocessing
import signal
import threading
import time
from contextlib import nullcontext
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Protocol

import pydantic

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.db.event_budget import EventBudget
from lazytamp.planner.events import row_to_dict
from lazytamp.planner.lazy.replay import Sample
from lazytamp.server.config import ServerConfig
from lazytamp.server.lock import SchedulerLock
from lazytamp.server.model_store import ModelStore, models_dir
from lazytamp.server.models import SolverConfig
from lazytamp.server.sse import EventHub
from lazytamp.server.worker import RunSpec, worker_main

log = logging.getLogger("lazytamp.scheduler")

# Modules a forkserver loads once, so that each forked worker starts with them imported.
FORKSERVER_PRELOAD = [
    "lazytamp.server.worker",
    "lazytamp.server.models",
    "lazytamp.domains.solve",
    "lazytamp.planner.lazy.skeleton",
]


def _context(start_method: str) -> Any:
    ctx = multiprocessing.get_context(start_method)
    if start_method == "forkserver":
        from lazytamp.domains.registry import domain_modules

        ctx.set_forkserver_preload([*FORKSERVER_PRELOAD, *domain_modules()])
    return ctx


class Launcher(Protocol):
    """Where the scheduler's workers come from.  ``spawn`` starts one and returns it as a
    process (``pid``, ``is_alive()``, ``kill()``, ``join(timeout)``, ``exitcode``) and the
    server's end of its duplex channel (``send``, ``recv``, ``close``), which carries the
    messages of ``server/worker.py``.  Two more: a worker whose process has ``reports_start``
    says ``("started", run_id, ...)`` when the run begins (its deadline counts from then), and
    one whose run was lost with its machine (not killed by the scheduler) says ``("lost",
    run_id, reason)`` before its channel ends."""

    def spawn(self, settings: dict[str, Any]) -> tuple[Any, Any]: ...


class ProcessLauncher:
    """Worker processes on this machine (``forkserver`` or ``spawn``), one pipe each."""

    def __init__(self, start_method: str) -> None:
        self._ctx = _context(start_method)

    def spawn(self, settings: dict[str, Any]) -> tuple[Any, Connection]:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=worker_main, args=(child, settings), name="lazytamp-worker", daemon=True
        )
        process.start()
        child.close()
        return process, parent


def launcher_for(config: ServerConfig) -> Launcher:
    """The launcher of ``config.executor``: ``local`` processes or ``ray`` tasks."""
    if config.executor == "ray":
        from lazytamp.server.ray_worker import RayLauncher

        return RayLauncher(config.ray_address)
    return ProcessLauncher(config.start_method)


@dataclass(eq=False)
class WorkerProc:
    process: Any  # a multiprocessing process, or what the launcher gives in its place
    conn: Any  # its Connection (or the like)
    started: float = field(default_factory=time.monotonic)
    ready: bool = False
    run_id: int | None = None
    scene_key: str | None = None
    run_started: float = 0.0
    deadline: float = float("inf")
    allowed: float = 0.0  # seconds the current run may take (its limit + the grace)
    runs_done: int = 0
    kill_reason: str | None = None  # why the scheduler killed it
    kill_status: str = "failed"
    fatal: str | None = None
    send_lock: threading.Lock = field(default_factory=threading.Lock)
    reader: threading.Thread | None = None  # the thread that receives its messages

    def send(self, message: tuple[Any, ...]) -> bool:
        try:
            with self.send_lock:
                self.conn.send(message)
            return True
        except (OSError, ValueError, BrokenPipeError):
            return False

    def kill(self, reason: str, status: str = "failed") -> None:
        if self.kill_reason is None:
            self.kill_reason = reason
            self.kill_status = status
        try:
            self.process.kill()
        except (OSError, ValueError, AttributeError):
            pass


@dataclass(eq=False)
class RunEvents:
    """What the scheduler keeps of a running run's events: the next sequence number and the
    run's event budget; ``lock`` orders their use (taken before the database's write lock)."""

    budget: EventBudget
    seq: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


class Scheduler:
    def __init__(self, db: Database, hub: EventHub, config: ServerConfig) -> None:
        self.db = db
        self.hub = hub
        self.config = config
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._procs: list[WorkerProc] = []
        self._events: dict[int, RunEvents] = {}
        self._thread: threading.Thread | None = None
        self._spawn_backoff_until = 0.0
        self.recovered: tuple[list[int], list[int]] = ([], [])
        self._queue_lock = SchedulerLock(db.path)
        self._launcher = launcher_for(config)
        self._settings = {
            "runs_per_process": config.runs_per_process,
            "niceness": config.worker_niceness,
            "event_flush_interval": config.event_flush_interval,
            "event_batch_size": config.event_batch_size,
            "event_rate": config.event_rate,
            "event_burst": config.event_burst,
        }

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Take the database's scheduler lock (`DatabaseInUse` if another server holds it),
        queue again what a killed server left running, and start dispatching."""
        self._queue_lock.acquire()
        with self.db.write() as conn:
            self.recovered = queries.recover_interrupted(conn, self.config.max_requeues)
        requeued, interrupted = self.recovered
        if requeued or interrupted:
            log.warning(
                "runs interrupted by a server stop: %d queued again, %d left interrupted",
                len(requeued),
                len(interrupted),
            )
        self._thread = threading.Thread(target=self._dispatch_loop, name="dispatch", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop dispatching, stop the workers; runs still running are queued again (without
        counting as an interruption: this stop is on purpose) and run on the next start."""
        self._stopping.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
        with self._lock:
            procs = list(self._procs)
        for p in procs:
            p.send(("exit",))
        deadline = time.monotonic() + min(timeout, 1.0)
        for p in procs:
            p.process.join(max(0.0, deadline - time.monotonic()))
            if p.process.is_alive():
                p.process.kill()
                p.process.join(1.0)
        # The readers end once their process is gone; wait for them, so that none is still
        # storing a batch when the caller closes the database.
        for p in procs:
            if p.reader is not None:
                p.reader.join(max(0.5, deadline + 2.0 - time.monotonic()))
        try:
            with self.db.write() as conn:
                queries.recover_interrupted(conn, self.config.max_requeues, graceful=True)
        finally:
            self._queue_lock.release()

    def wake(self) -> None:
        self._wake.set()

    # ------------------------------------------------------------------ API entry points
    def cancel(self, run_id: int) -> str | None:
        """Cancel a run; returns its status now (``cancelled`` at once when it was queued).

        A running run's worker is told first (before the database write, which may wait behind
        event batches being stored), and killed if it has not finished ``cancel_grace`` later.
        """
        with self._lock:
            proc = next((p for p in self._procs if p.run_id == run_id), None)
        if proc is not None:
            proc.send(("cancel", run_id))
            timer = threading.Timer(
                self.config.cancel_grace,
                self._kill_if_running,
                (proc, run_id, "cancelled (worker stopped by the scheduler)", "cancelled"),
            )
            timer.daemon = True
            timer.start()
        with self.db.write() as conn:
            status = queries.request_cancel(conn, run_id)
        if status == "cancelled":
            self.hub.end(run_id, "cancelled")
        return status

    def busy(self) -> int:
        with self._lock:
            return sum(1 for p in self._procs if p.run_id is not None)

    def status(self) -> dict[str, Any]:
        """The workers for ``/health``: a snapshot of the process list taken without the
        dispatch lock, which a dispatch holds while it writes the store or starts a process;
        ``/health`` answers on the event loop and must never wait for it."""
        procs = list(self._procs)  # one step under the GIL: a consistent list
        return {
            "workers": self.config.workers,
            "processes": [{"pid": p.process.pid, "run": p.run_id, "ready": p.ready} for p in procs],
            "busy": sum(1 for p in procs if p.run_id is not None),
            "ready": sum(1 for p in procs if p.ready and p.run_id is None),
            "subscribers": self.hub.subscriber_count(),
        }

    # ------------------------------------------------------------------ dispatch
    def _dispatch_loop(self) -> None:
        while not self._stopping.is_set():
            try:
                self._tick()
            except Exception:  # keep dispatching; a failed tick is retried
                log.exception("scheduler tick failed")
            self._wake.wait(self.config.poll_interval)
            self._wake.clear()

    def _tick(self) -> None:
        now = time.monotonic()
        with self._lock:
            for p in self._procs:
                if p.run_id is not None and now > p.deadline:
                    reason = (
                        f"exceeded its time limit by more than {self.config.deadline_grace:g} s;"
                        " worker killed"
                    )
                    p.kill(reason)
                    threading.Thread(
                        target=self._settle, args=(p, p.run_id, "failed", reason), daemon=True
                    ).start()
            self._spawn_spares(now)
            while not self._stopping.is_set():
                busy = sum(1 for p in self._procs if p.run_id is not None)
                if busy >= self.config.workers:
                    break
                idle = [p for p in self._procs if self._available(p) and p.ready]
                if not idle:
                    break
                idle.sort(key=lambda p: p.started)
                if not self._assign(idle[0]):
                    break
            self._spawn_spares(now)

    def _spawn_spares(self, now: float) -> None:
        if now < self._spawn_backoff_until:
            return
        busy = sum(1 for p in self._procs if p.run_id is not None)
        idle = sum(1 for p in self._procs if self._available(p))
        if self.config.runs_per_process == 1:
            target = self.config.workers
        else:
            target = max(0, self.config.workers - busy)
        for _ in range(target - idle):
            self._spawn()

    def _available(self, p: WorkerProc) -> bool:
        """Idle, alive, and still due more runs (a process does ``runs_per_process`` runs)."""
        return (
            p.run_id is None
            and p.kill_reason is None
            and p.fatal is None
            and p.runs_done < self.config.runs_per_process
            and p.process.is_alive()
        )

    def _spawn(self) -> None:
        process, conn = self._launcher.spawn(self._settings)
        proc = WorkerProc(process=process, conn=conn)
        proc.reader = threading.Thread(
            target=self._reader, args=(proc,), name=f"reader-{process.pid}", daemon=True
        )
        self._procs.append(proc)
        proc.reader.start()

    def _assign(self, proc: WorkerProc) -> bool:
        """Claim the oldest queued run and send it to ``proc``; False when none is queued.

        The run's configuration is rebuilt here from its stored JSON, the one time it is parsed
        after the API checked it.  A configuration this server no longer accepts (stored by an
        older version) fails that run, not the dispatch: True, and the caller goes on."""
        config: SolverConfig | None = None
        with self.db.write() as conn:
            claimed = queries.claim_next_run(conn, proc.process.pid)
            if claimed is None:
                return False
            try:
                config = SolverConfig.model_validate_json(claimed.config_json)
            except pydantic.ValidationError as exc:
                message = f"stored solver configuration is invalid: {exc}"
                queries.finish_run(conn, claimed.id, status="failed", message=message)
            else:
                warm = config.warm_start
                phi_base = queries.phi_scene_rows(conn, claimed.scene_key) if warm else []
                # and the scene's kept samples, which the warm refinement replays first
                samples = queries.phi_scene_samples(conn, claimed.scene_key) if warm else []
                # the run's prior beside its counts: its own evidence stays separable
                queries.record_phi_prior(conn, claimed.id, phi_base)
        if config is None:
            self.hub.end(claimed.id, "failed")
            return True
        model = config.lazy_config().model
        if model is not None:  # a stored model's name -> its file (the worker loads it)
            path = ModelStore(self.db, models_dir(self.config.db_path)).resolve(model)
            config = config.model_copy(update={"model": path})
        spec = RunSpec(
            id=claimed.id,
            config=config,
            seed=claimed.seed,
            time_limit=claimed.time_limit,
            document=claimed.document,
            phi_base=phi_base,
            samples_base=[(k, s.inputs, s.outputs, s.in_plan) for k, s in samples],
        )
        proc.run_id = spec.id
        proc.scene_key = claimed.scene_key
        proc.run_started = time.monotonic()
        proc.allowed = spec.time_limit + self.config.deadline_grace
        # a worker that says when the run starts (a Ray task, which may wait for a CPU of the
        # cluster and import the planner first) is timed from then
        waits = getattr(proc.process, "reports_start", False)
        proc.deadline = float("inf") if waits else proc.run_started + proc.allowed
        self._events[spec.id] = RunEvents(EventBudget(self.config.event_limit()))
        if not proc.send(("run", spec)):
            proc.kill("the worker process could not be reached")
        return True

    def _kill_if_running(self, proc: WorkerProc, run_id: int, reason: str, status: str) -> None:
        with self._lock:
            if proc.run_id != run_id:
                return
            proc.kill(reason, status)
        self._settle(proc, run_id, status, reason)

    def _settle(self, proc: WorkerProc, run_id: int, status: str, reason: str) -> None:
        """Record the end of a run whose worker was killed, without waiting for its pipe to
        drain (a worker far behind with its events could otherwise delay a cancel)."""
        with self._lock:
            if proc.run_id != run_id:
                return
            proc.run_id = None
            proc.deadline = float("inf")
        self.hub.end(run_id, self._finish_ended_run(run_id, status, reason))
        self._wake.set()

    def _finish_ended_run(self, run_id: int, status: str, reason: str) -> str:
        """Store the end of a run whose worker did not report it (killed, crashed): ``status``
        with ``reason``, or cancelled when a cancel was requested; returns the stored status."""
        state = self._events.pop(run_id, None)
        with state.lock if state is not None else nullcontext():
            with self.db.write() as conn:
                if queries.cancel_requested(conn, run_id):
                    status = "cancelled"
                tail = self._store_tail(conn, run_id, state)
                queries.finish_run(conn, run_id, status=status, message=reason)
        if tail:
            self.hub.publish(run_id, tail)
        return status

    # ------------------------------------------------------------------ per-worker reader
    def _reader(self, proc: WorkerProc) -> None:
        while True:
            try:
                message = proc.conn.recv()
            except (EOFError, OSError):
                break
            except Exception as exc:  # an unpicklable message: treat as a crash
                proc.kill(f"bad message from the worker: {type(exc).__name__}: {exc}")
                break
            try:
                self._handle(proc, message)
            except Exception:
                log.exception("handling a worker message failed")
        proc.process.join(5.0)
        self._worker_gone(proc)

    def _handle(self, proc: WorkerProc, message: tuple[Any, ...]) -> None:
        kind = message[0]
        if kind == "events":
            self._ingest(message[1], message[2])
        elif kind == "done":
            self._finish(proc, message[1], message[2])
        elif kind == "ready":
            proc.ready = True
            self._wake.set()
        elif kind == "started":  # a Ray task began the run after its imports: its clock starts
            with self._lock:
                if proc.run_id == message[1]:
                    proc.run_started = time.monotonic()
                    proc.deadline = proc.run_started + proc.allowed
        elif kind == "lost":
            self._lost(proc, message[1], message[2])
        elif kind == "fatal":
            proc.fatal = str(message[1])
            log.error("worker failed to start: %s", proc.fatal)
            self._spawn_backoff_until = time.monotonic() + 2.0

    def _ingest(self, run_id: int, batch: list[Any]) -> None:
        if not batch:
            return
        # rows (kind, values) from the worker's EventBatcher; dicts (events_dropped) as they are
        events = [
            row_to_dict(e, copy=False) if type(e) is tuple else queries.event_dict(e) for e in batch
        ]
        phi: dict[str, tuple[int, int]] = {}
        for e in events:
            if e.get("kind") == "feasibility_updated":
                phi[str(e["cg_key"])] = (int(e["attempts"]), int(e["successes"]))
        state = self._events.get(run_id)
        if state is None:  # a run this scheduler did not assign, or one already settled
            seq = queries.next_event_seq(self.db.read(), run_id)
            state = self._events.setdefault(
                run_id, RunEvents(EventBudget(self.config.event_limit()), seq)
            )
        with state.lock:
            rows = state.budget.admit(events)
            with self.db.write() as conn:
                stored = queries.insert_event_rows(conn, run_id, state.seq, rows)
                queries.apply_tree_events(conn, run_id, events)  # the whole tree, from all
                if phi:
                    queries.upsert_phi_run(conn, run_id, [(k, a, s) for k, (a, s) in phi.items()])
            state.seq += len(stored)
            if stored:
                self.hub.publish(run_id, stored)

    @staticmethod
    def _store_tail(conn: Any, run_id: int, state: RunEvents | None) -> list[tuple[int, str, str]]:
        """Store the last rows of a run's budget (the final summary); the caller holds
        ``state.lock`` and the transaction, and publishes the rows after it commits."""
        if state is None:
            return []
        stored = queries.insert_event_rows(conn, run_id, state.seq, state.budget.close())
        state.seq += len(stored)
        return stored

    def _finish(self, proc: WorkerProc, run_id: int, out: dict[str, Any]) -> None:
        status = out["status"]
        tail: list[tuple[int, str, str]] = []
        state = self._events.pop(run_id, None)
        with state.lock if state is not None else nullcontext(), self.db.write() as conn:
            requested = queries.cancel_requested(conn, run_id)
            # A run cancelled by this server's own stop, not by a user, is not ended: nothing
            # of this attempt is kept, and `stop` queues it again.
            kept = requested or status != "cancelled" or not self._stopping.is_set()
            if requested and status != "solved":
                status = "cancelled"
            if kept:
                tail = self._store_tail(conn, run_id, state)
                queries.upsert_phi_run(conn, run_id, [tuple(r) for r in out.get("phi", ())])
                if proc.scene_key is not None:
                    phi_delta = [tuple(r) for r in out["phi_delta"]]
                    queries.merge_phi_scene(conn, proc.scene_key, phi_delta)
                    rows = out.get("samples", ())
                    samples = [(k, Sample(i, o, p)) for k, i, o, p in rows]
                    queries.merge_phi_samples(conn, proc.scene_key, samples, run_id)
                queries.finish_run(
                    conn,
                    run_id,
                    status=status,
                    message=out.get("message", ""),
                    result_status=out.get("result_status"),
                    planner_seconds=out.get("planner_seconds"),
                    stats=out.get("stats"),
                    plan=out.get("plan"),
                )
        if tail:
            self.hub.publish(run_id, tail)
        if out.get("traceback"):
            log.warning("run %d failed in its worker:\n%s", run_id, out["traceback"])
        with self._lock:
            proc.run_id = None
            proc.deadline = float("inf")
            proc.runs_done += 1
        if kept:
            self.hub.end(run_id, status)
        self._wake.set()

    def _lost(self, proc: WorkerProc, run_id: int, reason: str) -> None:
        """The run's worker died with its machine (a Ray worker or node): the run is queued
        again up to ``max_requeues`` times, as one interrupted by a killed server is."""
        with self._lock:
            if proc.run_id != run_id:
                return
            proc.run_id = None
            proc.deadline = float("inf")
        with self.db.write() as conn:
            status = queries.requeue_lost_run(conn, run_id, self.config.max_requeues, reason)
        log.warning("run %d lost its worker (%s): %s", run_id, reason, status)
        self._events.pop(run_id, None)
        if status != "queued":
            self.hub.end(run_id, status or "failed")
        self._wake.set()

    def _worker_gone(self, proc: WorkerProc) -> None:
        with self._lock:
            if proc in self._procs:
                self._procs.remove(proc)
            run_id = proc.run_id
            proc.run_id = None
        try:
            proc.conn.close()
        except OSError:
            pass
        if run_id is not None and not self._stopping.is_set():
            code = proc.process.exitcode
            if proc.kill_reason is not None:
                reason, status = proc.kill_reason, proc.kill_status
            elif proc.fatal is not None:
                reason, status = proc.fatal, "failed"
            elif code is not None and code < 0:
                try:
                    name = signal.Signals(-code).name
                except ValueError:
                    name = str(-code)
                reason, status = f"worker process killed by signal {name}", "failed"
            else:
                reason, status = (
                    f"worker process exited with code {code} before finishing",
                    "failed",
                )
            status = self._finish_ended_run(run_id, status, reason)
            self.hub.end(run_id, status)
        self._wake.set()
