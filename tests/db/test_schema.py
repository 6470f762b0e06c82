"""Schema, migrations (PRAGMA user_version), WAL and foreign keys."""

from __future__ import annotations

import sqlite3

import pytest

from lazytamp.db import SCHEMA_VERSION, Database, connect, migrate
from lazytamp.db.schema import SchemaError, user_version


def test_fresh_file_is_migrated_with_wal_and_foreign_keys(tmp_path):
    db = Database(tmp_path / "x.db")
    conn = db.read()
    assert user_version(conn) == SCHEMA_VERSION
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert {
        "problems",
        "runs",
        "batches",
        "nodes",
        "events",
        "phi_run",
        "phi_scene",
        "phi_scene_samples",
        "models",
    } <= tables
    assert db.integrity_check() == "ok"
    db.close()


def test_migrate_is_idempotent_and_reopens(tmp_path):
    path = tmp_path / "x.db"
    Database(path).close()
    conn = connect(path)
    assert migrate(conn) == SCHEMA_VERSION
    assert migrate(conn) == SCHEMA_VERSION
    conn.close()


def test_version_1_file_migrates_keeping_its_runs(tmp_path):
    import lazytamp.db.schema as schema

    conn = connect(tmp_path / "old.db")
    conn.execute("BEGIN")
    for statement in schema._split(schema.MIGRATIONS[0]):
        conn.execute(statement)
    conn.execute("PRAGMA user_version = 1")
    conn.execute("COMMIT")
    conn.execute(
        "INSERT INTO problems (name, domain, scene_key, document, created)"
        " VALUES ('p', 'd', 's', '{}', 0)"
    )
    conn.execute(
        "INSERT INTO runs (problem_id, config, seed, time_limit, status, created)"
        " VALUES (1, '{}', 0, 1, 'solved', 0)"
    )
    assert migrate(conn) == SCHEMA_VERSION >= 2
    row = conn.execute("SELECT status, worker_pid FROM runs").fetchone()
    assert tuple(row) == ("solved", None)
    conn.close()


def test_version_5_file_migrates_to_samples_keeping_its_phi(tmp_path):
    """Version 6 adds Φ's samples per scene; the counts of a version-5 store stay as they were
    and a warm start on it finds no samples."""
    import lazytamp.db.schema as schema
    from lazytamp.db import queries
    from lazytamp.db.feasibility import SQLiteFeasibility

    conn = connect(tmp_path / "v5.db")
    for index in range(5):
        schema._apply(conn, index)
    assert user_version(conn) == 5
    conn.execute(
        "INSERT INTO phi_scene (scene_key, key, attempts, successes) VALUES ('s', 'g(b1)', 3, 1)"
    )
    assert "phi_scene_samples" not in {
        r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
    }
    assert migrate(conn) == SCHEMA_VERSION == 6
    assert queries.phi_scene_rows(conn, "s") == [("g(b1)", 3, 1)]
    warm = SQLiteFeasibility.load(conn, "s")
    assert not warm.prior_samples("g(b1)") and warm.attempts("g(b1)") == 3
    conn.execute(
        "INSERT INTO phi_scene_samples (scene_key, key, rank, inputs, outputs)"
        " VALUES ('s', 'g(b1)', 0, '[]', '[]')"
    )
    with pytest.raises(sqlite3.IntegrityError):  # one sample per rank
        conn.execute(
            "INSERT INTO phi_scene_samples (scene_key, key, rank, inputs, outputs)"
            " VALUES ('s', 'g(b1)', 0, '[]', '[]')"
        )
    conn.close()


def test_newer_schema_is_refused(tmp_path):
    conn = connect(tmp_path / "x.db")
    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 5}")
    with pytest.raises(SchemaError, match="newer"):
        migrate(conn)


def test_failed_migration_rolls_back(tmp_path, monkeypatch):
    import lazytamp.db.schema as schema

    monkeypatch.setattr(schema, "MIGRATIONS", ["CREATE TABLE a (x); CREATE TABLE a (y);"])
    monkeypatch.setattr(schema, "SCHEMA_VERSION", 1)
    conn = connect(tmp_path / "x.db")
    with pytest.raises(sqlite3.OperationalError):
        schema.migrate(conn)
    assert user_version(conn) == 0
    names = [r[0] for r in conn.execute("SELECT name FROM sqlite_master")]
    assert "a" not in names


def test_foreign_keys_enforced(tmp_path):
    db = Database(tmp_path / "x.db")
    with pytest.raises(sqlite3.IntegrityError):
        with db.write() as conn:
            conn.execute(
                "INSERT INTO runs (problem_id, config, seed, time_limit, status, created)"
                " VALUES (999, '{}', 0, 1, 'queued', 0)"
            )
    assert db.read().execute("SELECT count(*) FROM runs").fetchone()[0] == 0
