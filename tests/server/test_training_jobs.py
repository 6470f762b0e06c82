"""Training jobs (``POST /models/train``): demonstrations from the store's solved runs, a
checkpoint written where the model's row says, progress in the row, "ready" at the end; the
validation split takes whole problems (as ``lazytamp policy train``); a job with nothing to
learn from ends "failed" with the reason; a job started as a process of its own by
``TrainingJobs`` reaches "ready" while the caller goes on."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from lazytamp.db import Database, queries
from lazytamp.planner.policy.checkpoint import load_model, read_checkpoint_info
from lazytamp.planner.policy.dataset import Dataset, save_dataset
from lazytamp.server import training_jobs
from lazytamp.server.model_store import ModelStore, models_dir
from lazytamp.server.models import TrainRequest
from lazytamp.server.training_jobs import INTERRUPTED, TrainingJobs, run_job
from tests.planner.policy.synthetic import OPERATORS, examples
from tests.server.test_policy_cli import _store_with_runs


def _store(tmp_path: Path) -> tuple[Path, Database, ModelStore]:
    path = tmp_path / "lazytamp.db"
    _store_with_runs(path)
    db = Database(path)
    return path, db, ModelStore(db, models_dir(path))


def _finished_job(path: Path, request: TrainRequest) -> dict[str, Any]:
    """The model row of a training job of ``request`` on the store at ``path``, run to its end
    in this process."""
    db = Database(path)
    data = request.model_dump(mode="json")
    model_id = ModelStore(db, models_dir(path)).start_training(request.name, data)
    run_job(str(path), model_id, data)
    row = queries.get_model(db.read(), model_id)
    db.close()
    return row


def test_a_job_learns_from_the_stored_runs(tmp_path):
    path, db, store = _store(tmp_path)
    request = TrainRequest(name="m1", epochs=3, seed=2)
    model_id = store.start_training("m1", request.model_dump(mode="json"))
    run_job(str(path), model_id, request.model_dump(mode="json"))
    row = queries.get_model(db.read(), model_id)
    assert row["status"] == "ready", row["message"]
    progress = row["metadata"]["progress"]
    assert progress["phase"] == "training" and progress["epoch"] >= 1
    assert progress["examples"] > 0
    model, info = load_model(row["path"])
    assert info.seed == 2 and info.data.examples == progress["examples"]
    assert store.record(row)["info"]["operators"] == list(info.operators)
    assert "m1" in store.names()
    db.close()


def test_a_jobs_validation_split_takes_whole_problems(tmp_path, monkeypatch):
    """Demonstrations of 6 problems, 5 examples each, one source per problem counting its
    examples: the default fraction 0.1 holds out one whole problem (5 examples), where a split
    by example would hold out 3."""

    def collect(db_path: Path, request: dict, out: Path) -> None:
        for k in range(6):
            source = {"name": f"p{k}", "examples": 5}
            save_dataset(out / f"p{k}", Dataset(tuple(examples(5, seed=k)), OPERATORS, (source,)))

    monkeypatch.setattr(training_jobs, "collect_demonstrations", collect)
    row = _finished_job(tmp_path / "fresh.db", TrainRequest(name="m5", epochs=1))
    assert row["status"] == "ready", row["message"]
    info = read_checkpoint_info(row["path"])
    assert info.hyperparameters["split"] == "by group"
    assert (info.data.examples, info.data.training, info.data.validation) == (30, 25, 5)
    assert [s["name"] for s in info.data.sources] == [f"p{k}" for k in range(6)]


def test_a_job_without_demonstrations_fails_with_the_reason(tmp_path):
    row = _finished_job(tmp_path / "empty.db", TrainRequest(name="m2", epochs=1))
    assert row["status"] == "failed" and "no demonstrations" in row["message"]


def test_a_job_runs_in_its_own_process(tmp_path):
    path, db, store = _store(tmp_path)
    jobs = TrainingJobs(db, path)
    request = TrainRequest(name="m3", epochs=2)
    model_id = store.start_training("m3", request.model_dump(mode="json"))
    jobs.start(model_id, request)
    assert queries.get_model(db.read(), model_id)["worker_pid"] not in (None, 0)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        row = queries.get_model(db.read(), model_id)
        if row["status"] != "training":
            break
        time.sleep(0.5)
    assert row["status"] == "ready", row["message"]
    jobs.close()
    db.close()


def test_a_stopped_job_is_failed_and_a_restart_fails_leftovers(tmp_path):
    path, db, store = _store(tmp_path)
    jobs = TrainingJobs(db, path)
    request = TrainRequest(name="m4", epochs=1000)
    model_id = store.start_training("m4", request.model_dump(mode="json"))
    jobs.start(model_id, request)
    jobs.close()  # the server stops while the job trains
    row = queries.get_model(db.read(), model_id)
    assert row["status"] == "failed" and row["message"] == INTERRUPTED
    with db.write() as conn:  # a row left "training" by a server that died
        queries.update_model(conn, model_id, status="training")
    TrainingJobs(db, path)
    assert queries.get_model(db.read(), model_id)["status"] == "failed"
    db.close()


def test_a_job_learns_from_generated_problems(tmp_path):
    source = {"domain": "pickplace2d", "families": ["growing"], "count": 2, "time_limit": 20}
    row = _finished_job(tmp_path / "fresh.db", TrainRequest(name="gen", epochs=2, generate=source))
    assert row["status"] == "ready", row["message"]
    _, info = load_model(row["path"])
    assert {s["family"] for s in info.data.sources} == {"growing"}
    assert len(info.data.sources) == 2 and info.data.examples > 0
