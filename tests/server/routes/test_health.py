"""GET /health: status, version, database, schema version and the scheduler's state (all to
a client with the token or when the server has none; status and version only otherwise)."""

from __future__ import annotations

from lazytamp.db.schema import SCHEMA_VERSION
from lazytamp.server.routes import health


def test_health_reports_the_store_and_the_scheduler(make_client, tmp_path):
    r = make_client(health).get("/health")
    assert r.status_code == 200
    assert r.json() == {
        "status": "ok",
        "version": "0.1.0",  # the app's
        "db": str(tmp_path / "routes.db"),
        "schema_version": SCHEMA_VERSION,
        "scheduler": {"workers": 0, "busy": 0},
        "viser_port": None,  # no 3D view in a bare app
    }


def test_health_without_the_token_says_only_status_and_version(make_client):
    client = make_client(health, token="t0k")
    assert client.get("/health").json() == {"status": "ok", "version": "0.1.0"}
    full = client.get("/health", headers={"Authorization": "Bearer t0k"}).json()
    assert full["db"] and full["scheduler"] == {"workers": 0, "busy": 0}


def test_health_answers_on_the_event_loop():
    import inspect

    assert inspect.iscoroutinefunction(health.health)
