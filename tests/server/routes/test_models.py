"""/models: packaged and stored policy checkpoints; an upload is checked before it is kept
(a checkpoint of another encoding version is refused by name and leaves nothing behind); a
run's configuration may name only a usable model; delete removes the row and the file."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import torch

from lazytamp.db import queries
from lazytamp.planner.policy.checkpoint import CheckpointInfo, save_checkpoint
from lazytamp.planner.policy.graph import ENCODING_VERSION
from lazytamp.planner.policy.model import NetworkShape, PolicyNetwork
from lazytamp.server.model_store import models_dir
from lazytamp.server.routes import models, runs

from .conftest import add_problem


class FakeJobs:
    def __init__(self) -> None:
        self.started: list[int] = []
        self.stopped: list[int] = []

    def start(self, model_id, request) -> None:
        self.started.append(model_id)

    def stop(self, model_id) -> bool:
        self.stopped.append(model_id)
        return True


@pytest.fixture
def jobs() -> FakeJobs:
    return FakeJobs()


@pytest.fixture
def client(make_client, jobs):
    c = make_client(models)
    c.app.dependency_overrides[models.get_jobs] = lambda: jobs
    return c


def checkpoint_bytes(tmp_path: Path, version: int = ENCODING_VERSION) -> bytes:
    torch.manual_seed(0)
    operators = ("pick", "place")
    info = CheckpointInfo(version, operators, NetworkShape(max_arity=2).as_dict(), seed=1)
    model = PolicyNetwork(operators, NetworkShape(max_arity=2))
    path = save_checkpoint(tmp_path / f"v{version}.pt", model, dataclasses.replace(info))
    return path.read_bytes()


def test_upload_list_and_delete(client, tmp_path):
    r = client.post("/models?name=mine", content=checkpoint_bytes(tmp_path))
    assert r.status_code == 201, r.text
    record = r.json()
    assert record["name"] == "mine" and record["status"] == "ready"
    assert record["info"]["operators"] == ["pick", "place"] and record["info"]["seed"] == 1
    stored = models_dir(tmp_path / "routes.db") / "mine.pt"
    assert stored.is_file()
    listed = client.get("/models").json()["models"]
    assert [m["name"] for m in listed if not m["packaged"]] == ["mine"]
    assert all(m["id"] is None for m in listed if m["packaged"])
    assert client.get(f"/models/{record['id']}").json()["name"] == "mine"
    r = client.delete(f"/models/{record['id']}")
    assert r.status_code == 200 and r.json()["deleted"] is True
    assert not stored.exists()
    assert client.get(f"/models/{record['id']}").status_code == 404
    assert client.delete(f"/models/{record['id']}").status_code == 404


def test_a_checkpoint_of_another_encoding_is_refused_by_name_and_not_kept(client, tmp_path):
    r = client.post("/models?name=old", content=checkpoint_bytes(tmp_path, ENCODING_VERSION + 7))
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "body" in detail and f"encoding version {ENCODING_VERSION + 7}" in detail
    assert "this lazytamp reads" in detail
    assert client.get("/models").json()["models"] == [
        m for m in client.get("/models").json()["models"] if m["packaged"]
    ]
    folder = models_dir(tmp_path / "routes.db")
    assert not folder.exists() or not list(folder.iterdir())


@pytest.mark.parametrize(
    ("name", "body", "needle"),
    [
        ("x", b"", "body: empty"),
        ("x", b"not a zip at all", "not a torch checkpoint"),
        ("../evil", b"PK", "not a model name"),
        ("default", b"PK", "packaged model"),
    ],
)
def test_bad_uploads_name_the_problem(client, name, body, needle):
    r = client.post(f"/models?name={name}", content=body)
    assert r.status_code == 422 and needle in r.json()["detail"], r.text


def test_a_name_is_taken_once(client, tmp_path):
    data = checkpoint_bytes(tmp_path)
    assert client.post("/models?name=m", content=data).status_code == 201
    r = client.post("/models?name=m", content=data)
    assert r.status_code == 422 and "exists" in r.json()["detail"]


def test_training_requests_are_checked_and_started(client, jobs):
    r = client.post("/models/train", json={"name": "t1", "epochs": 0})
    assert r.status_code == 422 and "epochs" in r.text
    r = client.post("/models/train", json={"name": "t1", "generate": {"families": []}})
    assert r.status_code == 422 and "families" in r.text
    r = client.post("/models/train", json={"name": "t1", "epochs": 3})
    assert r.status_code == 202 and r.json()["status"] == "training"
    assert jobs.started == [r.json()["id"]]
    assert client.delete(f"/models/{r.json()['id']}").status_code == 200
    assert jobs.stopped == [r.json()["id"]]


def test_a_run_may_name_only_a_usable_model(make_client, client, db, tmp_path):
    run_client = make_client(runs)
    pid = add_problem(db)
    body = {"problem": pid, "config": {"priority": "levints", "policy": "gat", "model": "nope"}}
    r = run_client.post("/runs", json=body)
    assert r.status_code == 422 and "no model called 'nope'" in r.json()["detail"]
    assert client.post("/models?name=mine", content=checkpoint_bytes(tmp_path)).status_code == 201
    body["config"]["model"] = "mine"
    r = run_client.post("/runs", json=body)
    assert r.status_code == 201, r.text
    run = run_client.get(f"/runs/{r.json()['runs'][0]}").json()
    assert run["config"]["model"] == "mine" and run["config"]["policy"] == "gat"
    client.post("/models/train", json={"name": "busy"})
    body["config"]["model"] = "busy"
    r = run_client.post("/runs", json=body)
    assert r.status_code == 422 and "'busy' is training" in r.json()["detail"]


def test_a_models_events_end_with_its_status(client, db, tmp_path):
    record = client.post("/models?name=mine", content=checkpoint_bytes(tmp_path)).json()

    def frames() -> list[list[str]]:
        r = client.get(f"/models/{record['id']}/events")
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
        return [f.splitlines() for f in r.text.split("\n\n") if f]

    (end,) = frames()  # an upload has no training progress: its status at once
    assert end[0] == "event: end" and json.loads(end[1].removeprefix("data: "))["status"] == "ready"
    with db.write() as conn:
        row = queries.get_model(conn, record["id"])
        metadata = {**row["metadata"], "progress": {"phase": "training", "epoch": 3}}
        queries.update_model(conn, record["id"], metadata=metadata)
    progress, end = frames()
    assert progress[0] == "event: progress" and end[0] == "event: end"
    assert json.loads(progress[1].removeprefix("data: "))["progress"]["epoch"] == 3
    assert client.get("/models/999/events").status_code == 404
