"""The learned policy end to end, as a user of the workbench would use it, on a few tiny
problems of the 2-D pick-and-place domain: demonstrations -> training -> a solve guided by the
new model, once on the command line and once over REST (a training job on the store's solved
runs, then a run that names the stored model)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import httpx

from lazytamp.server.cli import main
from tests.server.conftest import live_server, wait_runs

DOMAIN, FAMILY = "pickplace2d", "growing"


def test_dataset_train_solve_on_the_command_line(tmp_path: Path, capsys) -> None:
    data, model = tmp_path / "data", tmp_path / "m.pt"
    common = ["--domain", DOMAIN, "--split", "train", "--seed", "0", "--quiet"]
    argv = ["policy", "dataset", "--family", FAMILY, "--count", "3", "--out", str(data)]
    assert main([*argv, *common, "--time-limit", "20"]) == 0
    assert "solved 3/3" in capsys.readouterr().out
    train = ["policy", "train", str(data), "--out", str(model), "--epochs", "5", "--quiet"]
    assert main(train) == 0
    problems = tmp_path / "problems"
    generate = ["generate", "--domain", DOMAIN, "--family", FAMILY, "--split", "test"]
    assert main([*generate, "--count", "1", "--seed", "0", "--out", str(problems)]) == 0
    (problem,) = sorted(problems.glob("*.json"))
    plan = tmp_path / "plan.json"
    solve = ["solve", str(problem), "--priority", "levints", "--policy", "gat"]
    assert main([*solve, "--model", str(model), "--time-limit", "90", "--json", str(plan)]) == 0
    out = json.loads(plan.read_text())
    stats = out["stats"]
    assert stats["status"] == "solved" and stats["config"]["model"] == str(model)
    assert stats["config"]["policy"] == "gat" and not out["violations"]


def _wait_model(client: httpx.Client, model_id: int, timeout: float = 240) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        record = client.get(f"/models/{model_id}").json()
        if record["status"] != "training":
            return record
        time.sleep(0.5)
    raise AssertionError(f"model {model_id} still training after {timeout} s")


def test_train_over_rest_then_run_with_the_stored_model(make_config) -> None:
    with live_server(make_config(workers=1)) as url, httpx.Client(base_url=url, timeout=30) as c:
        r = c.post("/problems/generate", json={"domain": DOMAIN, "family": FAMILY, "count": 2})
        assert r.status_code == 201, r.text
        ids = r.json()["ids"]
        runs = c.post("/runs", json={"problems": ids, "time_limit": 20}).json()["runs"]
        assert all(run["status"] == "solved" for run in wait_runs(c, runs, timeout=120))
        r = c.post("/models/train", json={"name": "mine", "epochs": 4, "seed": 1})
        assert r.status_code == 202, r.text
        record = _wait_model(c, r.json()["id"])
        assert record["status"] == "ready", record["message"]
        assert record["info"]["data"]["examples"] > 0 and record["info"]["seed"] == 1
        assert "mine" in [m["name"] for m in c.get("/models").json()["models"]]
        config = {"priority": "levints", "policy": "gat", "model": "mine"}
        # a wall-clock limit well above the few seconds it takes: the assertion is about the
        # stored model guiding a run, and a loaded CI machine must not turn it into a timeout
        r = c.post("/runs", json={"problem": ids[0], "config": config, "time_limit": 90})
        assert r.status_code == 201, r.text
        (run,) = wait_runs(c, r.json()["runs"], timeout=180)
        assert run["status"] == "solved", run["message"]
        assert run["config"]["model"] == "mine" and run["config"]["policy"] == "gat"
