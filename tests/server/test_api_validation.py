"""Bad input to the REST API: each a 4xx with a message naming the problem, never a 500.

Against a real uvicorn server on a free port (no runs are executed here).
"""

from __future__ import annotations

import httpx
import pytest

from tests.server.conftest import live_server


@pytest.fixture
def client(make_config):
    with live_server(make_config(workers=1, max_batch_runs=10, max_body_bytes=20_000)) as url:
        with httpx.Client(base_url=url, timeout=10) as c:
            yield c


def _problem_id(client: httpx.Client) -> int | None:
    """A stored problem (runs need one) -- only when a domain with a generator is installed."""
    r = client.post("/problems/generate", json={"family": "growing", "count": 1, "seed": 0})
    return r.json()["ids"][0] if r.status_code == 201 else None


def test_health_and_openapi(client):
    h = client.get("/health").json()
    assert h["status"] == "ok" and h["schema_version"] >= 1
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/problems", "/runs", "/runs/{run_id}/events", "/batches/{batch_id}"} <= set(paths)


def test_malformed_json(client):
    r = client.post(
        "/problems", content=b'{"domain": ', headers={"content-type": "application/json"}
    )
    assert r.status_code == 422 and "malformed JSON" in r.json()["detail"]
    r = client.post("/runs", content=b"[1, 2", headers={"content-type": "application/json"})
    assert r.status_code == 422 and "malformed JSON" in r.json()["detail"]


def test_wrong_types_name_the_field(client):
    r = client.post("/runs", json={"problems": ["x"], "time_limit": 1})
    assert r.status_code == 422 and "problems[0]" in r.json()["detail"]
    r = client.post("/runs", json={"problems": [1], "time_limit": "soon"})
    assert r.status_code == 422 and "time_limit" in r.json()["detail"]
    r = client.post("/runs", json={"problems": [1], "configs": [{"search": "dfs"}]})
    assert r.status_code == 422 and "configs[0].search" in r.json()["detail"]
    r = client.post("/runs", json={"problems": [1], "configs": [{"bogus": 1}]})
    assert r.status_code == 422 and "configs[0].bogus" in r.json()["detail"]
    r = client.post("/problems", json={"domain": "pickplace2d", "scene": 3, "goal": []})
    assert r.status_code == 422 and "scene" in r.json()["detail"]
    r = client.post("/problems", json={"domain": "nowhere", "scene": {}, "goal": []})
    assert r.status_code == 422 and "unknown domain 'nowhere'" in r.json()["detail"]
    r = client.get("/runs", params={"status": "sleeping"})
    assert r.status_code == 422 and "status" in r.json()["detail"]
    r = client.get("/runs", params={"limit": 0})
    assert r.status_code == 422 and "limit" in r.json()["detail"]


def test_unknown_family_and_ids(client):
    r = client.post("/problems/generate", json={"family": "no-such-family", "count": 2})
    assert r.status_code == 422 and "unknown family 'no-such-family'" in r.json()["detail"]
    r = client.post("/problems/generate", json={"family": "growing", "count": 100000})
    assert r.status_code == 422 and "count" in r.json()["detail"]
    for path in (
        "/problems/999",
        "/runs/999",
        "/runs/999/tree",
        "/runs/999/feasibility",
        "/batches/999",
        "/runs/999/events",
    ):
        r = client.get(path)
        assert r.status_code == 404 and "999" in r.json()["detail"], path
    assert client.post("/runs/999/cancel").status_code == 404
    assert client.delete("/problems/999").status_code == 404
    r = client.post("/runs", json={"problems": [424242], "time_limit": 1})
    assert r.status_code == 422 and "unknown problem id(s) 424242" in r.json()["detail"]
    r = client.post("/runs", json={"time_limit": 1})
    assert r.status_code == 422 and "problems" in r.json()["detail"]


def test_batch_and_body_bounds(client):
    r = client.post("/runs", json={"problems": [1, 2, 3], "configs": [{}, {}], "seeds": [0, 1]})
    assert r.status_code == 422 and "batch too large" in r.json()["detail"]
    r = client.post("/runs", json={"problems": [1], "time_limit": 1e9})
    assert r.status_code == 422 and "time_limit" in r.json()["detail"]
    big = {"domain": "pickplace2d", "scene": {"pad": "x" * 50_000}, "goal": []}
    r = client.post("/problems", json=big)
    assert r.status_code == 413 and "too large" in r.json()["detail"]

    def chunks():  # no content-length: the bound still holds
        for _ in range(50):
            yield b"x" * 1000

    r = client.post("/problems", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413


def test_token_required_on_writes(make_config, tmp_path):
    config = make_config(workers=1, token="s3cret", db_path=tmp_path / "tok.db")
    with live_server(config) as url, httpx.Client(base_url=url, timeout=10) as c:
        assert c.get("/health").status_code == 200  # reads stay open
        for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": "s3cret"}):
            r = c.post("/runs", json={"problems": [1]}, headers=headers)
            assert r.status_code == 401 and "token" in r.json()["detail"]
            assert r.headers["www-authenticate"] == "Bearer"
        r = c.post("/runs", json={"problems": [1]}, headers={"Authorization": "Bearer s3cret"})
        assert r.status_code == 422  # authenticated; now the unknown problem is the complaint


def test_problem_documents_are_data_only_and_checked_by_their_domain(client):
    from lazytamp.domains.pickplace2d.plugin import PLUGIN

    doc = PLUGIN.generate("growing", "train", 1, 0)[0].model_dump(mode="json")
    r = client.post("/problems", json={**doc, "streams": {"grasp": "os.system"}})
    assert r.status_code == 422 and "streams" in r.json()["detail"]
    bad = {**doc, "scene": {**doc["scene"], "regions": []}}
    r = client.post("/problems", json=bad)
    assert r.status_code == 422 and "regions" in r.json()["detail"], r.json()
    r = client.post("/problems", json={**doc, "goal": [["on", "b1", "green"]]})
    assert r.status_code == 422 and "goal.0" in r.json()["detail"], r.json()

    r = client.post("/problems", json=doc)
    assert r.status_code == 201
    pid = r.json()["id"]
    got = client.get(f"/problems/{pid}").json()
    assert got["document"]["scene"] == doc["scene"] and got["family"] == "growing"
    ids = client.post(
        "/problems/generate", json={"family": "growing", "split": "test", "count": 3, "seed": 2}
    ).json()["ids"]
    page = client.get("/problems", params={"split": "test", "limit": 2, "offset": 1}).json()
    assert page["total"] == 3 and [p["id"] for p in page["problems"]] == ids[1:]
    r = client.post("/problems/generate", json={"family": "growing", "split": "validation"})
    assert r.status_code == 422 and "split" in r.json()["detail"]
