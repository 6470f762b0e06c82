"""Files that are no store of this version, refused when opened, naming the file, and left
byte for byte as they were (no ``-wal`` made): a newer schema (in either journal mode), garbage,
a truncated file, a folder, another program's SQLite file.  An absent or empty file is a new
store."""

from __future__ import annotations

import hashlib
import re
import sqlite3
from pathlib import Path

import pytest

from lazytamp.db import SCHEMA_VERSION, Database
from lazytamp.db.connection import BadDatabase, StoreRefused, check_database


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def newer_file(folder: Path, wal: bool = False) -> Path:
    """An SQLite file whose schema version is one past this version's."""
    path = folder / ("newer-wal.db" if wal else "newer.db")
    conn = sqlite3.connect(path)
    if wal:
        conn.execute("PRAGMA journal_mode = WAL")
    conn.execute("CREATE TABLE problems (id INTEGER PRIMARY KEY)")
    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    conn.commit()
    conn.close()
    return path


def bad_files(folder: Path) -> dict[str, tuple[Path, str]]:
    """Each kind of file that is no store: its path and what the refusal says."""
    garbage = folder / "garbage.db"
    garbage.write_bytes(bytes(range(256)) * 20)
    short = folder / "short.db"
    short.write_bytes(b"SQLite format 3\x00" + b"\x10\x00")
    store = folder / "store.db"
    Database(store).close()
    cut = folder / "cut.db"
    cut.write_bytes(store.read_bytes()[:60])
    halved = folder / "halved.db"
    halved.write_bytes(store.read_bytes()[: store.stat().st_size // 2])  # whole pages
    bogus = folder / "bogus.db"
    size = store.stat().st_size
    bogus.write_bytes(store.read_bytes()[:100] + b"\xff" * (size - 100))  # a header, garbage
    other = folder / "other.db"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE invoices (n INTEGER)")
    conn.commit()
    conn.close()
    (folder / "folder.db").mkdir()
    return {
        "newer": (newer_file(folder), f"schema version {SCHEMA_VERSION + 1}, newer than"),
        "newer-wal": (newer_file(folder, wal=True), f"({SCHEMA_VERSION})"),
        "garbage": (garbage, "is not an SQLite database"),
        "short": (short, "truncated"),
        "cut": (cut, "truncated"),
        "halved": (halved, "truncated"),
        "bogus": (bogus, "not a usable SQLite database"),
        "other": (other, "another program (tables invoices"),
        "folder": (folder / "folder.db", "is a folder"),
    }


KINDS = ["newer", "newer-wal", "garbage", "short", "cut", "halved", "bogus", "other", "folder"]


@pytest.mark.parametrize("kind", KINDS)
def test_a_file_that_is_no_store_is_refused_untouched_naming_it(tmp_path, kind):
    path, says = bad_files(tmp_path)[kind]
    before = None if path.is_dir() else _digest(path)
    with pytest.raises(BadDatabase, match=re.escape(f"database {path} ")) as err:
        Database(path)
    assert says in str(err.value)
    assert isinstance(err.value, StoreRefused)
    if before is not None:
        assert _digest(path) == before
    assert not Path(f"{path}-wal").exists() and not Path(f"{path}-journal").exists()


def test_the_newer_schema_message_names_both_versions(tmp_path):
    path = newer_file(tmp_path)
    with pytest.raises(BadDatabase) as err:
        check_database(path)
    text = str(err.value)
    assert str(path) in text and str(SCHEMA_VERSION + 1) in text and f"({SCHEMA_VERSION})" in text


def test_a_newer_schema_only_in_the_wal_is_refused_too(tmp_path):
    """The header says a version this lazytamp knows, the uncheckpointed -wal a newer one."""
    path = tmp_path / "walonly.db"
    Database(path).close()
    writer = sqlite3.connect(path)
    writer.execute("PRAGMA wal_autocheckpoint = 0")
    writer.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 3}")
    writer.commit()
    try:
        with pytest.raises(BadDatabase, match=f"schema version {SCHEMA_VERSION + 3}"):
            check_database(path)
    finally:
        writer.close()


def test_an_absent_an_empty_and_a_current_file_open(tmp_path):
    check_database(tmp_path / "absent.db")
    empty = tmp_path / "empty.db"
    empty.touch()
    Database(empty).close()
    Database(empty).close()  # now a store of this version
    check_database(empty)
