"""GET /health: status, database, schema version and the scheduler's state."""

from __future__ import annotations

from lazytamp.db.schema import SCHEMA_VERSION
from lazytamp.server.routes import health


def test_health_reports_the_store_and_the_scheduler(make_client, tmp_path):
    r = make_client(health).get("/health")
    assert r.status_code == 200
    assert r.json() == {
        "status": "ok",
        "db": str(tmp_path / "routes.db"),
        "schema_version": SCHEMA_VERSION,
        "scheduler": {"workers": 0, "busy": 0},
    }
