"""The workbench's queries: plain functions over a ``sqlite3.Connection`` (no ORM).

Functions that write expect to be called inside a transaction (``Database.write()``);
they never commit themselves, so a caller can group several into one atomic step (for
instance a run's last events, its result and the merge of its Φ into the scene's).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sqlite3
import statistics
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, cast

import pydantic_core

from lazytamp.db.schema import TERMINAL_STATUSES
from lazytamp.planner.lazy.replay import SAMPLES_PER_KEY, Sample, merge_samples

# ---------------------------------------------------------------- helpers


def finite(value: Any) -> Any:
    """JSON-safe copy: non-finite floats become None (JSON has no Infinity), tuples lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value


def _default(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, set | frozenset):
        return sorted(value, key=str)
    return str(value)


def dumps(value: Any) -> str:
    """Compact JSON; non-finite floats become null (checked only when the fast path shows one)."""
    text = json.dumps(value, separators=(",", ":"), default=_default)
    if "Infinity" in text or "NaN" in text:
        text = json.dumps(finite(json.loads(text)), separators=(",", ":"), allow_nan=False)
    return text


def event_dict(event: Any) -> dict[str, Any]:
    """A planner event (planner/events.py) as a plain dict: ``to_dict()`` without its deep copy."""
    if isinstance(event, dict):
        return event
    try:
        d = dict(vars(event))
    except TypeError:
        return cast(dict[str, Any], event.to_dict())
    d["kind"] = event.kind
    return d


def _loads(text: str | None) -> Any:
    return None if text is None else json.loads(text)


def scene_key(domain: str, scene: dict[str, Any]) -> str:
    """Identity of a scene for the per-scene Φ: a hash of the domain and the canonical scene JSON."""
    canonical = json.dumps([domain, scene], sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(canonical.encode()).hexdigest()[:32]


# ---------------------------------------------------------------- problems

_PROBLEM_SUMMARY = "id, name, domain, family, split, seed, scene_key, created"


def insert_problem(conn: sqlite3.Connection, document: dict[str, Any]) -> int:
    """Store a validated problem document; returns its id."""
    cur = conn.execute(
        "INSERT INTO problems (name, domain, family, split, seed, scene_key, document, created)"
        " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        (
            document.get("name", "problem"),
            document["domain"],
            document.get("family"),
            document.get("split"),
            document.get("seed"),
            scene_key(document["domain"], document.get("scene", {})),
            dumps(document),
            time.time(),
        ),
    )
    return _lastrowid(cur)


def list_problems(
    conn: sqlite3.Connection,
    *,
    family: str | None = None,
    split: str | None = None,
    domain: str | None = None,
    limit: int = 100,
    offset: int = 0,
    with_documents: bool = False,
) -> tuple[list[dict[str, Any]], int]:
    """A page of problems (and how many match); ``with_documents``: each row's ``document``
    as its stored JSON text."""
    where, params = _where(family=family, split=split, domain=domain)
    total = conn.execute(f"SELECT count(*) FROM problems{where}", params).fetchone()[0]
    columns = f"{_PROBLEM_SUMMARY}, document" if with_documents else _PROBLEM_SUMMARY
    rows = conn.execute(
        f"SELECT {columns} FROM problems{where} ORDER BY id LIMIT ? OFFSET ?",
        [*params, limit, offset],
    ).fetchall()
    return [dict(r) for r in rows], int(total)


def get_problem(conn: sqlite3.Connection, problem_id: int) -> dict[str, Any] | None:
    row = conn.execute(
        f"SELECT {_PROBLEM_SUMMARY}, document FROM problems WHERE id = ?", (problem_id,)
    ).fetchone()
    if row is None:
        return None
    out = dict(row)
    out["document"] = json.loads(out["document"])
    return out


def existing_problem_ids(conn: sqlite3.Connection, ids: Iterable[int]) -> set[int]:
    ids = list(set(ids))
    found: set[int] = set()
    for i in range(0, len(ids), 500):
        chunk = ids[i : i + 500]
        marks = ",".join("?" * len(chunk))
        found.update(
            r[0] for r in conn.execute(f"SELECT id FROM problems WHERE id IN ({marks})", chunk)
        )
    return found


def active_runs_of_problem(conn: sqlite3.Connection, problem_id: int) -> int:
    return int(
        conn.execute(
            "SELECT count(*) FROM runs WHERE problem_id = ? AND status IN ('queued', 'running')",
            (problem_id,),
        ).fetchone()[0]
    )


def runs_of_problem(conn: sqlite3.Connection, problem_id: int) -> int:
    """How many runs (of any status) were made on the problem."""
    return int(
        conn.execute("SELECT count(*) FROM runs WHERE problem_id = ?", (problem_id,)).fetchone()[0]
    )


def edit_problem(conn: sqlite3.Connection, problem_id: int, document: dict[str, Any]) -> int | None:
    """Store an edit of problem ``problem_id`` (a validated document); the id that holds it,
    None when there is no such problem.  A problem no run was made on is changed in place; one
    with runs keeps the document its runs were made on (their events, plans, trees and Φ
    rows stay true to it), and the edit becomes a new problem, as "save as new" would."""
    if conn.execute("SELECT 1 FROM problems WHERE id = ?", (problem_id,)).fetchone() is None:
        return None
    if runs_of_problem(conn, problem_id):
        return insert_problem(conn, document)
    conn.execute(
        "UPDATE problems SET name = ?, domain = ?, family = ?, split = ?, seed = ?,"
        " scene_key = ?, document = ? WHERE id = ?",
        (
            document.get("name", "problem"),
            document["domain"],
            document.get("family"),
            document.get("split"),
            document.get("seed"),
            scene_key(document["domain"], document.get("scene", {})),
            dumps(document),
            problem_id,
        ),
    )
    return problem_id


def delete_problem(conn: sqlite3.Connection, problem_id: int) -> bool:
    """Delete a problem and (by cascade) its finished runs, their events, trees and Φ rows."""
    return conn.execute("DELETE FROM problems WHERE id = ?", (problem_id,)).rowcount > 0


# ---------------------------------------------------------------- batches and runs


def create_batch(
    conn: sqlite3.Connection,
    runs: Sequence[tuple[int, str, int]],
    time_limit: float,
) -> tuple[int, list[int]]:
    """One batch of queued runs, each (problem id, solver configuration as JSON text, seed).

    The configuration is stored as given: the server validated it and wrote its JSON."""
    now = time.time()
    batch_id = _lastrowid(
        conn.execute(
            "INSERT INTO batches (created, time_limit, size) VALUES (?, ?, ?)",
            (now, time_limit, len(runs)),
        )
    )
    ids = []
    for problem_id, config_json, seed in runs:
        cur = conn.execute(
            "INSERT INTO runs (batch_id, problem_id, config, seed, time_limit, status, created)"
            " VALUES (?, ?, ?, ?, ?, 'queued', ?)",
            (batch_id, problem_id, config_json, seed, time_limit, now),
        )
        ids.append(_lastrowid(cur))
    return batch_id, ids


_RUN_COLUMNS = (
    "id, batch_id, problem_id, config, seed, time_limit, status, result_status, message,"
    " created, started, finished, planner_seconds, wall_seconds, stats, attempts,"
    " interruptions, cancel_requested, worker_pid"
)


def _run_dict(row: sqlite3.Row, loads: Callable[[str], Any] = json.loads) -> dict[str, Any]:
    """A run's row with its stored JSON columns parsed by ``loads``."""
    out = dict(row)
    for name in ("config", "stats", "plan"):
        if name in out:
            text = out[name]
            out[name] = None if text is None else loads(text)
    out["cancel_requested"] = bool(out.get("cancel_requested"))
    return out


def _run_page(
    conn: sqlite3.Connection,
    *,
    status: str | None,
    batch: int | None,
    problem: int | None,
    limit: int,
    offset: int,
    descending: bool,
    columns: str = _RUN_COLUMNS,
) -> tuple[list[sqlite3.Row], int]:
    where, params = _where(status=status, batch_id=batch, problem_id=problem)
    total = conn.execute(f"SELECT count(*) FROM runs{where}", params).fetchone()[0]
    order = "DESC" if descending else "ASC"
    rows = conn.execute(
        f"SELECT {columns} FROM runs{where} ORDER BY id {order} LIMIT ? OFFSET ?",
        [*params, limit, offset],
    ).fetchall()
    return rows, int(total)


def list_runs(
    conn: sqlite3.Connection,
    *,
    status: str | None = None,
    batch: int | None = None,
    problem: int | None = None,
    limit: int = 100,
    offset: int = 0,
    descending: bool = False,
) -> tuple[list[dict[str, Any]], int]:
    """A page of runs by id (newest first with ``descending``) and the number matching."""
    rows, total = _run_page(
        conn,
        status=status,
        batch=batch,
        problem=problem,
        limit=limit,
        offset=offset,
        descending=descending,
    )
    return [_run_dict(r) for r in rows], total


class RunJSONCache:
    """The JSON of finished runs as ``list_runs_json`` wrote them, by run id: a finished run's
    row no longer changes (ids are never reused), so a page of finished runs is written once.
    An entry is used only while the row's status, finish time, attempts and interruptions
    are those it was written from (a run requeued after an interruption is written again).
    At most ``size`` runs, least recently used first out; shared by the request threads."""

    def __init__(self, size: int = 20_000) -> None:
        self.size = size
        self._entries: OrderedDict[int, tuple[tuple[Any, ...], bytes]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, run_id: int, version: tuple[Any, ...]) -> bytes | None:
        with self._lock:
            entry = self._entries.get(run_id)
            if entry is None or entry[0] != version:
                return None
            self._entries.move_to_end(run_id)
            return entry[1]

    def put(self, run_id: int, version: tuple[Any, ...], text: bytes) -> None:
        with self._lock:
            self._entries[run_id] = (version, text)
            self._entries.move_to_end(run_id)
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)

    def __len__(self) -> int:
        return len(self._entries)


def _run_json(row: sqlite3.Row) -> bytes:
    """One run of a page as JSON: its stored configuration and statistics parsed, written by
    pydantic-core (Rust; ``json`` took three times as long), non-finite floats as null."""
    run = _run_dict(row, loads=pydantic_core.from_json)
    return pydantic_core.to_json(run, inf_nan_mode="null")


def list_runs_json(
    conn: sqlite3.Connection,
    *,
    status: str | None = None,
    batch: int | None = None,
    problem: int | None = None,
    limit: int = 100,
    offset: int = 0,
    descending: bool = False,
    cache: RunJSONCache | None = None,
) -> bytes:
    """``{"runs": [...], "total": N}`` of ``list_runs`` as JSON, each run written by
    ``_run_json`` or, when finished and in ``cache``, taken from it.  With a cache, the page is
    first read as ids and versions only, and whole rows only for the runs not kept (in one
    read transaction: one snapshot of the store)."""

    def read(columns: str) -> tuple[list[sqlite3.Row], int]:
        return _run_page(
            conn,
            status=status,
            batch=batch,
            problem=problem,
            limit=limit,
            offset=offset,
            descending=descending,
            columns=columns,
        )

    if cache is None:
        rows, total = read(_RUN_COLUMNS)
        return _page_json([_run_json(row) for row in rows], total)
    conn.execute("BEGIN")
    try:
        heads, total = read(_VERSION_COLUMNS)
        parts: list[bytes | None] = []
        missing: list[int] = []
        for head in heads:
            run_id, run_status = head[0], head[1]
            text = cache.get(run_id, tuple(head[1:])) if run_status in TERMINAL_STATUSES else None
            parts.append(text)
            if text is None:
                missing.append(run_id)
        if missing:
            marks = ",".join("?" * len(missing))
            rows = conn.execute(
                f"SELECT {_RUN_COLUMNS} FROM runs WHERE id IN ({marks})", missing
            ).fetchall()
            written = {row["id"]: _run_json(row) for row in rows}
    finally:
        conn.execute("COMMIT")
    for i, head in enumerate(heads):
        if parts[i] is None:
            parts[i] = text = written[head[0]]
            if head[1] in TERMINAL_STATUSES:
                cache.put(head[0], tuple(head[1:]), text)
    return _page_json([p for p in parts if p is not None], total)


# what tells a kept run's JSON from its row (RunJSONCache): a finished run changes no more, but a
# run queued again after an interruption finishes anew
_VERSION_COLUMNS = "id, status, finished, attempts, interruptions"


def _page_json(parts: list[bytes], total: int) -> bytes:
    return b'{"runs":[' + b",".join(parts) + b'],"total":' + str(total).encode() + b"}"


def get_run(conn: sqlite3.Connection, run_id: int) -> dict[str, Any] | None:
    row = conn.execute(f"SELECT {_RUN_COLUMNS}, plan FROM runs WHERE id = ?", (run_id,)).fetchone()
    return None if row is None else _run_dict(row)


def run_status(conn: sqlite3.Connection, run_id: int) -> str | None:
    row = conn.execute("SELECT status FROM runs WHERE id = ?", (run_id,)).fetchone()
    return None if row is None else str(row[0])


@dataclasses.dataclass(frozen=True)
class ClaimedRun:
    """A run taken from the queue: what its worker needs, the configuration as stored (JSON)."""

    id: int
    config_json: str
    seed: int
    time_limit: float
    document: dict[str, Any]
    scene_key: str


def claim_next_run(conn: sqlite3.Connection, worker_pid: int | None = None) -> ClaimedRun | None:
    """Take the oldest queued run: mark it running (by the worker process ``worker_pid``) and
    clear what an earlier attempt left.

    Returns the run with its problem's document and scene key, or None when the queue is empty.
    """
    row = conn.execute(
        "SELECT r.id, r.config, r.seed, r.time_limit, p.document, p.scene_key"
        " FROM runs r JOIN problems p ON p.id = r.problem_id"
        " WHERE r.status = 'queued' ORDER BY r.id LIMIT 1"
    ).fetchone()
    if row is None:
        return None
    run_id = int(row["id"])
    for table in ("events", "nodes", "phi_run"):
        conn.execute(f"DELETE FROM {table} WHERE run_id = ?", (run_id,))
    conn.execute(
        "UPDATE runs SET status = 'running', started = ?, finished = NULL, attempts = attempts + 1,"
        " result_status = NULL, message = NULL, worker_pid = ? WHERE id = ?",
        (time.time(), worker_pid, run_id),
    )
    return ClaimedRun(
        id=run_id,
        config_json=str(row["config"]),
        seed=int(row["seed"]),
        time_limit=float(row["time_limit"]),
        document=json.loads(row["document"]),
        scene_key=str(row["scene_key"]),
    )


def cancel_requested(conn: sqlite3.Connection, run_id: int) -> bool:
    """Whether a cancel of the run was requested (False for an unknown run)."""
    row = conn.execute("SELECT cancel_requested FROM runs WHERE id = ?", (run_id,)).fetchone()
    return row is not None and bool(row[0])


def request_cancel(conn: sqlite3.Connection, run_id: int) -> str | None:
    """Cancel a run: a queued run is cancelled at once; a running one is flagged for its worker.

    Returns the run's status after the call (None for an unknown run).
    """
    status = run_status(conn, run_id)
    if status == "queued":
        conn.execute(
            "UPDATE runs SET status = 'cancelled', cancel_requested = 1, finished = ?,"
            " message = 'cancelled before it started' WHERE id = ?",
            (time.time(), run_id),
        )
        return "cancelled"
    if status == "running":
        conn.execute("UPDATE runs SET cancel_requested = 1 WHERE id = ?", (run_id,))
    return status


def finish_run(
    conn: sqlite3.Connection,
    run_id: int,
    *,
    status: str,
    message: str,
    result_status: str | None = None,
    planner_seconds: float | None = None,
    stats: dict[str, Any] | None = None,
    plan: Any = None,
) -> bool:
    """Record a run's end; only a running run can finish (returns False otherwise)."""
    now = time.time()
    cur = conn.execute(
        "UPDATE runs SET status = ?, message = ?, result_status = ?, planner_seconds = ?,"
        " stats = ?, plan = ?, finished = ?, wall_seconds = ? - started"
        " WHERE id = ? AND status = 'running'",
        (
            status,
            message,
            result_status,
            planner_seconds,
            None if stats is None else dumps(stats),
            None if plan is None else dumps(plan),
            now,
            now,
            run_id,
        ),
    )
    return cur.rowcount > 0


def recover_interrupted(
    conn: sqlite3.Connection, max_requeues: int, *, graceful: bool = False
) -> tuple[list[int], list[int]]:
    """Runs left ``running`` by a killed server become ``interrupted``; those interrupted fewer
    than ``max_requeues`` times are queued again.  Returns (requeued ids, interrupted ids).

    ``graceful``: the server is stopping on purpose (Ctrl-C, SIGTERM) and its workers were
    stopped by it, so its running runs are queued again without spending their requeue
    budget (that budget guards against a run that keeps killing the server).
    """
    rows = conn.execute(
        "SELECT id, interruptions, cancel_requested FROM runs WHERE status = 'running'"
    ).fetchall()
    requeued, interrupted = [], []
    now = time.time()
    for row in rows:
        if row["cancel_requested"]:
            conn.execute(
                "UPDATE runs SET status = 'cancelled', finished = ?,"
                " message = 'cancelled (the server stopped while it was running)' WHERE id = ?",
                (now, row["id"]),
            )
            continue
        n = int(row["interruptions"]) + (0 if graceful else 1)
        if graceful or n <= max_requeues:
            message = (
                "the server stopped while it was running; queued again"
                if graceful
                else f"interrupted by a server stop ({n}x); queued again"
            )
            conn.execute(
                "UPDATE runs SET status = 'queued', interruptions = ?, message = ? WHERE id = ?",
                (n, message, row["id"]),
            )
            requeued.append(int(row["id"]))
        else:
            conn.execute(
                "UPDATE runs SET status = 'interrupted', interruptions = ?, finished = ?,"
                " message = ? WHERE id = ?",
                (n, now, f"interrupted by a server stop ({n}x); not queued again", row["id"]),
            )
            interrupted.append(int(row["id"]))
    return requeued, interrupted


def requeue_lost_run(
    conn: sqlite3.Connection, run_id: int, max_requeues: int, reason: str
) -> str | None:
    """A running run whose worker died with its machine (not killed by the server): queued
    again when interrupted fewer than ``max_requeues`` times so far, else ``interrupted``;
    ``cancelled`` when a cancel was requested.  Returns the run's status after the call."""
    row = conn.execute(
        "SELECT status, interruptions, cancel_requested FROM runs WHERE id = ?", (run_id,)
    ).fetchone()
    if row is None or row["status"] != "running":
        return None if row is None else str(row["status"])
    now = time.time()
    if row["cancel_requested"]:
        conn.execute(
            "UPDATE runs SET status = 'cancelled', finished = ?, message = ? WHERE id = ?",
            (now, f"cancelled ({reason})", run_id),
        )
        return "cancelled"
    n = int(row["interruptions"]) + 1
    if n <= max_requeues:
        conn.execute(
            "UPDATE runs SET status = 'queued', interruptions = ?, message = ? WHERE id = ?",
            (n, f"{reason} ({n}x); queued again", run_id),
        )
        return "queued"
    conn.execute(
        "UPDATE runs SET status = 'interrupted', interruptions = ?, finished = ?, message = ?"
        " WHERE id = ?",
        (n, now, f"{reason} ({n}x); not queued again", run_id),
    )
    return "interrupted"


def batch_summary(conn: sqlite3.Connection, batch_id: int) -> dict[str, Any] | None:
    batch = conn.execute("SELECT * FROM batches WHERE id = ?", (batch_id,)).fetchone()
    if batch is None:
        return None
    counts = {
        r[0]: r[1]
        for r in conn.execute(
            "SELECT status, count(*) FROM runs WHERE batch_id = ? GROUP BY status", (batch_id,)
        )
    }
    times = [
        (r[0], r[1])
        for r in conn.execute(
            "SELECT status, planner_seconds FROM runs WHERE batch_id = ?"
            " AND status IN ('solved', 'failed') AND planner_seconds IS NOT NULL",
            (batch_id,),
        )
    ]
    total = sum(counts.values())
    done = sum(counts.get(s, 0) for s in TERMINAL_STATUSES)
    solved_times = [t for s, t in times if s == "solved"]
    return {
        "id": batch_id,
        "created": batch["created"],
        "time_limit": batch["time_limit"],
        "total": total,
        "done": done,
        "finished": done == total,
        "counts": {s: counts.get(s, 0) for s in ("queued", "running", *TERMINAL_STATUSES)},
        "solved_share": (counts.get("solved", 0) / total) if total else 0.0,
        "median_seconds": statistics.median([t for _, t in times]) if times else None,
        "median_solved_seconds": statistics.median(solved_times) if solved_times else None,
    }


_STATUSES = ("queued", "running", *TERMINAL_STATUSES)  # every run status, in a run's order


def batch_exists(conn: sqlite3.Connection, batch_id: int) -> bool:
    return conn.execute("SELECT 1 FROM batches WHERE id = ?", (batch_id,)).fetchone() is not None


def list_batches(
    conn: sqlite3.Connection, *, limit: int = 100, offset: int = 0
) -> tuple[list[dict[str, Any]], int]:
    """The batches, newest first, each with its run counts per status."""
    total = conn.execute("SELECT count(*) FROM batches").fetchone()[0]
    rows = conn.execute(
        "SELECT id, created, time_limit, size FROM batches ORDER BY id DESC LIMIT ? OFFSET ?",
        (limit, offset),
    ).fetchall()
    out = {r["id"]: {**dict(r), "counts": dict.fromkeys(_STATUSES, 0), "configs": 0} for r in rows}
    marks = ",".join("?" * len(out))
    for batch_id, status, n in conn.execute(
        "SELECT batch_id, status, count(*) FROM runs"
        f" WHERE batch_id IN ({marks}) GROUP BY batch_id, status",
        list(out),
    ):
        out[batch_id]["counts"][status] = n
    for batch_id, configs in conn.execute(
        f"SELECT batch_id, count(DISTINCT config) FROM runs WHERE batch_id IN ({marks})"
        " GROUP BY batch_id",
        list(out),
    ):
        out[batch_id]["configs"] = configs
    return list(out.values()), int(total)


def batch_configs(conn: sqlite3.Connection, batch_id: int) -> list[dict[str, Any]]:
    """A batch's runs grouped by solver configuration, in the order the request gave them
    (index 0, 1, ...): each with its run counts per status and its solved runs' planner
    times, ascending (the points of a fraction-solved-within-t curve)."""
    groups: dict[str, dict[str, Any]] = {}
    for row in conn.execute(
        "SELECT config, status, planner_seconds FROM runs WHERE batch_id = ? ORDER BY id",
        (batch_id,),
    ):
        group = groups.get(row["config"])
        if group is None:
            group = groups[row["config"]] = {
                "index": len(groups),
                "config": json.loads(row["config"]),
                "total": 0,
                "counts": dict.fromkeys(_STATUSES, 0),
                "solved_seconds": [],
            }
        group["total"] += 1
        group["counts"][row["status"]] += 1
        if row["status"] == "solved" and row["planner_seconds"] is not None:
            group["solved_seconds"].append(row["planner_seconds"])
    for group in groups.values():
        group["solved_seconds"].sort()
    return list(groups.values())


BATCH_CSV_COLUMNS = (
    "run",
    "problem",
    "problem_name",
    "family",
    "split",
    "config_index",
    "config",
    "seed",
    "status",
    "result_status",
    "planner_seconds",
    "wall_seconds",
    "expansions",
    "skeletons",
    "stream_evaluations",
    "message",
)


def batch_run_rows(conn: sqlite3.Connection, batch_id: int) -> list[tuple[Any, ...]]:
    """A batch's runs as rows of ``BATCH_CSV_COLUMNS`` (the configuration as its JSON and its
    index in ``batch_configs``' order), by run id."""
    index: dict[str, int] = {}
    out = []
    for row in conn.execute(
        "SELECT r.id, r.problem_id, p.name, p.family, p.split, r.config, r.seed, r.status,"
        " r.result_status, r.planner_seconds, r.wall_seconds, r.stats, r.message"
        " FROM runs r JOIN problems p ON p.id = r.problem_id WHERE r.batch_id = ? ORDER BY r.id",
        (batch_id,),
    ):
        stats = _loads(row["stats"]) or {}
        config = row["config"]
        out.append(
            (
                row["id"],
                row["problem_id"],
                row["name"],
                row["family"],
                row["split"],
                index.setdefault(config, len(index)),
                config,
                row["seed"],
                row["status"],
                row["result_status"],
                row["planner_seconds"],
                row["wall_seconds"],
                stats.get("expansions"),
                stats.get("skeletons"),
                stats.get("stream_evaluations"),
                row["message"],
            )
        )
    return out


# ---------------------------------------------------------------- events and the search tree


EventRow = tuple[str, float, str]
"""An event as stored: its kind, its time ``t`` and its JSON payload."""


def insert_events(
    conn: sqlite3.Connection, run_id: int, first_seq: int, events: Sequence[dict[str, Any]]
) -> list[tuple[int, str, str]]:
    """Store a batch of planner events (``Event.to_dict()``) with sequence numbers from
    ``first_seq``, and apply them to the run's search tree.  Returns (seq, kind, JSON) per event."""
    rows = [(str(e.get("kind", "event")), float(e.get("t") or 0.0), dumps(e)) for e in events]
    stored = insert_event_rows(conn, run_id, first_seq, rows)
    apply_tree_events(conn, run_id, events)
    return stored


def insert_event_rows(
    conn: sqlite3.Connection, run_id: int, first_seq: int, rows: Sequence[EventRow]
) -> list[tuple[int, str, str]]:
    """Store event rows as they are (the tree is not touched) with sequence numbers from
    ``first_seq``.  Returns (seq, kind, JSON) per row."""
    conn.executemany(
        "INSERT INTO events (run_id, seq, kind, t, payload) VALUES (?, ?, ?, ?, ?)",
        [(run_id, first_seq + i, k, t, p) for i, (k, t, p) in enumerate(rows)],
    )
    return [(first_seq + i, k, p) for i, (k, _, p) in enumerate(rows)]


def apply_tree_events(
    conn: sqlite3.Connection, run_id: int, events: Iterable[dict[str, Any]]
) -> None:
    """Search-tree nodes from node_expanded / skeleton_found / refinement_failed / solved events.

    A node is ``expanded`` when first seen; ``skeleton`` when its action sequence is a found
    skeleton (the search returns a goal node without expanding it, so a skeleton's node is often
    first seen here: its parent is then found by its actions, ``skeleton_parent``); ``failed``
    when that skeleton's refinement failed; ``refined`` when it was refined into the solution.
    Re-expansions (LAZY reruns the search over the kept tree) update the priority with the
    latest value, computed from the updated Φ.
    """
    skeleton_node: dict[int, int] = {}
    for e in events:
        kind = e.get("kind")
        if kind == "node_expanded":
            conn.execute(
                "INSERT INTO nodes (run_id, node_id, parent_id, action, depth, priority, children,"
                " status) VALUES (?, ?, ?, ?, ?, ?, ?, 'expanded')"
                " ON CONFLICT (run_id, node_id) DO UPDATE SET priority = excluded.priority,"
                " children = excluded.children, parent_id = excluded.parent_id,"
                " action = excluded.action, depth = excluded.depth",
                (
                    run_id,
                    e["node_id"],
                    e.get("parent_id"),
                    e.get("action"),
                    e.get("depth", 0),
                    e.get("priority"),
                    e.get("children"),
                ),
            )
        elif kind == "skeleton_found":
            actions = e.get("actions") or []
            skeleton_node[e["skeleton_id"]] = e["node_id"]
            conn.execute(
                "INSERT INTO nodes (run_id, node_id, parent_id, action, depth, status, skeleton_id)"
                " VALUES (?, ?, ?, ?, ?, 'skeleton', ?)"
                " ON CONFLICT (run_id, node_id) DO UPDATE SET status = 'skeleton',"
                " skeleton_id = excluded.skeleton_id",
                (
                    run_id,
                    e["node_id"],
                    skeleton_parent(conn, run_id, actions),
                    actions[-1] if actions else None,
                    len(actions),
                    e["skeleton_id"],
                ),
            )
        elif kind in ("refinement_failed", "solved"):
            status = "failed" if kind == "refinement_failed" else "refined"
            sid = e.get("skeleton_id")
            if sid in skeleton_node:
                conn.execute(
                    "UPDATE nodes SET status = ? WHERE run_id = ? AND node_id = ?",
                    (status, run_id, skeleton_node[sid]),
                )
            else:
                conn.execute(
                    "UPDATE nodes SET status = ? WHERE run_id = ? AND skeleton_id = ?",
                    (status, run_id, sid),
                )


def events_since(
    conn: sqlite3.Connection, run_id: int, since: int = 0, limit: int = 1000
) -> list[tuple[int, str, str]]:
    """Stored events with seq >= since, oldest first: (seq, kind, JSON payload)."""
    return [
        (int(r[0]), str(r[1]), str(r[2]))
        for r in conn.execute(
            "SELECT seq, kind, payload FROM events WHERE run_id = ? AND seq >= ?"
            " ORDER BY seq LIMIT ?",
            (run_id, since, limit),
        )
    ]


def next_event_seq(conn: sqlite3.Connection, run_id: int) -> int:
    """The sequence number after the run's last stored event (0 without any)."""
    row = conn.execute(
        "SELECT coalesce(max(seq) + 1, 0) FROM events WHERE run_id = ?", (run_id,)
    ).fetchone()
    return int(row[0])


def count_events(conn: sqlite3.Connection, run_id: int) -> int:
    return int(
        conn.execute("SELECT count(*) FROM events WHERE run_id = ?", (run_id,)).fetchone()[0]
    )


_NODE_COLUMNS = "node_id, parent_id, action, depth, priority, children, status, skeleton_id"


def tree_nodes(
    conn: sqlite3.Connection, run_id: int, *, limit: int = 1000, offset: int = 0
) -> tuple[list[dict[str, Any]], int]:
    total = conn.execute("SELECT count(*) FROM nodes WHERE run_id = ?", (run_id,)).fetchone()[0]
    rows = conn.execute(
        f"SELECT {_NODE_COLUMNS} FROM nodes WHERE run_id = ? ORDER BY node_id LIMIT ? OFFSET ?",
        (run_id, limit, offset),
    ).fetchall()
    return [dict(r) for r in rows], int(total)


def nested_tree(
    conn: sqlite3.Connection, run_id: int, max_depth: int, max_nodes: int = 5000
) -> list[dict[str, Any]]:
    """The tree as nested nodes (``children_nodes``) from the roots down to ``max_depth``.

    Roots are nodes without a known parent.  At most ``max_nodes`` nodes are returned; a node
    whose children were cut off by either bound has ``truncated: true``.
    """
    rows = [
        dict(r)
        for r in conn.execute(
            f"SELECT {_NODE_COLUMNS} FROM nodes WHERE run_id = ? AND depth <= ? ORDER BY node_id",
            (run_id, max_depth + 1),
        )
    ]
    by_parent: dict[int | None, list[dict[str, Any]]] = {}
    ids = {r["node_id"] for r in rows}
    for r in rows:
        parent = r["parent_id"] if r["parent_id"] in ids else None
        by_parent.setdefault(parent, []).append(r)
    budget = [max_nodes]

    def build(node: dict[str, Any], level: int) -> dict[str, Any]:
        budget[0] -= 1
        kids = by_parent.get(node["node_id"], [])
        out = dict(node)
        if level >= max_depth or budget[0] <= 0:
            out["children_nodes"] = []
            out["truncated"] = bool(kids)
            return out
        children = []
        for k in kids:
            if budget[0] <= 0:
                break
            children.append(build(k, level + 1))
        out["children_nodes"] = children
        out["truncated"] = len(children) < len(kids)
        return out

    roots = []
    for r in by_parent.get(None, []):
        if budget[0] <= 0:
            break
        if r["depth"] <= max_depth:
            roots.append(build(r, r["depth"]))
    return roots


# ---------------------------------------------------------------- browsing the search tree

_CHILD_COUNT = (
    "(SELECT count(*) FROM nodes c WHERE c.run_id = n.run_id AND c.parent_id = n.node_id)"
    " AS stored_children"
)
_NODE_COLUMNS_N = ", ".join(f"n.{c.strip()}" for c in _NODE_COLUMNS.split(","))


def skeleton_parent(conn: sqlite3.Connection, run_id: int, actions: Sequence[str]) -> int | None:
    """The stored node whose action sequence from the root is ``actions[:-1]`` (the parent of
    a skeleton's node), or None when the root or a node on the way is not stored."""
    if not actions:
        return None
    row = conn.execute(
        "SELECT node_id FROM nodes WHERE run_id = ? AND parent_id IS NULL AND depth = 0"
        " ORDER BY node_id LIMIT 1",
        (run_id,),
    ).fetchone()
    for action in actions[:-1]:
        if row is None:
            return None
        row = conn.execute(
            "SELECT node_id FROM nodes WHERE run_id = ? AND parent_id = ? AND action = ?"
            " ORDER BY node_id LIMIT 1",
            (run_id, row[0], action),
        ).fetchone()
    return None if row is None else int(row[0])


def tree_children(
    conn: sqlite3.Connection,
    run_id: int,
    parent: int | None,
    *,
    limit: int = 100,
    offset: int = 0,
) -> tuple[list[dict[str, Any]], int]:
    """One page of the children of ``parent`` (the roots, nodes without a parent, for None), in
    the order they were made, each with ``stored_children`` (how many of its children are
    stored); and how many children there are in all."""
    cond = "n.parent_id IS NULL" if parent is None else "n.parent_id = ?"
    params: list[Any] = [run_id] if parent is None else [run_id, parent]
    total = conn.execute(
        f"SELECT count(*) FROM nodes n WHERE n.run_id = ? AND {cond}", params
    ).fetchone()[0]
    rows = conn.execute(
        f"SELECT {_NODE_COLUMNS_N}, {_CHILD_COUNT} FROM nodes n WHERE n.run_id = ? AND {cond}"
        " ORDER BY n.node_id LIMIT ? OFFSET ?",
        [*params, limit, offset],
    ).fetchall()
    return [dict(r) for r in rows], int(total)


def tree_skeletons(
    conn: sqlite3.Connection, run_id: int, *, limit: int = 100, offset: int = 0
) -> tuple[list[dict[str, Any]], int]:
    """One page of the nodes where a skeleton ended, in the order the skeletons were found."""
    total = conn.execute(
        "SELECT count(*) FROM nodes WHERE run_id = ? AND skeleton_id IS NOT NULL", (run_id,)
    ).fetchone()[0]
    rows = conn.execute(
        f"SELECT {_NODE_COLUMNS_N}, {_CHILD_COUNT} FROM nodes n"
        " WHERE n.run_id = ? AND n.skeleton_id IS NOT NULL ORDER BY n.skeleton_id LIMIT ? OFFSET ?",
        (run_id, limit, offset),
    ).fetchall()
    return [dict(r) for r in rows], int(total)


def tree_node(conn: sqlite3.Connection, run_id: int, node_id: int) -> dict[str, Any] | None:
    """One stored node with ``stored_children``; None when the run has no such node."""
    row = conn.execute(
        f"SELECT {_NODE_COLUMNS_N}, {_CHILD_COUNT} FROM nodes n WHERE n.run_id = ? AND n.node_id = ?",
        (run_id, node_id),
    ).fetchone()
    return None if row is None else dict(row)


def tree_path(conn: sqlite3.Connection, run_id: int, node_id: int) -> list[dict[str, Any]]:
    """The nodes from the root down to ``node_id`` (itself last), following ``parent_id``."""
    rows = conn.execute(
        "WITH RECURSIVE up (node_id, parent_id, action, depth, status, hops) AS ("
        " SELECT node_id, parent_id, action, depth, status, 0 FROM nodes"
        " WHERE run_id = ? AND node_id = ?"
        " UNION ALL SELECT n.node_id, n.parent_id, n.action, n.depth, n.status, up.hops + 1"
        " FROM nodes n JOIN up ON n.run_id = ? AND n.node_id = up.parent_id"
        " WHERE up.hops < 100000)"
        " SELECT node_id, parent_id, action, depth, status FROM up ORDER BY hops DESC",
        (run_id, node_id, run_id),
    ).fetchall()
    return [dict(r) for r in rows]


@dataclasses.dataclass
class StreamFailure:
    """The failed evaluations of one stream instance in a skeleton's refinement."""

    stream: str
    cg_key: str
    count: int
    error: str | None


@dataclasses.dataclass
class SkeletonRecord:
    """A skeleton as its events tell it: ``skeleton_found`` (its actions and CG), and how its
    refinement ended (``refined``, ``failed`` or ``pending`` while no outcome is stored)."""

    skeleton_id: int
    node_id: int
    actions: list[str]
    cg: list[dict[str, Any]]
    outcome: str = "pending"
    action_index: int | None = None  # refinement_failed: the deepest action not grounded
    action: str | None = None
    evaluations: int = 0  # stream evaluations of its refinement
    failures: list[StreamFailure] = dataclasses.field(default_factory=list)

    def failing(self) -> StreamFailure | None:
        """The stream instance where a failed refinement stopped.  Instances are evaluated in
        CG order, and a failure at an action with an earlier partial grounding lets the pass go
        on, so the failed instance latest in the CG is a dead end at the deepest action."""
        if self.outcome != "failed" or not self.failures:
            return None
        order = {inst.get("key"): i for i, inst in enumerate(self.cg)}
        return max(self.failures, key=lambda f: order.get(f.cg_key, -1))


_OUTCOME_FIELDS = (
    "seq, kind, json_extract(payload, '$.skeleton_id') AS sid,"
    " json_extract(payload, '$.stream') AS stream, json_extract(payload, '$.cg_key') AS cg_key,"
    " json_type(payload, '$.outputs') AS outputs, json_extract(payload, '$.error') AS error,"
    " json_extract(payload, '$.action_index') AS action_index,"
    " json_extract(payload, '$.action') AS action"
)


def _events_after(
    conn: sqlite3.Connection, run_id: int, seq: int, page: int
) -> Iterator[sqlite3.Row]:
    """The skeleton and refinement events after ``seq`` (``_OUTCOME_FIELDS``), read in pages."""
    while True:
        rows = conn.execute(
            f"SELECT {_OUTCOME_FIELDS} FROM events WHERE run_id = ? AND seq > ? AND kind IN"
            " ('stream_evaluated', 'refinement_failed', 'solved', 'skeleton_found')"
            " ORDER BY seq LIMIT ?",
            (run_id, seq, page),
        ).fetchall()
        yield from rows
        if len(rows) < page:
            return
        seq = int(rows[-1]["seq"])


def skeleton_record(
    conn: sqlite3.Connection, run_id: int, skeleton_id: int, page: int = 2000
) -> SkeletonRecord | None:
    """The skeleton ``skeleton_id`` of a run from its stored events; None without them.

    Its refinement's events follow its ``skeleton_found`` (refinement runs before the search
    goes on): the stream evaluations up to its ``refinement_failed`` or ``solved``."""
    found = conn.execute(
        "SELECT seq, payload FROM events WHERE run_id = ? AND kind = 'skeleton_found'"
        " AND json_extract(payload, '$.skeleton_id') = ? ORDER BY seq LIMIT 1",
        (run_id, skeleton_id),
    ).fetchone()
    if found is None:
        found = _stored_skeleton_at_node(conn, run_id, skeleton_id)
    if found is None:
        return None
    e = json.loads(found["payload"])
    rec = SkeletonRecord(skeleton_id, int(e["node_id"]), list(e.get("actions") or []), e["cg"])
    failures: dict[str, StreamFailure] = {}
    for r in _events_after(conn, run_id, int(found["seq"]), page):
        if r["kind"] == "skeleton_found" or (r["sid"] is not None and r["sid"] != skeleton_id):
            break  # the next skeleton: this one's outcome was never stored
        if r["kind"] == "stream_evaluated":
            rec.evaluations += 1
            if r["outputs"] in (None, "null"):
                f = failures.setdefault(
                    r["cg_key"], StreamFailure(r["stream"], r["cg_key"], 0, r["error"])
                )
                f.count += 1
                f.error = r["error"] or f.error
            continue
        rec.outcome = "failed" if r["kind"] == "refinement_failed" else "refined"
        rec.action_index, rec.action = r["action_index"], r["action"]
        break
    rec.failures = list(failures.values())
    return rec


def _stored_skeleton_at_node(
    conn: sqlite3.Connection, run_id: int, skeleton_id: int
) -> sqlite3.Row | None:
    """For a skeleton whose events were counted, not stored (the event budget,
    ``lazytamp.db.event_budget``): the latest stored ``skeleton_found`` at the node where it
    ended (the same action sequence, found and refined earlier), or None."""
    node = conn.execute(
        "SELECT node_id FROM nodes WHERE run_id = ? AND skeleton_id = ?", (run_id, skeleton_id)
    ).fetchone()
    if node is None:
        return None
    row: sqlite3.Row | None = conn.execute(
        "SELECT seq, payload FROM events WHERE run_id = ? AND kind = 'skeleton_found'"
        " AND json_extract(payload, '$.node_id') = ? ORDER BY seq DESC LIMIT 1",
        (run_id, node[0]),
    ).fetchone()
    return row


# ---------------------------------------------------------------- Φ (paper, "Incorporating Feedback")


def upsert_phi_run(
    conn: sqlite3.Connection, run_id: int, rows: Iterable[tuple[str, int, int]]
) -> None:
    conn.executemany(
        "INSERT INTO phi_run (run_id, key, attempts, successes) VALUES (?, ?, ?, ?)"
        " ON CONFLICT (run_id, key) DO UPDATE SET attempts = excluded.attempts,"
        " successes = excluded.successes",
        [(run_id, k, a, s) for k, a, s in rows],
    )


def record_phi_prior(
    conn: sqlite3.Connection, run_id: int, rows: Iterable[tuple[str, int, int]]
) -> None:
    """A warm run's starting Φ (key, attempts, successes): its ``phi_run`` rows start from these
    counts and keep them as the run's prior (``phi_run_deltas`` subtracts them)."""
    conn.executemany(
        "INSERT INTO phi_run (run_id, key, attempts, successes, prior_attempts, prior_successes)"
        " VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT (run_id, key) DO UPDATE SET"
        " prior_attempts = excluded.prior_attempts, prior_successes = excluded.prior_successes",
        [(run_id, k, a, s, a, s) for k, a, s in rows],
    )


def phi_run_deltas(conn: sqlite3.Connection, run_id: int) -> list[tuple[str, int, int]]:
    """What the run itself added to Φ: (key, attempts, successes) minus its prior, nonzero rows."""
    return [
        (str(r[0]), int(r[1]), int(r[2]))
        for r in conn.execute(
            "SELECT key, attempts - prior_attempts, successes - prior_successes FROM phi_run"
            " WHERE run_id = ? AND attempts > prior_attempts ORDER BY key",
            (run_id,),
        )
    ]


def phi_scene_history(conn: sqlite3.Connection, scene: str) -> list[tuple[int, str, int, int]]:
    """Every finished run's own evidence on a scene, oldest run first: (run id, key, attempts,
    successes) after its prior; the scene's Φ is their sum (for the runs still stored), and
    another prior rule (a discount of older runs, say) can be computed from them."""
    return [
        (int(r[0]), str(r[1]), int(r[2]), int(r[3]))
        for r in conn.execute(
            "SELECT f.run_id, f.key, f.attempts - f.prior_attempts, f.successes - f.prior_successes"
            " FROM phi_run f JOIN runs r ON r.id = f.run_id JOIN problems p ON p.id = r.problem_id"
            " WHERE p.scene_key = ? AND r.status NOT IN ('queued', 'running')"
            " AND f.attempts > f.prior_attempts ORDER BY f.run_id, f.key",
            (scene,),
        )
    ]


def phi_run_rows(conn: sqlite3.Connection, run_id: int) -> list[tuple[str, int, int]]:
    return [
        (str(r[0]), int(r[1]), int(r[2]))
        for r in conn.execute(
            "SELECT key, attempts, successes FROM phi_run WHERE run_id = ? ORDER BY key",
            (run_id,),
        )
    ]


def merge_phi_scene(
    conn: sqlite3.Connection, scene: str, deltas: Iterable[tuple[str, int, int]]
) -> None:
    """Add a run's own attempts / successes (not those it started from) to its scene's Φ."""
    conn.executemany(
        "INSERT INTO phi_scene (scene_key, key, attempts, successes) VALUES (?, ?, ?, ?)"
        " ON CONFLICT (scene_key, key) DO UPDATE SET attempts = attempts + excluded.attempts,"
        " successes = successes + excluded.successes",
        [(scene, k, a, s) for k, a, s in deltas if a or s],
    )


def phi_scene_samples(conn: sqlite3.Connection, scene: str) -> list[tuple[str, Sample]]:
    """A scene's kept samples (key, ``Sample``), each key's in rank order (a plan's first)."""
    return [
        (str(r[0]), Sample(str(r[1]), str(r[2]), bool(r[3])))
        for r in conn.execute(
            "SELECT key, inputs, outputs, in_plan FROM phi_scene_samples WHERE scene_key = ?"
            " ORDER BY key, rank",
            (scene,),
        )
    ]


def merge_phi_samples(
    conn: sqlite3.Connection,
    scene: str,
    samples: Iterable[tuple[str, Sample]],
    run_id: int | None = None,
    limit: int = SAMPLES_PER_KEY,
) -> None:
    """Add a run's kept samples to its scene's: per key ``merge_samples`` (plan samples first,
    the newer run's ahead, at most ``limit``), the key's rows rewritten in that order."""
    by_key: dict[str, list[Sample]] = {}
    for key, sample in samples:
        by_key.setdefault(key, []).append(sample)
    for key, newer in by_key.items():
        rows = conn.execute(
            "SELECT inputs, outputs, in_plan, run_id FROM phi_scene_samples"
            " WHERE scene_key = ? AND key = ? ORDER BY rank",
            (scene, key),
        ).fetchall()
        owner = {(str(r[0]), str(r[1])): r[3] for r in rows}
        older = [Sample(str(r[0]), str(r[1]), bool(r[2])) for r in rows]
        mine = {(s.inputs, s.outputs) for s in newer}
        merged = merge_samples(newer, older, limit)
        conn.execute("DELETE FROM phi_scene_samples WHERE scene_key = ? AND key = ?", (scene, key))
        conn.executemany(
            "INSERT INTO phi_scene_samples"
            " (scene_key, key, rank, inputs, outputs, in_plan, run_id)"
            " VALUES (?, ?, ?, ?, ?, ?, ?)",
            [
                (
                    scene,
                    key,
                    rank,
                    s.inputs,
                    s.outputs,
                    int(s.in_plan),
                    run_id if (s.inputs, s.outputs) in mine else owner.get((s.inputs, s.outputs)),
                )
                for rank, s in enumerate(merged)
            ],
        )


def run_scene_key(conn: sqlite3.Connection, run_id: int) -> str | None:
    """The scene key of a run's problem (the key of the scene's aggregated Φ)."""
    row = conn.execute(
        "SELECT p.scene_key FROM runs r JOIN problems p ON p.id = r.problem_id WHERE r.id = ?",
        (run_id,),
    ).fetchone()
    return None if row is None else str(row[0])


def phi_scene_rows(conn: sqlite3.Connection, scene: str) -> list[tuple[str, int, int]]:
    return [
        (str(r[0]), int(r[1]), int(r[2]))
        for r in conn.execute(
            "SELECT key, attempts, successes FROM phi_scene WHERE scene_key = ? ORDER BY key",
            (scene,),
        )
    ]


# ---------------------------------------------------------------- trained models


def add_model(
    conn: sqlite3.Connection,
    name: str,
    kind: str,
    path: str,
    metadata: dict[str, Any],
    status: str = "ready",
) -> int:
    """A model row (``sqlite3.IntegrityError`` when the name is taken)."""
    cur = conn.execute(
        "INSERT INTO models (name, kind, path, metadata, created, status)"
        " VALUES (?, ?, ?, ?, ?, ?)",
        (name, kind, path, dumps(metadata), time.time(), status),
    )
    return _lastrowid(cur)


def _model_row(r: sqlite3.Row) -> dict[str, Any]:
    return {**dict(r), "metadata": json.loads(r["metadata"])}


def list_models(conn: sqlite3.Connection, kind: str | None = None) -> list[dict[str, Any]]:
    where, params = _where(kind=kind)
    rows = conn.execute(f"SELECT * FROM models{where} ORDER BY id", params).fetchall()
    return [_model_row(r) for r in rows]


def get_model(conn: sqlite3.Connection, model_id: int) -> dict[str, Any] | None:
    r = conn.execute("SELECT * FROM models WHERE id = ?", (model_id,)).fetchone()
    return None if r is None else _model_row(r)


def model_by_name(conn: sqlite3.Connection, name: str) -> dict[str, Any] | None:
    r = conn.execute("SELECT * FROM models WHERE name = ?", (name,)).fetchone()
    return None if r is None else _model_row(r)


def update_model(
    conn: sqlite3.Connection,
    model_id: int,
    *,
    status: str | None = None,
    message: str | None = None,
    metadata: dict[str, Any] | None = None,
    path: str | None = None,
    worker_pid: int | None = None,
) -> None:
    """Set the given columns of a model row (None: left as is)."""
    sets, params = [], []
    for column, value in (
        ("status", status),
        ("message", message),
        ("metadata", None if metadata is None else dumps(metadata)),
        ("path", path),
        ("worker_pid", worker_pid),
    ):
        if value is not None:
            sets.append(f"{column} = ?")
            params.append(value)
    if sets:
        conn.execute(f"UPDATE models SET {', '.join(sets)} WHERE id = ?", (*params, model_id))


def delete_model(conn: sqlite3.Connection, model_id: int) -> bool:
    return conn.execute("DELETE FROM models WHERE id = ?", (model_id,)).rowcount > 0


def fail_unfinished_trainings(conn: sqlite3.Connection, message: str) -> int:
    """Mark every model still "training" as failed (its process ended with the server)."""
    cur = conn.execute(
        "UPDATE models SET status = 'failed', message = ? WHERE status = 'training'", (message,)
    )
    return cur.rowcount


# ---------------------------------------------------------------- internal


def _lastrowid(cur: sqlite3.Cursor) -> int:
    """The id of the row an INSERT just made (sqlite3 types it optional: None before any)."""
    rowid = cur.lastrowid
    if rowid is None:
        raise sqlite3.DatabaseError("INSERT made no row")
    return rowid


def _where(**filters: Any) -> tuple[str, list[Any]]:
    clauses, params = [], []
    for column, value in filters.items():
        if value is not None:
            clauses.append(f"{column} = ?")
            params.append(value)
    return (" WHERE " + " AND ".join(clauses) if clauses else ""), params
