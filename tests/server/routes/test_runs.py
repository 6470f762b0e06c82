"""/runs: a batch is problems x configs x seeds of typed solver configurations, stored as the
model's JSON; cancel goes to the scheduler."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lazytamp.db import queries
from lazytamp.server import model_store
from lazytamp.server.models import SolverConfig
from lazytamp.server.routes import runs

from .conftest import add_problem, add_runs


@pytest.fixture
def client(make_client):
    return make_client(runs, max_batch_runs=8, max_page=50)


def test_a_batch_stores_each_config_as_the_models_json(client, db, scheduler):
    pid = add_problem(db)
    body = {
        "problems": [pid],
        "configs": [{}, {"search": "beam", "beam_width": 3}],
        "seeds": [0, 1],
    }
    r = client.post("/runs", json=body)
    assert r.status_code == 201
    ids = r.json()["runs"]
    assert len(ids) == 4 and scheduler.woken == 1
    with db.write() as conn:
        claimed = [queries.claim_next_run(conn) for _ in ids]
    configs = [SolverConfig.model_validate_json(c.config_json) for c in claimed]
    assert [c.lazy_config().search for c in configs] == ["bfs", "bfs", "beam", "beam"]
    assert json.loads(claimed[0].config_json) == SolverConfig().model_dump(mode="json")
    assert [c.seed for c in claimed] == [0, 1, 0, 1]
    run = client.get(f"/runs/{ids[2]}").json()
    assert run["config"]["beam_width"] == 3 and run["status"] == "running"


def test_named_configurations_queue_and_show_policy_and_model(client, db, monkeypatch):
    """A run's stored configuration names its policy and model (and the named configuration it
    started from), and GET /runs/{id} shows them.  "gat" is stood in for by a hand-built
    policy registered under that name (the learned policy registers itself elsewhere)."""
    from tests.planner.registered_policy import FixedPolicy, register_policies

    register_policies(monkeypatch, gat=lambda problem, model: FixedPolicy({}))
    # a REST config may name a packaged or stored model only (never a server path)
    monkeypatch.setattr(
        model_store, "packaged_models", lambda: {"default": Path("d.pt"), "other": Path("o.pt")}
    )
    pid = add_problem(db)
    body = {
        "problems": [pid],
        "configs": [
            "beam1",
            {"name": "beam10", "model": "other"},
            {"name": "search-only", "n_max": 3},
            {"priority": "levints", "policy": "gat", "model": "default"},
        ],
    }
    r = client.post("/runs", json=body)
    assert r.status_code == 201, r.json()
    runs_ = [client.get(f"/runs/{i}").json()["config"] for i in r.json()["runs"]]
    shown = [(c["name"], c["search"], c["beam_width"], c["policy"], c["model"]) for c in runs_]
    assert shown == [
        ("beam1", "beam", 1, "gat", "default"),
        ("beam10", "beam", 10, "gat", "other"),
        ("search-only", "bfs", 1, "uniform", None),
        (None, "bfs", 1, "gat", "default"),
    ]
    assert runs_[2]["n_max"] == 3 and runs_[2]["priority"] == "levints"
    one = client.post("/runs", json={"problem": pid, "config": "policy-only"})
    assert one.status_code == 201
    cfg = client.get(f"/runs/{one.json()['runs'][0]}").json()["config"]
    assert (cfg["search"], cfg["policy"], cfg["model"]) == ("policy_only", "gat", "default")


def test_unknown_named_configuration_is_a_422_naming_the_field(client, db):
    pid = add_problem(db)
    for body, where in (
        ({"problem": pid, "config": "beam2"}, "config.name"),
        ({"problem": pid, "configs": ["beam1", {"name": "nope"}]}, "configs[1].name"),
    ):
        r = client.post("/runs", json=body)
        assert r.status_code == 422, r.json()
        detail = r.json()["detail"]
        assert f"{where}: " in detail and "'lazy-hadd'" in detail and "'search-only'" in detail
    r = client.post("/runs", json={"problem": pid, "config": {"search": "policy_only"}})
    assert r.status_code == 422 and "config.priority: " in r.json()["detail"]
    assert client.get("/runs").json()["total"] == 0


def test_bad_requests_name_the_field(client, db):
    pid = add_problem(db)
    cases = [
        ({"problems": [pid], "configs": [{"search": "dfs"}]}, "configs[0].search"),
        ({"problems": [pid], "config": {"bogus": 1}}, "config.bogus"),
        ({"problems": [pid], "config": {"n_max": 0}}, "config.n_max"),
        ({"problems": [pid], "config": {}, "configs": [{}]}, "either 'config' or 'configs'"),
        ({"problem": pid, "problems": [pid]}, "either 'problem' or 'problems'"),
        ({"problems": [pid], "seed": 1, "seeds": [1]}, "either 'seed' or 'seeds'"),
        ({}, "problems: give 'problem'"),
        ({"problems": [pid], "seeds": list(range(9))}, "batch too large"),
        ({"problems": [pid], "time_limit": 1e9}, "time_limit: at most"),
        ({"problems": [pid, 4242]}, "unknown problem id(s) 4242"),
    ]
    for body, expected in cases:
        r = client.post("/runs", json=body)
        assert r.status_code == 422 and expected in r.json()["detail"], (body, r.json())
    assert client.get("/runs").json()["total"] == 0


def test_list_filter_and_cancel(client, db, scheduler):
    pid = add_problem(db)
    batch, ids = add_runs(db, pid, n=3)
    page = client.get("/runs", params={"batch": batch, "limit": 2, "offset": 1}).json()
    assert page["total"] == 3 and [r["id"] for r in page["runs"]] == ids[1:]
    r = client.get("/runs", params={"status": "sleeping"})
    assert r.status_code == 422 and r.json()["detail"].startswith("query.status: Input should be")
    assert client.get("/runs", params={"limit": 51}).status_code == 422
    assert client.post(f"/runs/{ids[0]}/cancel").json() == {"id": ids[0], "status": "cancelled"}
    assert scheduler.cancelled == [ids[0]]
    assert client.post("/runs/999/cancel").status_code == 404 and scheduler.cancelled == [ids[0]]
    assert client.get("/runs/999").status_code == 404


def test_writes_need_the_token_reads_do_not(make_client, db):
    client = make_client(runs, token="s3cret")
    pid = add_problem(db)
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": "s3cret"}):
        r = client.post("/runs", json={"problems": [pid]}, headers=headers)
        assert r.status_code == 401 and "token" in r.json()["detail"]
        assert r.headers["www-authenticate"] == "Bearer"
    assert client.get("/runs").status_code == 200
    r = client.post("/runs", json={"problems": [pid]}, headers={"Authorization": "Bearer s3cret"})
    assert r.status_code == 201


def test_list_newest_first(client, db):
    pid = add_problem(db)
    _, ids = add_runs(db, pid, n=3)
    page = client.get("/runs", params={"order": "desc", "limit": 2}).json()
    assert page["total"] == 3 and [r["id"] for r in page["runs"]] == ids[::-1][:2]
    page = client.get("/runs", params={"order": "desc", "offset": 2}).json()
    assert [r["id"] for r in page["runs"]] == ids[:1]
    assert [r["id"] for r in client.get("/runs").json()["runs"]] == ids  # oldest first by default
    r = client.get("/runs", params={"order": "sideways"})
    assert r.status_code == 422 and "order" in r.json()["detail"]


def test_a_listed_run_with_a_non_finite_time_reads_null(client, db):
    pid = add_problem(db)
    _, ids = add_runs(db, pid, n=1)
    with db.write() as conn:
        queries.finish_run(
            conn,
            ids[0],
            status="failed",
            message="x",
            planner_seconds=float("inf"),
        )
    r = client.get("/runs")
    assert r.status_code == 200 and "Infinity" not in r.text and "NaN" not in r.text
    assert r.json()["runs"][0]["planner_seconds"] is None
