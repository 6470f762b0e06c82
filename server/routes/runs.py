"""``/runs``: queue runs (one, or a batch problems x configs x seeds), list and read them,
and cancel one (a run's search tree: routes/tree.py).

A run's solver configuration is a ``SolverConfig``, checked by pydantic as the body is read
(a bad field is a 422 naming it, e.g. ``configs[0].search``) and stored as its JSON.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query, Response

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.db.schema import RUN_STATUSES
from lazytamp.server.config import ServerConfig
from lazytamp.server.deps import DB, Authorized, Config, Limit, Offset, Queue, StoreRead
from lazytamp.server.errors import BadInput
from lazytamp.server.model_store import ModelError, ModelStore, models_dir
from lazytamp.server.models import RunRequest, SolverConfig

router = APIRouter(tags=["runs"], dependencies=[Authorized])

if TYPE_CHECKING:
    RunStatus = str
else:  # the statuses of RUN_STATUSES, so the schema lists them (an enum)
    RunStatus = Literal[RUN_STATUSES]


def run_or_404(db: Database, run_id: int) -> dict[str, Any]:
    run = queries.get_run(db.read(), run_id)
    if run is None:
        raise HTTPException(404, f"unknown run id {run_id}")
    return run


def _one_or_many(one: Any, many: list[Any] | None, name: str, default: list[Any]) -> list[Any]:
    """``[one]``, ``many`` or ``default``: a request gives one form of a field at most."""
    if one is not None and many is not None:
        raise BadInput(f"{name}s: give either '{name}' or '{name}s', not both")
    return [one] if one is not None else (many or default)


def expand(
    req: RunRequest, config: ServerConfig
) -> tuple[list[int], list[SolverConfig], list[int]]:
    """The problems, configurations and seeds of a request, checked against the bounds."""
    problems = _one_or_many(req.problem, req.problems, "problem", [])
    if not problems:
        raise BadInput("problems: give 'problem' (an id) or 'problems' (a list of ids)")
    configs = _one_or_many(req.config, req.configs, "config", [SolverConfig()])
    seeds = _one_or_many(req.seed, req.seeds, "seed", [0])
    if req.time_limit > config.max_time_limit:
        raise BadInput(f"time_limit: at most {config.max_time_limit:g} s")
    n = len(problems) * len(configs) * len(seeds)
    if n > config.max_batch_runs:
        raise BadInput(
            f"batch too large: {len(problems)} problems x {len(configs)} configs x"
            f" {len(seeds)} seeds = {n} runs; the limit is {config.max_batch_runs}"
        )
    return problems, configs, seeds


@router.post("/runs", status_code=201)
def post_runs(req: RunRequest, db: DB, config: Config, scheduler: Queue) -> dict[str, Any]:
    problems, configs, seeds = expand(req, config)
    store = ModelStore(db, models_dir(config.db_path))
    for i, c in enumerate(configs):
        try:
            store.check_usable(c.lazy_config().model)
        except ModelError as exc:
            raise BadInput(f"configs[{i}].{exc}") from None
    stored = [c.model_dump_json() for c in configs]
    with db.write() as conn:
        missing = sorted(set(problems) - queries.existing_problem_ids(conn, problems))
        if missing:
            raise BadInput(f"problems: unknown problem id(s) {', '.join(map(str, missing[:20]))}")
        specs = [(p, c, s) for p in problems for c in stored for s in seeds]
        batch, ids = queries.create_batch(conn, specs, req.time_limit)
    scheduler.wake()
    return {"batch": batch, "runs": ids}


@router.get("/runs", response_model=dict[str, Any], dependencies=[StoreRead])
def get_runs(
    db: DB,
    limit: Limit,
    offset: Offset = 0,
    status: Annotated[RunStatus | None, Query(description="only the runs of this status")] = None,
    batch: int | None = None,
    problem: int | None = None,
    order: Annotated[
        Literal["asc", "desc"], Query(description="by run id: oldest (asc) or newest (desc) first")
    ] = "asc",
) -> Response:
    """``{"runs": [...], "total": N}``: a page of runs and the number matching.  Written as
    JSON by the store (``queries.list_runs_json``, finished runs kept written), not by
    FastAPI's encoder: the page is the workbench's and a batch client's most frequent read."""
    text = queries.list_runs_json(
        db.read(),
        status=status,
        batch=batch,
        problem=problem,
        limit=limit,
        offset=offset,
        descending=order == "desc",
        cache=db.run_json,
    )
    return Response(text, media_type="application/json")


@router.get("/runs/{run_id}", dependencies=[StoreRead])
def get_run(run_id: int, db: DB) -> dict[str, Any]:
    return dict(queries.finite(run_or_404(db, run_id)))


@router.post("/runs/{run_id}/cancel")
def cancel_run(run_id: int, db: DB, scheduler: Queue) -> dict[str, Any]:
    run_or_404(db, run_id)
    return {"id": run_id, "status": scheduler.cancel(run_id)}
