"""/problems: store a document its domain accepts, list, read, generate, delete."""

from __future__ import annotations

import pytest

from lazytamp.domains.registry import get_domain
from lazytamp.server.routes import problems

from .conftest import add_problem, add_runs


@pytest.fixture
def client(make_client):
    return make_client(problems, max_generate=5)


def _doc() -> dict:
    plugin = get_domain("pickplace2d")
    return plugin.generate("growing", "train", 1, 0)[0].model_dump(mode="json")


def test_post_get_list_delete(client, db):
    r = client.post("/problems", json=_doc())
    assert r.status_code == 201
    pid = r.json()["id"]
    got = client.get(f"/problems/{pid}").json()
    assert got["family"] == "growing" and got["document"]["domain"] == "pickplace2d"
    other = add_problem(db, split="test")
    page = client.get("/problems", params={"split": "test"}).json()
    assert page == {"problems": [page["problems"][0]], "total": 1}
    assert page["problems"][0]["id"] == other
    assert client.delete(f"/problems/{pid}").json() == {"deleted": pid}
    assert client.get(f"/problems/{pid}").status_code == 404
    assert client.delete(f"/problems/{pid}").status_code == 404


def test_a_problem_with_queued_runs_is_not_deleted(client, db):
    pid = add_problem(db)
    add_runs(db, pid, n=2)
    r = client.delete(f"/problems/{pid}")
    assert r.status_code == 409 and "2 queued or running" in r.json()["detail"]


def test_bad_documents_name_the_field(client):
    r = client.post("/problems", json={"domain": "nowhere", "scene": {}, "goal": []})
    assert r.status_code == 422 and "unknown domain 'nowhere'" in r.json()["detail"]
    r = client.post("/problems", json={**_doc(), "goal": [["on", "b1", "green"]]})
    assert r.status_code == 422 and "goal.0" in r.json()["detail"]
    r = client.post("/problems", json={"domain": "pickplace2d", "scene": 3, "goal": []})
    assert r.status_code == 422 and "scene" in r.json()["detail"]


def test_generate_stores_the_documents_and_checks_its_bounds(client):
    r = client.post("/problems/generate", json={"family": "growing", "count": 2, "seed": 3})
    assert r.status_code == 201 and len(r.json()["ids"]) == 2
    assert client.get("/problems").json()["total"] == 2
    r = client.post("/problems/generate", json={"family": "growing", "count": 6})
    assert r.status_code == 422 and "count: at most 5" in r.json()["detail"]
    r = client.post("/problems/generate", json={"family": "nope"})
    assert r.status_code == 422 and "unknown family 'nope'" in r.json()["detail"]
    r = client.post("/problems/generate", json={"family": "nope", "domain": "pickplace2d"})
    assert r.status_code == 422 and "of domain 'pickplace2d'" in r.json()["detail"]


def test_page_bounds(client):
    r = client.get("/problems", params={"limit": 0})
    assert r.status_code == 422 and "limit" in r.json()["detail"]
    r = client.get("/problems", params={"limit": 10_000})
    assert r.status_code == 422 and "limit" in r.json()["detail"]
    assert r.json()["errors"][0]["loc"] == ["query", "limit"]


def test_listed_problems_carry_their_domains_summary(client, db):
    r = client.post(
        "/problems/generate",
        json={"domain": "rearrangement", "family": "sorting", "split": "train", "count": 1},
    )
    pid = r.json()["ids"][0]
    broken = add_problem(db)  # a document its domain no longer accepts
    rows = {p["id"]: p for p in client.get("/problems").json()["problems"]}
    assert "document" not in rows[pid]
    summary = rows[pid]["summary"]
    scene = client.get(f"/problems/{pid}").json()["document"]["scene"]
    kinds = [b["kind"] for b in scene["blocks"]]
    assert summary["objects"] == {
        "blocks": kinds.count("block"),
        "blockers": kinds.count("blocker"),
    }
    assert summary["objects"]["blockers"] > 0  # sorting has blockers, each with a home
    assert "at home" in summary["goal_text"] and " on red" in summary["goal_text"]
    assert rows[broken]["summary"] is None


def test_put_edits_a_problem_without_runs_in_place(client, db):
    pid = client.post("/problems", json=_doc()).json()["id"]
    doc = client.get(f"/problems/{pid}").json()["document"]
    before = client.get(f"/problems/{pid}").json()["scene_key"]
    edited = {**doc, "name": "edited", "goal": doc["goal"][:1]}
    r = client.put(f"/problems/{pid}", json=edited)
    assert r.status_code == 200 and r.json() == {"id": pid, "copied": False}
    got = client.get(f"/problems/{pid}").json()
    assert got["name"] == "edited" and got["document"]["goal"] == doc["goal"][:1]
    assert got["scene_key"] == before  # the scene did not change
    assert client.get("/problems").json()["total"] == 1


def test_put_keeps_the_document_runs_were_made_on(client, db):
    pid = client.post("/problems", json=_doc()).json()["id"]
    add_runs(db, pid)
    doc = client.get(f"/problems/{pid}").json()["document"]
    r = client.put(f"/problems/{pid}", json={**doc, "name": "edited"})
    assert r.status_code == 200 and r.json()["copied"] is True
    new = r.json()["id"]
    assert new != pid and client.get(f"/problems/{new}").json()["name"] == "edited"
    assert client.get(f"/problems/{pid}").json()["document"] == doc


def test_put_checks_the_document_and_the_id(client, db):
    pid = client.post("/problems", json=_doc()).json()["id"]
    doc = client.get(f"/problems/{pid}").json()["document"]
    r = client.put(f"/problems/{pid}", json={**doc, "goal": [["on", "nothing", "green"]]})
    assert r.status_code == 422 and "goal" in r.json()["detail"]
    assert client.get(f"/problems/{pid}").json()["document"] == doc
    assert client.put("/problems/999", json=doc).status_code == 404
