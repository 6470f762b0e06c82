"""The trained policy models a server knows: the checkpoints packaged with lazytamp and the
ones stored beside its SQLite file (uploaded or trained by a job), by name.

A stored model is a row of the ``models`` table (name, status, the checkpoint's info as
metadata, the file's path) and a file in the store's models folder (``<db file>.models/``).
An upload is checked with ``read_checkpoint_info`` (encoding version, operator vocabulary,
fields) before anything is kept, so a bad file is refused with the checkpoint's own message
and leaves no row or file behind.  A run's solver configuration names its model
(``SolverConfig.model``); ``resolve`` turns a stored name into its file for the worker and
leaves a packaged name as it is (the planner resolves those itself).
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import sqlite3
import tempfile
from pathlib import Path
from typing import Any

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.planner.policy.checkpoint import (
    DEFAULT_MODEL,
    MODELS,
    CheckpointError,
    CheckpointInfo,
    read_checkpoint_info,
)

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
KIND = "policy"


class ModelError(ValueError):
    """A request about models that cannot be served; the message says why."""


def packaged_models() -> dict[str, Path]:
    """The checkpoints shipped with lazytamp, by name."""
    return {p.stem: p for p in sorted(MODELS.glob("*.pt"))}


def models_dir(db_path: Path) -> Path:
    """Where a store's model files live: a folder beside its SQLite file."""
    return db_path.parent / f"{db_path.name}.models"


def info_json(info: CheckpointInfo) -> dict[str, Any]:
    return dataclasses.asdict(info)


class ModelStore:
    """The models of one store (``db``) and the packaged ones."""

    def __init__(self, db: Database, folder: Path) -> None:
        self.db = db
        self.folder = folder

    def check_name(self, name: str) -> str:
        if not NAME_PATTERN.fullmatch(name):
            raise ModelError(
                f"name: {name!r} is not a model name (1 to 64 letters, digits, '_', '.', '-',"
                " starting with a letter or digit)"
            )
        if name in packaged_models() or name == DEFAULT_MODEL:
            raise ModelError(f"name: {name!r} is a packaged model's name; choose another")
        if queries.model_by_name(self.db.read(), name) is not None:
            raise ModelError(f"name: a model called {name!r} exists; choose another or delete it")
        return name

    def listing(self) -> list[dict[str, Any]]:
        """Every model: the packaged ones first (no id), then the stored ones by id."""
        out: list[dict[str, Any]] = []
        for name, path in packaged_models().items():
            try:
                info: dict[str, Any] | None = info_json(read_checkpoint_info(path))
                status, message = "ready", None
            except CheckpointError as exc:
                info, status, message = None, "failed", str(exc)
            out.append(
                {
                    "id": None,
                    "name": name,
                    "packaged": True,
                    "status": status,
                    "message": message,
                    "info": info,
                }
            )
        out.extend(self.record(r) for r in queries.list_models(self.db.read(), KIND))
        return out

    @staticmethod
    def record(row: dict[str, Any]) -> dict[str, Any]:
        """A stored model as the API shows it (the file's path stays on the server)."""
        return {
            "id": row["id"],
            "name": row["name"],
            "packaged": False,
            "status": row["status"],
            "message": row["message"],
            "created": row["created"],
            "info": row["metadata"].get("info"),
            "progress": row["metadata"].get("progress"),
        }

    def get(self, model_id: int) -> dict[str, Any] | None:
        return queries.get_model(self.db.read(), model_id)

    def add(self, name: str, data: bytes) -> dict[str, Any]:
        """Store an uploaded checkpoint under ``name``; ModelError when the name is taken or
        the bytes are no checkpoint this lazytamp can use (the file is not kept)."""
        self.check_name(name)
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".pt", dir=self.folder)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            try:
                info = read_checkpoint_info(tmp)
            except CheckpointError as exc:
                raise ModelError(f"body: {str(exc).replace(tmp, 'the uploaded file')}") from None
            final = self.folder / f"{name}.pt"
            try:
                with self.db.write() as conn:
                    model_id = queries.add_model(
                        conn, name, KIND, str(final), {"info": info_json(info)}
                    )
                    os.replace(tmp, final)
            except sqlite3.IntegrityError:
                raise ModelError(f"name: a model called {name!r} exists") from None
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        row = self.get(model_id)
        assert row is not None
        return self.record(row)

    def start_training(self, name: str, request: dict[str, Any]) -> int:
        """A "training" row for a job that will write ``<folder>/<name>.pt``."""
        self.check_name(name)
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{name}.pt"
        try:
            with self.db.write() as conn:
                return queries.add_model(
                    conn, name, KIND, str(path), {"request": request}, status="training"
                )
        except sqlite3.IntegrityError:
            raise ModelError(f"name: a model called {name!r} exists") from None

    def delete(self, model_id: int) -> dict[str, Any] | None:
        """Remove a stored model's row and file; the row as it was (None: no such model)."""
        row = self.get(model_id)
        if row is None:
            return None
        with self.db.write() as conn:
            queries.delete_model(conn, model_id)
        for path in (Path(row["path"]), Path(row["path"]).with_suffix(".png")):
            if path.parent == self.folder and path.exists():
                path.unlink()
        data = self.folder / f"{row['name']}.data"  # a training job's demonstrations
        if data.is_dir():
            shutil.rmtree(data)
        return row

    def names(self) -> list[str]:
        """Names a run may use: the packaged models and the stored ready ones."""
        stored = [
            r["name"] for r in queries.list_models(self.db.read(), KIND) if r["status"] == "ready"
        ]
        return [*packaged_models(), *stored]

    def check_usable(self, name: str | None) -> None:
        """ModelError naming the choices when ``name`` is no usable model (None: the default)."""
        if name is None or name in packaged_models():
            return
        row = queries.model_by_name(self.db.read(), name)
        choices = ", ".join(self.names())
        if row is None:
            raise ModelError(f"model: no model called {name!r}; choose one of {choices}")
        if row["status"] != "ready":
            raise ModelError(f"model: {name!r} is {row['status']}; choose one of {choices}")

    def resolve(self, name: str | None) -> str | None:
        """The file a worker loads for ``name``: a stored model's path; a packaged name (or
        None, the default) unchanged."""
        if name is None or name in packaged_models():
            return name
        row = queries.model_by_name(self.db.read(), name)
        return name if row is None else str(row["path"])
