"""One run of an evaluation and the results table a rerun resumes from.

A ``RunTask`` is one (problem, configuration, seed) under the evaluation's time limit: what a
worker process needs (the problem document's file, the solver configuration as its JSON).
``execute`` runs it there: LAZY (Algorithm 1, through ``domains.solve.solve_document``) on
the problem, then, when solved, the plan replayed by the domain's ``validate`` hook; it
returns a ``RunRow`` and never raises (a configuration that cannot run -- a learned policy
without its checkpoint -- is an ``error`` row).  The planner time of a row is the planner's own
clock (``LazyStats.total_seconds``: building the problem and Algorithm 1, not the replay).

The results table (``results.csv``) is the ledger: one row per finished run, appended (and
flushed) as each finishes, keyed by ``RunRow.key``.  A rerun on the same folder reads it and
does only the runs without a row: a run interrupted before its row was written, or whose row
was deleted from the file, is done again; one that has a row is never done twice.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import time
import traceback
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

RunKey = tuple[str, str, str, int]  # family, problem, configuration, seed


@dataclass(frozen=True)
class RunTask:
    """One run of the evaluation: ``problem`` of ``family`` (its document at ``document``;
    ``size`` objects) with configuration ``config`` (its name in the table; ``config_json``
    a ``SolverConfig``) and planner seed ``seed``, under ``time_limit`` seconds.  A solved
    run's plan is written to ``plan_path`` when given."""

    family: str
    problem: str
    size: int
    config: str
    config_json: str
    seed: int
    time_limit: float
    document: str
    plan_path: str | None = None

    @property
    def key(self) -> RunKey:
        return (self.family, self.problem, self.config, self.seed)


@dataclass(frozen=True)
class RunRow:
    """One finished run: the row of the results table.

    ``status`` is the planner's (``solved``, ``deadline``, ``no_skeleton``, ...), ``error``
    (the run could not be done; ``message`` says why), ``killed`` (it ran well past its time
    limit and was stopped) or ``crashed`` (its process died).  ``validated``: the solved plan
    passed the domain's replay (None: not solved, or the domain has no validator)."""

    family: str
    problem: str
    size: int
    config: str
    seed: int
    status: str
    planner_seconds: float
    expansions: int
    skeletons: int
    stream_evaluations: int
    validated: bool | None
    time_limit: float
    message: str = ""
    wall_seconds: float = 0.0
    finished: str = ""  # UTC time the run finished (ISO 8601)

    @property
    def key(self) -> RunKey:
        return (self.family, self.problem, self.config, self.seed)

    @property
    def solved(self) -> bool:
        return self.status == "solved"


COLUMNS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunRow))
_INT = {"size", "seed", "expansions", "skeletons", "stream_evaluations"}
_FLOAT = {"planner_seconds", "time_limit", "wall_seconds"}


def now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def failed_row(task: RunTask, status: str, message: str, wall: float) -> RunRow:
    """The row of a run that produced no planner result (its planner time: the wall time)."""
    return planner_row(task, None, status, message, wall, (0, 0, 0), None, wall)


def _replay(data: dict[str, Any], solution: dict[str, Any]) -> tuple[bool | None, str]:
    """The domain's verdict on a solved plan: (passed, the violation); None: no validator."""
    from lazytamp.domains.registry import UnsupportedHook
    from lazytamp.domains.solve import load

    checked, plugin = load(data)
    try:
        verdict = plugin.validate(checked, solution)
    except UnsupportedHook:
        return None, ""
    except Exception as exc:  # a plan the validator cannot read is a failed validation
        return False, f"validation: {type(exc).__name__}: {exc}"
    return verdict.valid, "" if verdict.valid else f"validation: {verdict.violation}"


def planner_row(
    task: RunTask,
    data: Any,
    status: str,
    message: str,
    seconds: float,
    counts: tuple[int, int, int],
    solution: dict[str, Any] | None,
    wall: float,
) -> RunRow:
    """The row of a run the planner ended (wherever it ran): its status, message, planner time
    (0 when not finite), ``counts`` (expansions, skeletons, stream evaluations); a solved plan
    ``solution`` is replayed on the problem document ``data`` (its violation replaces the
    message)."""
    validated: bool | None = None
    if solution is not None:
        validated, violation = _replay(data, solution)
        message = violation or message
    expansions, skeletons, stream_evaluations = counts
    return RunRow(
        task.family,
        task.problem,
        task.size,
        task.config,
        task.seed,
        status,
        planner_seconds=seconds if math.isfinite(seconds) else 0.0,
        expansions=expansions,
        skeletons=skeletons,
        stream_evaluations=stream_evaluations,
        validated=validated,
        time_limit=task.time_limit,
        message=message,
        wall_seconds=wall,
        finished=now_iso(),
    )


def execute_document(task: RunTask, data: Any) -> tuple[RunRow, dict[str, Any] | None]:
    """Run ``task`` on its problem document ``data`` in this process: solve, replay a solved
    plan; the row and the solution JSON (None unless solved).  Reads and writes no file, so a
    run can go where the document was sent (a Ray node); never raises."""
    t0 = time.perf_counter()
    try:
        from lazytamp.domains.solve import solve_document
        from lazytamp.server.models import SolverConfig

        config = SolverConfig.model_validate_json(task.config_json).lazy_config()
        result, solution = solve_document(data, config, seed=task.seed, time_limit=task.time_limit)
        stats = result.stats
        row = planner_row(
            task,
            data,
            result.status,
            result.message,
            stats.total_seconds,
            (stats.expansions, stats.skeletons, stats.stream_evaluations),
            solution,
            time.perf_counter() - t0,
        )
        return row, solution
    except Exception as exc:
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return failed_row(task, "error", detail, time.perf_counter() - t0), None


def read_document(task: RunTask) -> Any:
    """The task's problem document (JSON) from its file; OSError or ValueError when unreadable."""
    return json.loads(Path(task.document).read_text(encoding="utf-8"))


def write_plan(task: RunTask, solution: dict[str, Any] | None) -> None:
    """Write a solved run's plan to the task's ``plan_path`` (when it has one)."""
    if solution is not None and task.plan_path is not None:
        Path(task.plan_path).parent.mkdir(parents=True, exist_ok=True)
        Path(task.plan_path).write_text(json.dumps(solution) + "\n", encoding="utf-8")


def execute(task: RunTask) -> RunRow:
    """Run ``task`` in this process: its document read, solved, a solved plan replayed and
    written; never raises."""
    t0 = time.perf_counter()
    try:
        data = read_document(task)
    except Exception as exc:
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return failed_row(task, "error", detail, time.perf_counter() - t0)
    row, solution = execute_document(task, data)
    try:
        write_plan(task, solution)
    except OSError as exc:
        return dataclasses.replace(row, message=f"the plan could not be written: {exc}")
    return row


# -- the results table -------------------------------------------------------------------


def _cell(row: RunRow, name: str) -> str:
    value = getattr(row, name)
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(round(value, 6))
    return str(value)


def _parse(record: dict[str, str]) -> RunRow:
    """A row of the CSV; ValueError when a cell does not parse."""
    values: dict[str, Any] = {}
    for name in COLUMNS:
        text = record.get(name)
        if text is None:
            raise ValueError(f"missing column {name!r}")
        if name in _INT:
            values[name] = int(text)
        elif name in _FLOAT:
            values[name] = float(text)
        elif name == "validated":
            values[name] = {"true": True, "false": False, "": None}[text]
        else:
            values[name] = text
    return RunRow(**values)


def row_dict(row: RunRow) -> dict[str, Any]:
    """The row as JSON-safe data (the results table's JSON)."""
    return {**dataclasses.asdict(row), "solved": row.solved}


class Ledger:
    """The results table ``path`` (CSV): read once, then appended to a row at a time.

    Opening it keeps the rows that parse (a line cut short by a killed evaluation does not)
    and rewrites the file with those, so each append starts on a fresh line."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: dict[RunKey, RunRow] = {}
        if path.is_file():
            text = path.read_text(encoding="utf-8")
            for record in csv.DictReader(io.StringIO(text)):
                try:
                    row = _parse(record)
                except (ValueError, KeyError, TypeError):
                    continue
                self.rows[row.key] = row
        self.write(self.rows.values())

    def write(self, rows: Iterable[RunRow]) -> None:
        """Replace the file with ``rows`` (atomically)."""
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", encoding="utf-8", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(COLUMNS)
            for row in rows:
                writer.writerow([_cell(row, c) for c in COLUMNS])
        os.replace(tmp, self.path)

    def append(self, row: RunRow) -> None:
        """Record one finished run (flushed to disk before returning)."""
        with self.path.open("a", encoding="utf-8", newline="") as f:
            csv.writer(f).writerow([_cell(row, c) for c in COLUMNS])
            f.flush()
            os.fsync(f.fileno())
        self.rows[row.key] = row

    def sorted_rows(self) -> list[RunRow]:
        return sorted(self.rows.values(), key=lambda r: (r.family, r.config, r.problem, r.seed))

    def finish(self) -> list[RunRow]:
        """Rewrite the CSV sorted and write the JSON beside it; the rows."""
        rows = self.sorted_rows()
        self.write(rows)
        out = self.path.with_suffix(".json")
        tmp = out.with_suffix(".json.tmp")
        tmp.write_text(json.dumps([row_dict(r) for r in rows], indent=1) + "\n", "utf-8")
        os.replace(tmp, out)
        return rows


FAILURES = ("error", "killed", "crashed")  # statuses of runs that produced no planner result


def pending(
    tasks: Iterable[RunTask], done: dict[RunKey, RunRow], redo_failures: bool = False
) -> Iterator[RunTask]:
    """The tasks without a row (and, with ``redo_failures``, those whose row is a failure:
    a configuration that could not run then, a killed or crashed run)."""
    return (
        t for t in tasks if t.key not in done or (redo_failures and done[t.key].status in FAILURES)
    )
