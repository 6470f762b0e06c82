"""SQLite storage of the workbench (stdlib ``sqlite3``): schema and migrations, queries, Φ."""

from lazytamp.db.connection import Database, connect, transaction
from lazytamp.db.schema import SCHEMA_VERSION, migrate

__all__ = ["Database", "SCHEMA_VERSION", "connect", "migrate", "transaction"]
