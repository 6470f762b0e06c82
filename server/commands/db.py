"""``lazytamp db stats | prune``: a look at what a store holds, and pruning finished runs.

``lazytamp db stats [--db FILE] [--json] [--top N]`` reads the file read-only (also while a
server runs on it): size, pages and free pages, rows per table, runs per status, the runs with
the most events by count and by bytes, Φ rows.

``lazytamp db prune --before DATE | --keep-last N [--db FILE] [--dry-run]`` deletes finished
runs (solved, failed, cancelled, interrupted; never a queued or running one) that finished
before DATE (an ISO date or date and time; without a UTC offset, local time), or all but the
N newest, with their events, search-tree nodes and per-run Φ rows, and the batches they leave
empty; the scenes' merged Φ is kept.  Then VACUUM, and it prints what was removed and the bytes
given back.  It is refused while a server serves the file (the server's lock, server/lock.py),
and holds that lock while it works so that no server starts meanwhile.

A file that is no store of this version is refused naming it (exit 2), as ``serve`` refuses it.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
from pathlib import Path
from typing import Any

HELP = "a store's size and contents (db stats), or prune its finished runs (db prune)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="db_command", required=True)
    stats = sub.add_parser("stats", help="size, pages, rows per table, the runs with most events")
    _db_option(stats)
    stats.add_argument("--json", action="store_true", help="print the numbers as JSON")
    stats.add_argument(
        "--top", type=int, default=10, help="runs listed by events and by bytes (default 10)"
    )
    stats.set_defaults(_db_run=run_stats)
    prune = sub.add_parser(
        "prune", help="delete finished runs (with their events, trees, Φ rows), then VACUUM"
    )
    _db_option(prune)
    which = prune.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--before",
        metavar="DATE",
        help="runs finished before DATE (ISO, e.g. 2026-12-01 or 2026-12-01T08:00+00:00)",
    )
    which.add_argument(
        "--keep-last", type=int, metavar="N", help="all finished runs but the N newest"
    )
    prune.add_argument(
        "--dry-run", action="store_true", help="say what would be removed; change nothing"
    )
    prune.set_defaults(_db_run=run_prune)


def _db_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--db", type=Path, default=Path("lazytamp.db"), help="SQLite file (default ./lazytamp.db)"
    )


class _Refused(Exception):
    """Input this command cannot use: its message is printed, the exit code is 2."""


def run(args: argparse.Namespace) -> int:
    from lazytamp.db.connection import StoreRefused
    from lazytamp.server.lock import DatabaseInUse

    try:
        return int(args._db_run(args))
    except (_Refused, StoreRefused, DatabaseInUse) as exc:
        print(f"lazytamp db {args.db_command}: {exc}", file=sys.stderr)
        return 2


def _existing_store(path: Path) -> None:
    from lazytamp.db.connection import check_database

    if not path.exists():
        raise _Refused(f"database {path}: no such file")
    check_database(path)


def run_stats(args: argparse.Namespace) -> int:
    from lazytamp.db.connection import connect_readonly
    from lazytamp.db.maintenance import store_stats
    from lazytamp.db.schema import user_version

    if args.top < 0:
        raise _Refused(f"--top must be >= 0, got {args.top}")
    _existing_store(args.db)
    conn = connect_readonly(args.db, immutable=None)  # no -wal made beside a closed store
    try:
        if user_version(conn) == 0:
            raise _Refused(f"database {args.db} is empty (no lazytamp schema yet)")
        stats = store_stats(conn, args.db, args.top)
    finally:
        conn.close()
    if args.json:
        print(json.dumps(stats, indent=2))
    else:
        print(_stats_text(stats))
    return 0


def _mb(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 100_000 else f"{n:,} bytes"


def _stats_text(s: dict[str, Any]) -> str:
    free = s["free_pages"] * s["page_size"]
    lines = [
        f"{s['path']}: {_mb(s['file_bytes'])} (+ {_mb(s['wal_bytes'])} -wal),"
        f" schema version {s['schema_version']}",
        f"  pages      {s['pages']:,} of {s['page_size']:,} bytes, {s['free_pages']:,} free"
        f" ({_mb(free)}: VACUUM gives them back)",
        "  rows       " + ", ".join(f"{t} {n:,}" for t, n in s["rows"].items()),
    ]
    if s["table_bytes"]:
        sizes = list(s["table_bytes"].items())[:6]
        lines.append("  bytes      " + ", ".join(f"{t} {_mb(n)}" for t, n in sizes))
    statuses = ", ".join(f"{k} {v:,}" for k, v in s["runs_by_status"].items()) or "none"
    lines.append(f"  runs       {statuses}")
    lines.append(f"  events     {_mb(s['event_bytes'])} of payload")
    for title, key in (("by events", "top_runs_by_events"), ("by bytes", "top_runs_by_bytes")):
        if s[key]:
            lines.append(f"  top runs {title}:")
            lines += [
                f"    run {r['run']:>8}  {r['events']:>10,} events  {_mb(r['bytes']):>12}"
                for r in s[key]
            ]
    phi = s["phi"]
    lines.append(
        f"  Φ          {phi['run_rows']:,} per-run rows, {phi['scene_rows']:,} rows"
        f" of {phi['scenes']:,} scene(s)"
    )
    return "\n".join(lines)


def _before(text: str) -> float:
    """``--before`` as seconds since the epoch (a date or date-time; naive: local time)."""
    try:
        when = dt.datetime.fromisoformat(text)
    except ValueError:
        raise _Refused(
            f"--before: {text!r} is not an ISO date (e.g. 2026-12-01 or 2026-12-01T08:00)"
        ) from None
    return when.timestamp()


def run_prune(args: argparse.Namespace) -> int:
    from lazytamp.db.connection import Database
    from lazytamp.db.maintenance import file_bytes, finished_runs, prune_runs, vacuum
    from lazytamp.server.lock import SchedulerLock

    before = None if args.before is None else _before(args.before)
    if args.keep_last is not None and args.keep_last < 0:
        raise _Refused(f"--keep-last must be >= 0, got {args.keep_last}")
    _existing_store(args.db)
    lock = SchedulerLock(args.db)
    lock.acquire()  # DatabaseInUse while a server serves the file
    try:
        size = file_bytes(args.db)
        db = Database(args.db)
        try:
            with db.write() as conn:
                ids = finished_runs(conn, before=before, keep_last=args.keep_last)
                pruned = prune_runs(conn, ids, dry_run=args.dry_run)
        finally:
            db.close()
        what = _pruned_text(pruned)
        if args.dry_run:
            print(f"{args.db}: would remove {what} (dry run: nothing changed)")
            return 0
        vacuum(args.db)
        after = file_bytes(args.db)
    finally:
        lock.release()
    print(
        f"{args.db}: removed {what}; the scenes' Φ is kept;"
        f" {_mb(size)} -> {_mb(after)} (reclaimed {_mb(max(0, size - after))})"
    )
    return 0


def _pruned_text(p: Any) -> str:
    statuses = ", ".join(f"{n} {s}" for s, n in sorted(p.statuses.items()))
    return (
        f"{len(p.runs):,} finished run(s){f' ({statuses})' if statuses else ''},"
        f" {p.events:,} events, {p.nodes:,} tree nodes, {p.phi_rows:,} per-run Φ rows,"
        f" {p.batches:,} empty batch(es)"
    )
