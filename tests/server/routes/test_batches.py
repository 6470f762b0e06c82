"""GET /batches/{id}: the batch's counts per status; 404 for an unknown batch."""

from __future__ import annotations

from lazytamp.server.routes import batches

from .conftest import add_problem, add_runs


def test_batch_summary_and_unknown_batch(make_client, db):
    client = make_client(batches)
    batch, ids = add_runs(db, add_problem(db), n=3)
    body = client.get(f"/batches/{batch}").json()
    assert body["id"] == batch and body["total"] == 3 and body["done"] == 0
    assert body["counts"]["queued"] == 3 and not body["finished"]
    r = client.get("/batches/999")
    assert r.status_code == 404 and "999" in r.json()["detail"]
