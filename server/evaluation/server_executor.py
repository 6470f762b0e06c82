"""The ``server`` executor: an evaluation's runs queued on a running lazytamp server.

``lazytamp evaluate --executor server --address URL`` sends each run over the server's REST API,
so the runs land in that server's store (its page and event streams show them going) and its
own workers do them: the problem document is uploaded once (``POST /problems``), a configuration
naming a checkpoint file of this machine has the file uploaded once (``POST /models``, named by
the file's SHA-256 so a rerun finds it) and names the stored model instead, and each run is a
``POST /runs`` of one problem, configuration, seed and time limit.  At most ``workers`` runs are
queued at a time (the rest wait here, so an interrupted evaluation leaves no backlog on the
server: the runs still queued or running are cancelled).  A finished run's row comes from
``GET /runs/{id}``: the planner's status, its statistics and its plan, which is replayed here
with the domain's validator as a local run's is and written under ``plans/``.  A run still going
well past its limit is cancelled and recorded as ``killed``; a run the server gave up
(``interrupted``, ``cancelled`` by someone else) is recorded with that status.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from lazytamp.db.schema import TERMINAL_STATUSES
from lazytamp.server.client import DEFAULT_SERVER, Client, ClientError
from lazytamp.server.evaluation.executor import _grace
from lazytamp.server.evaluation.runs import (
    RunRow,
    RunTask,
    failed_row,
    planner_row,
    read_document,
    write_plan,
)


class ServerExecutor:
    """Runs queued on the lazytamp server at ``address``, ``workers`` at a time."""

    def __init__(
        self,
        workers: int = 2,
        preload: Sequence[str] = (),
        address: str | None = None,
        poll: float = 0.25,
        grace: float | None = None,
    ) -> None:
        """RuntimeError when the server does not answer ``GET /health``."""
        del preload  # the server's workers import what they need
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.poll = poll
        self.grace = grace
        self.client = Client(address or DEFAULT_SERVER)
        try:
            self.client.get("/health")
        except ClientError as exc:
            raise RuntimeError(str(exc)) from None
        # document path -> (the document, its problem id on the server): each read and sent once
        self._problems: dict[str, tuple[Any, int]] = {}
        self._models: dict[str, str] = {}  # checkpoint path -> stored model name

    def run(self, tasks: Sequence[RunTask]) -> Iterator[RunRow]:
        queue = list(reversed(tasks))
        live: dict[int, tuple[RunTask, Any, float]] = {}  # run id -> task, document, start
        try:
            while queue or live:
                while queue and len(live) < self.workers:
                    task = queue.pop()
                    try:
                        data, run_id = self._submit(task)
                    except (ClientError, OSError, ValueError) as exc:
                        yield failed_row(task, "error", str(exc), 0.0)
                        continue
                    live[run_id] = (task, data, time.monotonic())
                if live:
                    time.sleep(self.poll)
                for run_id in list(live):
                    row = self._collect(run_id, *live[run_id])
                    if row is not None:
                        del live[run_id]
                        yield row
        finally:
            for run_id in live:
                try:
                    self.client.post(f"/runs/{run_id}/cancel", {})
                except ClientError:
                    pass
            self.client.close()

    def _submit(self, task: RunTask) -> tuple[Any, int]:
        """Queue ``task`` on the server: its document (uploaded once), its run id."""
        known = self._problems.get(task.document)
        if known is None:
            data = read_document(task)
            known = self._problems[task.document] = (
                data,
                int(self.client.post("/problems", data)["id"]),
            )
        data, problem = known
        config = json.loads(task.config_json)
        model = config.get("model")
        if isinstance(model, str) and Path(model).is_file():
            config["model"] = self._model(model)
        reply = self.client.post(
            "/runs",
            {
                "problem": problem,
                "config": config,
                "seed": task.seed,
                "time_limit": task.time_limit,
            },
        )
        return data, int(reply["runs"][0])

    def _model(self, path: str) -> str:
        """The name of checkpoint ``path`` in the server's store (uploaded when absent)."""
        name = self._models.get(path)
        if name is not None:
            return name
        blob = Path(path).read_bytes()
        name = "eval-" + hashlib.sha256(blob).hexdigest()[:16]
        stored = {m["name"] for m in self.client.get("/models")["models"]}
        if name not in stored:
            try:
                self.client.request("POST", "/models", params={"name": name}, content=blob)
            except ClientError as exc:
                raise ClientError(f"{path}: {exc}") from None
        self._models[path] = name
        return name

    def _collect(self, run_id: int, task: RunTask, data: Any, started: float) -> RunRow | None:
        """The row of run ``run_id`` once it has ended (None while it goes on)."""
        wall = time.monotonic() - started
        try:
            run = self.client.get(f"/runs/{run_id}")
        except ClientError as exc:
            return failed_row(task, "error", f"run {run_id}: {exc}", wall)
        if run["status"] not in TERMINAL_STATUSES:
            grace = _grace(task.time_limit) if self.grace is None else self.grace
            if wall <= task.time_limit + grace:
                return None
            try:
                self.client.post(f"/runs/{run_id}/cancel", {})
            except ClientError:
                pass
            return failed_row(
                task,
                "killed",
                f"run {run_id} still {run['status']} {wall:.0f} s after it was queued (time"
                f" limit {task.time_limit:g} s): cancelled",
                wall,
            )
        return self._row(run, task, data, wall)

    @staticmethod
    def _row(run: dict[str, Any], task: RunTask, data: Any, wall: float) -> RunRow:
        stats = run.get("stats") or {}
        status = run["status"]
        if status == "failed":
            status = run.get("result_status") or "error"
        solution = run.get("plan") if status == "solved" else None
        seconds = stats.get("total_seconds")
        if seconds is None:  # not finite (an error before the planner's clock), or no stats
            seconds = run.get("planner_seconds") or 0.0
        counts = (
            int(stats.get("expansions", 0)),
            int(stats.get("skeletons", 0)),
            int(stats.get("stream_evaluations", 0)),
        )
        row = planner_row(
            task, data, status, run.get("message") or "", float(seconds), counts, solution, wall
        )
        try:
            write_plan(task, solution)
        except OSError as exc:
            return dataclasses.replace(row, message=f"the plan could not be written: {exc}")
        return row
