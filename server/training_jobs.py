"""Training jobs of the REST API (``POST /models/train``): behaviour cloning of the learned
skeleton-search policy (paper, Section "Architecture and Training of the Skeleton Search
Policy") in a worker process of its own, so the server keeps serving while it trains.

A job first collects demonstrations, the solutions LAZY(h_add) found: every solved run of the
store, or the problems of the requested families, generated and solved in the job (the same
code as ``lazytamp policy dataset``), then trains on them as ``lazytamp policy train`` does
(``lazytamp.planner.policy.training.train_dataset``: the validation split takes whole problems
when the sources count their examples) and writes the checkpoint where the model's row says.  Its
progress (phase, examples, epoch, loss, top-1) is kept in the row's metadata, which
``GET /models/{id}/events`` streams; the row ends "ready" or "failed" with the reason.  A job
still training when the server stops is ended with it and marked failed when the server
starts again.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.server.model_store import info_json, models_dir

INTERRUPTED = "the server stopped while the model was training"


class TrainingJobs:
    """The training processes this server started, by model id."""

    def __init__(self, db: Database, db_path: Path, start_method: str = "spawn") -> None:
        self.db = db
        self.db_path = db_path
        self._context: Any = multiprocessing.get_context(start_method)  # typed BaseContext
        self._processes: dict[int, BaseProcess] = {}
        with db.write() as conn:
            queries.fail_unfinished_trainings(conn, INTERRUPTED)

    def start(self, model_id: int, request: Any) -> None:
        process = self._context.Process(
            target=run_job,
            args=(str(self.db_path), model_id, request.model_dump(mode="json")),
            name=f"lazytamp-train-{model_id}",
            daemon=True,
        )
        process.start()
        self._processes[model_id] = process
        with self.db.write() as conn:
            queries.update_model(conn, model_id, worker_pid=process.pid)

    def stop(self, model_id: int, timeout: float = 5.0) -> bool:
        """End the job training ``model_id`` (if this server runs one); whether one ran."""
        process = self._processes.pop(model_id, None)
        if process is None:
            return False
        if process.is_alive():
            process.terminate()
            process.join(timeout)
            if process.is_alive():
                process.kill()
                process.join(timeout)
        return True

    def running(self) -> list[int]:
        return [m for m, p in self._processes.items() if p.is_alive()]

    def close(self) -> None:
        """Stop every job (the server is stopping); their models are marked failed."""
        ids = list(self._processes)
        for model_id in ids:
            self.stop(model_id)
        if ids:
            with self.db.write() as conn:
                for model_id in ids:
                    row = queries.get_model(conn, model_id)
                    if row is not None and row["status"] == "training":
                        queries.update_model(conn, model_id, status="failed", message=INTERRUPTED)


def _progress(db: Database, model_id: int, metadata: dict[str, Any], **figures: Any) -> None:
    metadata["progress"] = {**figures, "t": time.time()}
    with db.write() as conn:
        queries.update_model(conn, model_id, metadata=metadata)


def collect_demonstrations(db_path: Path, request: dict[str, Any], out: Path) -> None:
    """Write the demonstrations a job learns from into ``out`` (dataset files), as
    ``lazytamp policy dataset`` does: generated problems of the requested families, or every
    solved run of the store."""
    from lazytamp.server.commands import policy

    generate = request.get("generate")
    if generate:
        for family in generate["families"]:
            args = argparse.Namespace(
                domain=generate.get("domain"),
                family=family,
                split=generate["split"],
                count=generate["count"],
                seed=generate["seed"],
                time_limit=generate["time_limit"],
                from_db=None,
                out=out,
                quiet=True,
            )
            policy.collect(args)
    else:
        policy.collect(argparse.Namespace(from_db=db_path, out=out, quiet=True))


def run_job(db_path: str, model_id: int, request: dict[str, Any]) -> None:
    """The training process: demonstrations, then training, then the row marked ready (or
    failed with the reason)."""
    import torch

    torch.set_num_threads(1)
    db = Database(Path(db_path))
    metadata: dict[str, Any] = {"request": request}
    try:
        row = queries.get_model(db.read(), model_id)
        if row is None:
            return  # deleted before the job started
        checkpoint = Path(row["path"])
        data = models_dir(Path(db_path)) / f"{row['name']}.data"
        _progress(db, model_id, metadata, phase="demonstrations")
        collect_demonstrations(Path(db_path), request, data)
        report = _train(db, model_id, metadata, data, checkpoint, request)
        metadata["info"] = info_json(report.info)
        with db.write() as conn:
            queries.update_model(conn, model_id, status="ready", metadata=metadata, message="")
    except Exception as exc:  # the job's outcome is the row: any failure is reported there
        with db.write() as conn:
            queries.update_model(
                conn, model_id, status="failed", message=f"{type(exc).__name__}: {exc}"
            )
    finally:
        db.close()


def _train(
    db: Database,
    model_id: int,
    metadata: dict[str, Any],
    data: Path,
    checkpoint: Path,
    request: dict[str, Any],
) -> Any:
    from lazytamp.planner.policy.dataset import load_datasets
    from lazytamp.planner.policy.training import train_dataset

    files = sorted(data.glob("*.npz"))
    if not files:
        raise ValueError(
            "no demonstrations: no solved run to learn from"
            if not request.get("generate")
            else "no demonstrations: none of the generated problems was solved"
        )
    dataset = load_datasets(files)
    _progress(db, model_id, metadata, phase="training", examples=len(dataset.examples))

    def on_epoch(figures: Any) -> None:
        _progress(
            db,
            model_id,
            metadata,
            phase="training",
            examples=len(dataset.examples),
            epoch=figures.epoch,
            loss=figures.loss,
            top1=figures.top1,
            validation_loss=figures.validation_loss,
            validation_top1=figures.validation_top1,
        )

    return train_dataset(
        dataset,
        epochs=request["epochs"],
        seed=request["seed"],
        out_path=checkpoint,
        datasets=[str(f) for f in files],
        progress=False,
        on_epoch=on_epoch,
    )
