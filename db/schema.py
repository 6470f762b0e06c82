"""The SQLite schema of the workbench and its migrations.

Tables: problems (the JSON document, family, split, seed), batches, runs (problem, solver
configuration, seed, time limit, status, timings, statistics, plan), nodes (the LAZY search
tree of a run: the paper's tree over action skeletons, Section "Lazy Bi-Level Search"),
events (the planner's typed events, planner/events.py), the feasibility database Φ of
Section "Incorporating Feedback" (attempts / successes per CG key, per run and aggregated
per scene), a few successful stream outputs per CG key and scene (version 6, for a warm
start to replay), and trained models (metadata + file path, and a training job's state).

Migrations are a list of SQL scripts; ``PRAGMA user_version`` is the number applied.  Each
runs in one transaction together with the version bump, so a crash never leaves a
half-migrated file.  Foreign keys are off while a migration runs (a table is rebuilt by
copying it, dropping the old one and renaming the copy, which must not cascade) and checked
(``PRAGMA foreign_key_check``) before it commits.

Ids of problems, batches, runs and models are ``AUTOINCREMENT`` (version 3): an id once given
is never given again, also after a DELETE, so a stale client or a resumed event stream never
reads another problem's or run's data under an old id.
"""

from __future__ import annotations

import re
import sqlite3

MODEL_STATUSES = ("training", "ready", "failed")
RUN_STATUSES = ("queued", "running", "solved", "failed", "cancelled", "interrupted")
TERMINAL_STATUSES = ("solved", "failed", "cancelled", "interrupted")
NODE_STATUSES = ("expanded", "skeleton", "refined", "failed")

_V1 = """
CREATE TABLE problems (
    id        INTEGER PRIMARY KEY,
    name      TEXT NOT NULL,
    domain    TEXT NOT NULL,
    family    TEXT,
    split     TEXT,
    seed      INTEGER,
    scene_key TEXT NOT NULL,
    document  TEXT NOT NULL,
    created   REAL NOT NULL
);
CREATE INDEX problems_family ON problems (family, split, id);

CREATE TABLE batches (
    id         INTEGER PRIMARY KEY,
    created    REAL NOT NULL,
    time_limit REAL NOT NULL,
    size       INTEGER NOT NULL
);

CREATE TABLE runs (
    id               INTEGER PRIMARY KEY,
    batch_id         INTEGER REFERENCES batches (id) ON DELETE SET NULL,
    problem_id       INTEGER NOT NULL REFERENCES problems (id) ON DELETE CASCADE,
    config           TEXT NOT NULL,
    seed             INTEGER NOT NULL,
    time_limit       REAL NOT NULL,
    status           TEXT NOT NULL CHECK (status IN
                       ('queued', 'running', 'solved', 'failed', 'cancelled', 'interrupted')),
    result_status    TEXT,
    message          TEXT,
    created          REAL NOT NULL,
    started          REAL,
    finished         REAL,
    planner_seconds  REAL,
    wall_seconds     REAL,
    stats            TEXT,
    plan             TEXT,
    attempts         INTEGER NOT NULL DEFAULT 0,
    interruptions    INTEGER NOT NULL DEFAULT 0,
    cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX runs_status ON runs (status, id);
CREATE INDEX runs_batch ON runs (batch_id, id);
CREATE INDEX runs_problem ON runs (problem_id, id);

CREATE TABLE nodes (
    run_id      INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
    node_id     INTEGER NOT NULL,
    parent_id   INTEGER,
    action      TEXT,
    depth       INTEGER NOT NULL,
    priority    REAL,
    children    INTEGER,
    status      TEXT NOT NULL CHECK (status IN ('expanded', 'skeleton', 'refined', 'failed')),
    skeleton_id INTEGER,
    PRIMARY KEY (run_id, node_id)
) WITHOUT ROWID;
CREATE INDEX nodes_parent ON nodes (run_id, parent_id);

CREATE TABLE events (
    run_id  INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
    seq     INTEGER NOT NULL,
    kind    TEXT NOT NULL,
    t       REAL NOT NULL,
    payload TEXT NOT NULL,
    PRIMARY KEY (run_id, seq)
) WITHOUT ROWID;

CREATE TABLE phi_run (
    run_id    INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
    key       TEXT NOT NULL,
    attempts  INTEGER NOT NULL CHECK (attempts >= 0),
    successes INTEGER NOT NULL CHECK (successes >= 0 AND successes <= attempts),
    PRIMARY KEY (run_id, key)
) WITHOUT ROWID;

CREATE TABLE phi_scene (
    scene_key TEXT NOT NULL,
    key       TEXT NOT NULL,
    attempts  INTEGER NOT NULL CHECK (attempts >= 0),
    successes INTEGER NOT NULL CHECK (successes >= 0 AND successes <= attempts),
    PRIMARY KEY (scene_key, key)
) WITHOUT ROWID;

CREATE TABLE models (
    id       INTEGER PRIMARY KEY,
    name     TEXT NOT NULL,
    kind     TEXT NOT NULL,
    path     TEXT NOT NULL,
    metadata TEXT NOT NULL,
    created  REAL NOT NULL
);
"""

# Version 2: the pid of the worker process that ran (or is running) a run's latest attempt.
_V2 = """
ALTER TABLE runs ADD COLUMN worker_pid INTEGER;
"""


def _split(script: str) -> list[str]:
    """Statements of a script, cut at each ';' that completes a statement."""
    statements, start = [], 0
    for i, ch in enumerate(script):
        if ch == ";" and sqlite3.complete_statement(script[start : i + 1]):
            statements.append(script[start : i + 1].strip())
            start = i + 1
    rest = script[start:].strip()
    if rest:
        statements.append(rest)
    return [s for s in statements if s]


def _autoincrement(table: str, added: str = "") -> str:
    """SQL that rebuilds ``table`` as version 1 made it (plus the columns ``added`` since, at
    its end) with an ``AUTOINCREMENT`` id, keeping every row and id, and its indexes."""
    statements = _split(_V1)
    head = f"CREATE TABLE {table} ("
    create = next(s for s in statements if s.startswith(head))
    columns = create[len(head) :].rstrip(";").rstrip().removesuffix(")").rstrip()
    columns = re.sub(r"^(\s*id\s+INTEGER PRIMARY KEY)", r"\1 AUTOINCREMENT", columns, flags=re.M)
    if added:
        columns += f",\n    {added}"
    indexes = [s for s in statements if s.startswith("CREATE INDEX") and f" ON {table} (" in s]
    return "\n".join(
        [
            f"CREATE TABLE {table}_v3 ({columns}\n);",
            f"INSERT INTO {table}_v3 SELECT * FROM {table};",  # same columns, same order
            f"DROP TABLE {table};",
            f"ALTER TABLE {table}_v3 RENAME TO {table};",
            *indexes,
        ]
    )


# Version 3: ids never reused (AUTOINCREMENT): each table with an id rebuilt, rows and ids kept.
_V3 = "\n".join(
    [
        _autoincrement("problems"),
        _autoincrement("batches"),
        _autoincrement("runs", added="worker_pid INTEGER"),
        _autoincrement("models"),
    ]
)

# Version 4: a trained model's state (a training job is "training" until it is "ready" or
# "failed", with its message and the pid of the process training it) and unique model names.
_V4 = """
ALTER TABLE models ADD COLUMN status TEXT NOT NULL DEFAULT 'ready'
    CHECK (status IN ('training', 'ready', 'failed'));
ALTER TABLE models ADD COLUMN message TEXT;
ALTER TABLE models ADD COLUMN worker_pid INTEGER;
CREATE UNIQUE INDEX models_name ON models (name);
"""

# Version 5: a warm run's starting Φ beside its counts (``prior_attempts`` / ``prior_successes``
# of ``phi_run``; 0 for a cold run), so a run's own evidence (counts minus prior) is kept per run
# and a scene's prior can be recomputed from its runs under another rule.
_V5 = """
ALTER TABLE phi_run ADD COLUMN prior_attempts INTEGER NOT NULL DEFAULT 0
    CHECK (prior_attempts >= 0);
ALTER TABLE phi_run ADD COLUMN prior_successes INTEGER NOT NULL DEFAULT 0
    CHECK (prior_successes >= 0 AND prior_successes <= prior_attempts);
"""

# Version 6: Φ's samples per scene: a few successful outputs per CG key (the input and output
# values as tagged JSON, ``lazytamp.planner.values``; never pickle), those of a returned plan
# first, that a warm run replays before it samples (``lazytamp.planner.lazy.replay``).  ``rank``
# orders a key's samples (0 first); ``run_id`` is the run that kept one (NULL once it is gone).
_V6 = """
CREATE TABLE phi_scene_samples (
    scene_key TEXT NOT NULL,
    key       TEXT NOT NULL,
    rank      INTEGER NOT NULL CHECK (rank >= 0),
    inputs    TEXT NOT NULL,
    outputs   TEXT NOT NULL,
    in_plan   INTEGER NOT NULL DEFAULT 0 CHECK (in_plan IN (0, 1)),
    run_id    INTEGER REFERENCES runs (id) ON DELETE SET NULL,
    PRIMARY KEY (scene_key, key, rank)
) WITHOUT ROWID;
"""

MIGRATIONS: list[str] = [_V1, _V2, _V3, _V4, _V5, _V6]
SCHEMA_VERSION = len(MIGRATIONS)


class SchemaError(RuntimeError):
    pass


def user_version(conn: sqlite3.Connection) -> int:
    return int(conn.execute("PRAGMA user_version").fetchone()[0])


def migrate(conn: sqlite3.Connection) -> int:
    """Apply the pending migrations, each in its own transaction; return the new version.

    ``conn`` must be in autocommit mode (``isolation_level=None``), as from ``lazytamp.db.connect``.
    """
    version = user_version(conn)
    if version > SCHEMA_VERSION:
        raise SchemaError(
            f"database schema version {version} is newer than this lazytamp ({SCHEMA_VERSION})"
        )
    if version == SCHEMA_VERSION:
        return version
    foreign_keys = int(conn.execute("PRAGMA foreign_keys").fetchone()[0])
    conn.execute("PRAGMA foreign_keys = OFF")  # outside a transaction, or it is a no-op
    try:
        for index in range(version, SCHEMA_VERSION):
            _apply(conn, index)
    finally:
        conn.execute(f"PRAGMA foreign_keys = {'ON' if foreign_keys else 'OFF'}")
    return user_version(conn)


def _apply(conn: sqlite3.Connection, index: int) -> None:
    """Migration ``index`` and the version bump in one transaction (foreign keys checked)."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        # Re-read under the write lock: another process may have migrated meanwhile.
        if user_version(conn) != index:
            conn.execute("ROLLBACK")
            return
        for statement in _split(MIGRATIONS[index]):
            conn.execute(statement)
        broken = conn.execute("PRAGMA foreign_key_check").fetchall()
        if broken:
            raise SchemaError(
                f"migration to version {index + 1} breaks {len(broken)} foreign key(s),"
                f" e.g. in table {broken[0][0]}"
            )
        conn.execute(f"PRAGMA user_version = {index + 1}")
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise
