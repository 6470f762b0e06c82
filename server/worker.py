"""A worker process: runs LAZY (planner/lazy/algorithm.py, Algorithm 1) on one queued run at a
time.

Started by the scheduler with multiprocessing's ``forkserver`` (or ``spawn``) method, never
forked from the server itself, so each worker has its own pybullet client (pybullet clients
cannot be shared across threads or forked processes).  By default a worker does exactly one
run and exits (``ServerConfig.runs_per_process``); the scheduler starts the next worker ahead
of time so that its start-up overlaps the current run.

The worker talks to the server process over one duplex pipe:

    server -> worker   ("run", RunSpec)  ("cancel", run_id)  ("exit",)
    worker -> server   ("ready", pid)  ("events", run_id, [rows])  ("done", run_id, result)

Events are batched (``EventBatcher``): the planner's callback appends the event object; a
batch goes out at most ``event_flush_interval`` seconds after its first event (or when it
reaches ``event_batch_size``) as compact rows (``lazytamp.planner.events.event_row``: kind and field
values, raw stream values included), written by the planner's own thread without blocking.
The server turns the rows into JSON-safe dicts (``lazytamp.planner.events.row_to_dict``), stores each
batch in one transaction and relays it to live subscribers.  The worker dies with the server (Linux
``PR_SET_PDEATHSIG`` plus end-of-file on the pipe), so a killed server leaves no orphans
writing results nobody will read.
"""

from __future__ import annotations

import collections
import ctypes
import dataclasses
import gc
import os
import pickle
import queue
import signal
import socket
import stat
import struct
import sys
import threading
import time
import traceback
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any

from lazytamp.db.feasibility import SQLiteFeasibility
from lazytamp.planner.events import event_row, row_to_dict
from lazytamp.planner.lazy.replay import Sample

if TYPE_CHECKING:
    from lazytamp.server.models import SolverConfig


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """What the scheduler sends a worker for one run (pickled over the pipe): the solver
    configuration as the validated model, and Φ to start from (the scene's, for a warm start):
    its counts and its kept samples (key, inputs, outputs, in_plan; tagged JSON)."""

    id: int
    config: SolverConfig
    seed: int
    time_limit: float
    document: dict[str, Any]
    phi_base: list[tuple[str, int, int]] = dataclasses.field(default_factory=list)
    samples_base: list[tuple[str, str, str, bool]] = dataclasses.field(default_factory=list)


# kinds the event bounds never drop: the search tree (queries.apply_tree_events) and the
# refinements' outlines are built from them
TREE_KINDS = frozenset(
    ("node_expanded", "skeleton_found", "refinement_started", "refinement_failed", "solved")
)


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass


class EventBatcher:
    """The planner's event callback in a worker: batches events and ships them to the server.

    Everything here runs in the planner's process, so whatever it costs is charged to the
    planner's own time.  Per event the planner's thread pays one lock, one clock read and one
    append of the event object (built by the planner; nothing is converted here).  When the
    batch is ``max_batch`` long or its first event ``interval`` seconds old, the same thread
    encodes it (``lazytamp.planner.events.event_row``: ``(kind, field values)`` tuples, raw stream values
    included -- the server renders them JSON-safe) and, given the worker's end of the pipe
    (``conn``), pickles it and writes the frame with a non-blocking send: no second thread
    takes the GIL, no hand-off.  Only a frame the pipe cannot take at once (the server is
    behind) goes to the sender thread, which writes it blocking -- and every later frame after
    it, in order, until it has caught up -- so the planner never waits for the server.
    Without ``conn`` (tests, the in-process benchmark) batches go to the sender thread, which
    calls ``send(("events", run_id, rows))``.  The sender thread also wakes every
    ``check_every`` seconds to ship a batch whose age passed ``interval`` while the planner
    emitted nothing more (a long stream evaluation), so no event waits much longer than
    ``interval + check_every``; it wakes that seldom because every wake-up takes the GIL from
    the planner.

    The rate is bounded too: a token bucket lets ``burst`` events through at once and
    ``rate`` events a second after that (a small run's few thousand events pass untouched;
    a run whose streams fail in microseconds is thinned out), so one flooding run cannot
    saturate the server that stores and relays every run's events.

    Memory is bounded: when more than ``max_pending`` events wait for the pipe (a planner can
    emit tens of thousands of events a second when its streams fail at once and the server
    cannot store them as fast), further events are counted instead of kept, and the stream
    carries an ``events_dropped`` event with the counts per kind, so a reader knows what is
    missing; the run's statistics report the total (``events_dropped``).  The run's Φ is
    complete regardless: its final table is sent with the result.  The rate bound never drops
    the events the search tree is built from (``TREE_KINDS``: a node expanded, a skeleton
    found, its refinement started and how it ended), so the stored tree is the planner's whole
    tree; they are a small share of a flood (one per node or skeleton, against one
    ``stream_evaluated`` and one ``feasibility_updated`` per sample).  The memory bound drops
    any kind: only a server that cannot keep up at all leaves a tree incomplete, where a
    backlog without bound would hold the run's end until the server had read it all.  How
    many events of a run are stored is the server's event budget (lazytamp.db.event_budget).
    """

    def __init__(
        self,
        send: Any,
        run_id: int,
        interval: float,
        max_batch: int,
        max_pending: int = 20_000,
        rate: float = 10_000.0,
        burst: float = 20_000.0,
        conn: Connection | None = None,
        conn_lock: Any = None,
        check_every: float = 0.05,
    ) -> None:
        self._send = send
        self._run_id = run_id
        self._interval = interval
        self._max_batch = max_batch
        self._max_pending = max_pending
        self._check_every = max(interval, check_every)
        self._buf: list[Any] = []
        self._first = 0.0
        self._pending = 0  # events taken from the batch, not yet written to the pipe
        self._lock = threading.Lock()  # the batch, the counters
        self._wlock = threading.Lock()  # taking a batch and writing it: one at a time, in order
        self._backlog = 0  # items queued at the sender thread (under _wlock)
        self._out: queue.SimpleQueue[tuple[Any, int] | None] = queue.SimpleQueue()
        self._dropped: collections.Counter[str] = collections.Counter()
        self._rate = rate
        self._burst = burst
        self._tokens = burst
        self._refilled = time.monotonic()
        self._sock = _socket_of(conn) if conn is not None else None
        self._conn_lock = conn_lock if conn_lock is not None else threading.Lock()
        self.sent = 0
        self.dropped = 0
        self.deferred = 0  # batches left to the sender thread (the pipe was full, or no pipe)
        self._parked = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="event-sender", daemon=True)
        self._thread.start()
        # return once the sender waits on its queue: a thread still starting up when the run
        # begins would take the GIL from the planner's first milliseconds
        self._parked.wait(1.0)

    def __call__(self, event: Any) -> None:
        now = time.monotonic()
        with self._lock:
            tokens = self._tokens
            if tokens < 1.0:
                tokens = min(self._burst, tokens + (now - self._refilled) * self._rate)
                self._refilled = now
                self._tokens = tokens
            if tokens >= 1.0:
                self._tokens = tokens - 1.0
            elif event.kind not in TREE_KINDS:
                self._dropped[event.kind] += 1
                return
            if self._pending + len(self._buf) >= self._max_pending:
                self._dropped[event.kind] += 1
                return
            buf = self._buf
            if not buf:
                self._first = now
            buf.append(event)
            if len(buf) < self._max_batch and now - self._first < self._interval:
                return
        self._flush(True)

    def _flush(self, force: bool) -> None:
        """Take the batch (when due, or ``force``) and write it, or queue it behind a backlog."""
        with self._wlock:
            with self._lock:
                buf = self._buf
                if not force and (not buf or time.monotonic() - self._first < self._interval):
                    return
                counts = dict(self._dropped) if self._dropped else None
                if counts:
                    self._dropped.clear()
                if not buf and not counts:
                    return
                self._buf = []
                self._pending += len(buf)
            rows: list[Any] = [event_row(e) for e in buf]
            if counts:
                k = sum(counts.values())
                self.dropped += k
                rows.append(
                    {"kind": "events_dropped", "t": time.time(), "count": k, "kinds": counts}
                )
            n = len(buf)
            if self._sock is None:
                self._backlog += 1
                self.deferred += 1
                self._out.put((rows, n))
                return
            frame: bytes | memoryview = _frame(("events", self._run_id, rows))
            if not self._backlog:
                try:
                    with self._conn_lock:
                        written = self._sock.send(frame, socket.MSG_DONTWAIT)
                except (BlockingIOError, InterruptedError):
                    written = 0
                except OSError:  # the server is gone: the worker exits on the pipe's EOF
                    written = len(frame)
                if written == len(frame):
                    self._written(n)
                    return
                frame = memoryview(frame)[written:]
            self._backlog += 1
            self.deferred += 1
            self._out.put((frame, n))

    def _written(self, n: int) -> None:
        with self._lock:
            self._pending -= n
        self.sent += n

    def _loop(self) -> None:
        self._parked.set()
        while True:
            try:
                item = self._out.get(timeout=self._check_every)
            except queue.Empty:
                self._flush(False)  # a batch that went stale while the planner was busy
                continue
            if item is None:
                return
            data, n = item
            try:
                if self._sock is None:
                    self._send(("events", self._run_id, data))
                else:
                    with self._conn_lock:
                        self._sock.sendall(data)
            except OSError:
                pass  # the server is gone
            with self._wlock:
                self._backlog -= 1
            self._written(n)

    def flush(self) -> None:
        """Write the current batch now."""
        self._flush(True)

    def close(self) -> None:
        """Send everything still batched or queued, then stop the sender thread."""
        self._flush(True)
        self._out.put(None)
        self._thread.join(timeout=30)
        if self._sock is not None:
            self._sock.close()  # a duplicate of the connection's descriptor


def _socket_of(conn: Connection) -> socket.socket | None:
    """The worker's end of a ``multiprocessing.Pipe()`` is a Unix socket (a socketpair): a
    socket object on a duplicate of its descriptor, for sends with ``MSG_DONTWAIT`` (a flag
    of the one call, so the connection's own blocking reads are unaffected); None when the
    connection is no socket."""
    try:
        fd = conn.fileno()
        if not stat.S_ISSOCK(os.fstat(fd).st_mode):
            return None
        return socket.socket(fileno=os.dup(fd))
    except (OSError, ValueError):
        return None


def _frame(message: Any) -> bytes:
    """``message`` framed as ``Connection.send`` frames it (4-byte big-endian length + pickle),
    so the server's ``Connection.recv`` reads it.  Raw stream values that cannot be pickled
    (a domain object holding a handle) are sent as their JSON-safe rendering instead."""
    try:
        payload = _dumps(message)
    except Exception:
        kind, run_id, rows = message
        rows = [r if isinstance(r, dict) else row_to_dict(r) for r in rows]
        payload = _dumps((kind, run_id, rows))
    n = len(payload)
    if n > 0x7FFFFFFF:
        return struct.pack("!iQ", -1, n) + payload
    return struct.pack("!i", n) + payload


def _dumps(obj: Any) -> bytes:
    return pickle.dumps(obj, pickle.HIGHEST_PROTOCOL)


class _Worker:
    """Runs the server's runs in this process; ``conn`` is the pipe to the server (None where
    a subclass ships the messages its own way: ``lazytamp.server.ray_worker``)."""

    def __init__(self, conn: Connection | None, settings: dict[str, Any]) -> None:
        self.conn = conn
        self.settings = settings
        self.send_lock = threading.Lock()
        self.runs: queue.Queue[RunSpec | None] = queue.Queue()
        self.current: tuple[int, threading.Event] | None = None

    def send(self, message: tuple[Any, ...]) -> None:
        assert self.conn is not None  # a worker without a pipe overrides send
        with self.send_lock:
            self.conn.send(message)

    def control(self) -> None:
        """Reads the server's messages; exits the process when the server is gone."""
        assert self.conn is not None
        while True:
            try:
                message = self.conn.recv()
            except (EOFError, OSError):
                os._exit(3)
            if message[0] == "run":
                self.runs.put(message[1])
            elif message[0] == "cancel":
                current = self.current
                if current is not None and current[0] == message[1]:
                    current[1].set()
            elif message[0] == "exit":
                current = self.current
                if current is not None:
                    current[1].set()
                self.runs.put(None)

    def run_one(self, spec: RunSpec, solve_document: Any) -> None:
        run_id = spec.id
        cancel = threading.Event()
        self.current = (run_id, cancel)
        config = spec.config
        table = SQLiteFeasibility(
            spec.phi_base,
            base_samples=[(k, Sample(i, o, p)) for k, i, o, p in spec.samples_base],
        )
        batcher = None
        if config.record_events:
            batcher = EventBatcher(
                self.send,
                run_id,
                float(self.settings.get("event_flush_interval", 0.02)),
                int(self.settings.get("event_batch_size", 500)),
                rate=float(self.settings.get("event_rate", 10_000.0)),
                burst=float(self.settings.get("event_burst", 20_000.0)),
                conn=self.conn,
                conn_lock=self.send_lock,
            )
        out: dict[str, Any]
        t0, cpu0 = time.perf_counter(), time.thread_time()
        try:
            result, solution = solve_document(
                spec.document,
                config.lazy_config(),
                seed=spec.seed,
                time_limit=spec.time_limit,
                cancel=cancel,
                on_event=batcher,
                feasibility=table,
            )
            planner_seconds = time.perf_counter() - t0
            status = {"solved": "solved", "cancelled": "cancelled"}.get(result.status, "failed")
            message = result.message or {
                "solved": "solved",
                "cancelled": "cancelled",
                "deadline": "time limit reached",
                "no_skeleton": "search exhausted: no skeleton left",
                "max_skeletons": "skeleton limit reached",
            }.get(result.status, result.status)
            if cancel.is_set() and status != "solved":
                status = "cancelled"
            out = {
                "status": status,
                "result_status": result.status,
                "message": message,
                "planner_seconds": planner_seconds,
                "stats": dataclasses.asdict(result.stats),
                "plan": solution,
            }
        except (
            Exception
        ) as exc:  # a bad document or a domain error: the run fails, the worker lives
            out = {
                "status": "failed",
                "result_status": "error",
                "message": f"{type(exc).__name__}: {exc}",
                "planner_seconds": time.perf_counter() - t0,
                "stats": None,
                "plan": None,
                "traceback": traceback.format_exc(limit=20),
            }
        finally:
            if batcher is not None:
                batcher.close()
        out["phi"] = list(table.items())
        out["phi_delta"] = table.delta()
        out["samples"] = [(k, s.inputs, s.outputs, s.in_plan) for k, s in table.samples()]
        out["events_sent"] = batcher.sent if batcher is not None else 0
        if out.get("stats") is not None:
            # the planner thread's CPU time: its share of the machine, unlike planner_seconds
            out["stats"]["planner_cpu_seconds"] = time.thread_time() - cpu0
        if batcher is not None and out.get("stats") is not None:
            out["stats"]["events_dropped"] = batcher.dropped
        self.current = None
        self.send(("done", run_id, out))


def _warm_up() -> None:
    """Import what every run needs before saying ready, so a run's clock measures planning:
    the skeleton search (which loads the numba kernels of the heuristics), the installed
    domains, and the solver configuration's model (a ``RunSpec`` carries one)."""
    import importlib

    from lazytamp.domains.registry import domain_modules

    for module in ("lazytamp.planner.lazy.skeleton", "lazytamp.server.models", *domain_modules()):
        try:
            importlib.import_module(module)
        except ImportError:
            pass


def _freeze_startup() -> None:
    """Move every object that exists now -- the imported planner and domains, and whatever the
    forkserver process left in the young generations -- to the collector's permanent
    generation, so that the young collections during a run (one every few hundred
    allocations) traverse only what the run itself allocated.  Without it they kept walking
    the inherited objects: ~10 % of a 16 ms run on pickplace2d, more with a listener (its
    batched events survive into the older generations).  O(1); nothing is collected."""
    gc.freeze()


def _lower_priority(niceness: int) -> None:
    """Plan at ``niceness`` below the server's CPU priority (relative to the process's own, so a
    server started with ``nice`` keeps its workers below it).  Where the system refuses, the
    worker plans at the server's priority."""
    if niceness > 0:
        try:
            os.nice(niceness)
        except OSError:
            pass


def worker_main(conn: Connection, settings: dict[str, Any]) -> None:
    """Entry point of a worker process (multiprocessing target)."""
    _die_with_parent()
    _lower_priority(int(settings.get("niceness", 0)))
    worker = _Worker(conn, settings)
    threading.Thread(target=worker.control, name="control", daemon=True).start()
    try:
        from lazytamp.domains.solve import solve_document

        _warm_up()
    except Exception as exc:
        worker.send(("fatal", f"cannot import the planner: {type(exc).__name__}: {exc}"))
        return
    _freeze_startup()
    worker.send(("ready", os.getpid()))
    for _ in range(max(1, int(settings.get("runs_per_process", 1)))):
        spec = worker.runs.get()
        if spec is None:
            break
        worker.run_one(spec, solve_document)
        if gc.isenabled() and gc.get_freeze_count() == 0:
            # a long run froze and unfroze (planner.lazy.algorithm.GCFreezer): collect what it left, then
            # freeze the survivors again for the next run (only after such long runs)
            gc.collect()
            _freeze_startup()
    with worker.send_lock:
        conn.close()
