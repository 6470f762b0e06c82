"""Benchmark of the per-run event budget (db/event_budget.py): the events and bytes a
high-volume run stores with and without it.

The run: examples/bottleneck.json without feedback (the same skeleton found and refined again
and again, some 80,000 events a second), ``--seconds`` long, through the real path -- the
server's scheduler with a worker process (forkserver), the worker's event batcher, the pipe,
the scheduler's ingest into SQLite -- once with ``event_budget = 0`` (every event that passes
the worker's rate bound stored, the baseline) and once with the server's default budget, each
on a fresh store.  Per store: stored events, their payload bytes, the file's growth, the tree
nodes and Φ rows (which must be equal); ratios budgeted / unbudgeted.

    .venv/bin/python bench/event_budget.py [--seconds 20] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def one_run(folder: Path, seconds: float, **settings: Any) -> dict[str, Any]:
    """One bottleneck run on a fresh store at ``folder``, the budget as ``settings`` say."""
    from lazytamp.db import Database, queries
    from lazytamp.db.maintenance import file_bytes
    from lazytamp.server.config import ServerConfig
    from lazytamp.server.scheduler import Scheduler
    from lazytamp.server.sse import EventHub

    path = folder / "store.db"
    db = Database(path)
    document = json.loads((REPO / "examples" / "bottleneck.json").read_text())
    with db.write() as conn:
        problem = queries.insert_problem(conn, document)
        empty = file_bytes(path)
        _, (run,) = queries.create_batch(conn, [(problem, '{"feedback": false}', 0)], seconds)
    config = ServerConfig(db_path=path, workers=1, token=None, **settings)
    scheduler = Scheduler(db, EventHub(), config)
    scheduler.start()
    started = time.monotonic()
    try:
        while queries.run_status(db.read(), run) in ("queued", "running"):
            if time.monotonic() - started > seconds + 120:
                raise RuntimeError("the run did not finish")
            time.sleep(0.2)
    finally:
        scheduler.stop()
    conn = db.read()
    conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    kinds = {
        str(k): int(n)
        for k, n in conn.execute(
            "SELECT kind, count(*) FROM events WHERE run_id = ? GROUP BY kind", (run,)
        )
    }
    payload = conn.execute(
        "SELECT coalesce(sum(length(payload)), 0) FROM events WHERE run_id = ?", (run,)
    ).fetchone()[0]
    stats = queries.get_run(conn, run) or {}
    out = {
        "status": stats.get("status"),
        "message": stats.get("message"),
        "events": sum(kinds.values()),
        "events_by_kind": kinds,
        "payload_bytes": int(payload),
        "file_growth_bytes": file_bytes(path) - empty,
        "tree_nodes": queries.tree_nodes(conn, run, limit=1)[1],
        "phi_rows": len(queries.phi_run_rows(conn, run)),
        "events_dropped_by_worker": (stats.get("stats") or {}).get("events_dropped"),
        "stream_evaluations": (stats.get("stats") or {}).get("stream_evaluations"),
    }
    db.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="the run's time limit")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args()
    from lazytamp.server.config import ServerConfig

    default = ServerConfig()
    results: dict[str, Any] = {
        "seconds": args.seconds,
        "budget": {"events": default.event_budget, "bytes": default.event_budget_bytes},
    }
    for name, settings in (("unbudgeted", {"event_budget": 0}), ("budgeted", {})):
        with tempfile.TemporaryDirectory() as tmp:
            results[name] = one_run(Path(tmp), args.seconds, **settings)
        print(name, json.dumps(results[name]), flush=True)
    base, thin = results["unbudgeted"], results["budgeted"]
    results["ratios"] = {
        k: thin[k] / base[k] if base[k] else None
        for k in ("events", "payload_bytes", "file_growth_bytes")
    }
    print("budgeted / unbudgeted:", json.dumps(results["ratios"]))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
