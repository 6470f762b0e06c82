"""Looking after a store that grew: what takes its space, and pruning finished runs.

``store_stats`` reads (it works on a read-only connection, also while a server writes the
file): the file's size and pages, rows per table, runs per status, the runs with the most
events (by count and by bytes), Φ rows.  ``prune_runs`` deletes finished runs -- never a
queued or running one -- with their events, search-tree nodes and per-run Φ rows (the
schema's ``ON DELETE CASCADE``), and the batches left without runs; the scenes' Φ
(``phi_scene``, the feasibility database of the paper's Section "Incorporating Feedback"
that a warm start reads, and its kept samples, ``phi_scene_samples``) is stored merged, apart
from the runs, and is kept whole.
``vacuum`` then gives the freed pages back to the file system.
"""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lazytamp.db.schema import TERMINAL_STATUSES

TABLES = (
    "problems",
    "batches",
    "runs",
    "nodes",
    "events",
    "phi_run",
    "phi_scene",
    "phi_scene_samples",
    "models",
)
_FINISHED = ", ".join(f"'{s}'" for s in TERMINAL_STATUSES)
_CHUNK = 500  # ids per statement


def file_bytes(path: str | Path) -> int:
    """The bytes the store takes on disk: the file and its ``-wal``."""
    total = 0
    for p in (Path(path), Path(f"{path}-wal")):
        try:
            total += p.stat().st_size
        except OSError:
            pass
    return total


def store_stats(conn: sqlite3.Connection, path: str | Path, top: int = 10) -> dict[str, Any]:
    """What the store holds and what takes its space (see the module docstring)."""
    pragma = {
        name: int(conn.execute(f"PRAGMA {name}").fetchone()[0])
        for name in ("page_size", "page_count", "freelist_count", "user_version")
    }
    present = {
        str(r[0]) for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
    }
    rows = {
        t: int(conn.execute(f"SELECT count(*) FROM {t}").fetchone()[0])
        for t in TABLES
        if t in present
    }
    per_run = [
        {"run": int(r[0]), "events": int(r[1]), "bytes": int(r[2] or 0)}
        for r in conn.execute(
            "SELECT run_id, count(*), sum(length(payload) + length(kind)) FROM events"
            " GROUP BY run_id"
        )
    ]
    statuses = {
        str(r[0]): int(r[1])
        for r in conn.execute("SELECT status, count(*) FROM runs GROUP BY status ORDER BY status")
    }
    scenes = int(conn.execute("SELECT count(DISTINCT scene_key) FROM phi_scene").fetchone()[0])
    return {
        "path": str(path),
        "file_bytes": _size(Path(path)),
        "wal_bytes": _size(Path(f"{path}-wal")),
        "schema_version": pragma["user_version"],
        "page_size": pragma["page_size"],
        "pages": pragma["page_count"],
        "free_pages": pragma["freelist_count"],
        "rows": rows,
        "table_bytes": _table_bytes(conn),
        "runs_by_status": statuses,
        "event_bytes": sum(r["bytes"] for r in per_run),
        "top_runs_by_events": sorted(per_run, key=lambda r: (-r["events"], r["run"]))[:top],
        "top_runs_by_bytes": sorted(per_run, key=lambda r: (-r["bytes"], r["run"]))[:top],
        "phi": {
            "run_rows": rows.get("phi_run", 0),
            "scene_rows": rows.get("phi_scene", 0),
            "scenes": scenes,
            "sample_rows": rows.get("phi_scene_samples", 0),
        },
    }


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def _table_bytes(conn: sqlite3.Connection) -> dict[str, int] | None:
    """Bytes of pages per table and its indexes (SQLite's ``dbstat``); None where SQLite was
    built without it."""
    try:
        rows = conn.execute(
            "SELECT coalesce(m.tbl_name, d.name), sum(d.pgsize) FROM dbstat d"
            " LEFT JOIN sqlite_master m ON m.name = d.name GROUP BY 1 ORDER BY 2 DESC"
        ).fetchall()
    except sqlite3.Error:
        return None
    return {str(r[0]): int(r[1]) for r in rows}


@dataclass
class Pruned:
    """What a prune removed (or, dry, would remove)."""

    runs: list[int] = field(default_factory=list)
    statuses: dict[str, int] = field(default_factory=dict)
    events: int = 0
    nodes: int = 0
    phi_rows: int = 0
    batches: int = 0  # batches left without runs, removed with them


def finished_runs(
    conn: sqlite3.Connection, *, before: float | None = None, keep_last: int | None = None
) -> list[int]:
    """Ids of the finished runs to prune: those that finished before ``before`` (seconds
    since the epoch; a run with no finish time by when it was created), or all but the
    ``keep_last`` newest (by id); a queued or running run is never among them."""
    if (before is None) == (keep_last is None):
        raise ValueError("give one of before and keep_last")
    if before is not None:
        sql = (
            f"SELECT id FROM runs WHERE status IN ({_FINISHED})"
            " AND coalesce(finished, created) < ? ORDER BY id"
        )
        return [int(r[0]) for r in conn.execute(sql, (before,))]
    if keep_last is None or keep_last < 0:
        raise ValueError(f"keep_last must be >= 0, got {keep_last}")
    sql = f"SELECT id FROM runs WHERE status IN ({_FINISHED}) ORDER BY id DESC LIMIT -1 OFFSET ?"
    return sorted(int(r[0]) for r in conn.execute(sql, (keep_last,)))


def prune_runs(conn: sqlite3.Connection, run_ids: list[int], *, dry_run: bool = False) -> Pruned:
    """Delete the finished runs ``run_ids`` with their events, nodes and per-run Φ rows, and
    the batches they leave empty (the caller holds the transaction); with ``dry_run``,
    count only.  A run that is not finished (any more) is left alone."""
    out = Pruned()
    batches: set[int] = set()
    for i in range(0, len(run_ids), _CHUNK):
        chunk = run_ids[i : i + _CHUNK]
        marks = ",".join("?" * len(chunk))
        ids = [
            (int(r[0]), str(r[1]), r[2])
            for r in conn.execute(
                f"SELECT id, status, batch_id FROM runs WHERE id IN ({marks})"
                f" AND status IN ({_FINISHED})",
                chunk,
            )
        ]
        if not ids:
            continue
        keep = [r[0] for r in ids]
        marks = ",".join("?" * len(keep))
        for table, name in (("events", "events"), ("nodes", "nodes"), ("phi_run", "phi_rows")):
            n = conn.execute(
                f"SELECT count(*) FROM {table} WHERE run_id IN ({marks})", keep
            ).fetchone()[0]
            setattr(out, name, getattr(out, name) + int(n))
        for _, status, batch in ids:
            out.statuses[status] = out.statuses.get(status, 0) + 1
            if batch is not None:
                batches.add(int(batch))
        out.runs.extend(keep)
        if not dry_run:
            conn.execute(f"DELETE FROM runs WHERE id IN ({marks})", keep)  # cascades
    out.batches = _empty_batches(conn, sorted(batches), set(out.runs), dry_run)
    return out


def _empty_batches(
    conn: sqlite3.Connection, batches: list[int], pruned: set[int], dry_run: bool
) -> int:
    """Remove (or, dry, count) the batches among ``batches`` with no run left after the prune."""
    empty = 0
    for batch in batches:
        left = [int(r[0]) for r in conn.execute("SELECT id FROM runs WHERE batch_id = ?", (batch,))]
        if all(r in pruned for r in left):
            empty += 1
            if not dry_run:
                conn.execute("DELETE FROM batches WHERE id = ?", (batch,))
    return empty


def vacuum(path: str | Path) -> None:
    """Rewrite the file without its free pages and fold the ``-wal`` back into it (no other
    connection may be writing)."""
    conn = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
    try:
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        conn.execute("VACUUM")
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    finally:
        conn.close()
