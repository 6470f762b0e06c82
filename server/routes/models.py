"""``/models``: the learned skeleton-search policies a run may name (``SolverConfig.model``;
paper, Section "Architecture and Training of the Skeleton Search Policy").

``GET /models`` lists the packaged checkpoints and the stored ones; ``POST /models?name=N``
uploads a checkpoint (the request body, as written by ``lazytamp policy train``), refused with
the checkpoint's own message (a 422 naming ``body``) when it is no checkpoint this lazytamp can
use, e.g. one trained on another encoding version; ``POST /models/train`` starts a training
job in a worker process (behaviour cloning on the store's solved runs or on generated
problems), whose progress ``GET /models/{id}/events`` streams; ``DELETE /models/{id}`` removes a
stored model (stopping its training job first).  A model's id in a path is digits
(``{model_id:int}``), so that ``GET /models/train`` is the 405 of ``/models/train``.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any, cast

from fastapi import APIRouter, Depends, HTTPException, Query, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from lazytamp.server.deps import DB, Authorized, Config
from lazytamp.server.errors import BadInput
from lazytamp.server.model_store import ModelError, ModelStore, models_dir
from lazytamp.server.models import TrainRequest
from lazytamp.server.routes.problems import plugin_for_family
from lazytamp.server.sse import format_sse
from lazytamp.server.training_jobs import TrainingJobs

router = APIRouter(tags=["models"], dependencies=[Authorized])


def get_store(db: DB, config: Config) -> ModelStore:
    return ModelStore(db, models_dir(config.db_path))


def get_jobs(request: Request) -> TrainingJobs:
    return cast(TrainingJobs, request.app.state.training)


Store = Annotated[ModelStore, Depends(get_store)]
Jobs = Annotated[TrainingJobs, Depends(get_jobs)]


def _or_404(store: ModelStore, model_id: int) -> dict[str, Any]:
    row = store.get(model_id)
    if row is None:
        raise HTTPException(404, f"unknown model id {model_id}")
    return row


@router.get("/models")
def list_models(store: Store) -> dict[str, Any]:
    return {"models": store.listing()}


@router.get("/models/{model_id:int}")
def get_model(model_id: int, store: Store) -> dict[str, Any]:
    return store.record(_or_404(store, model_id))


CHECKPOINT_BODY = {
    "required": True,
    "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}},
}


@router.post("/models", status_code=201, openapi_extra={"requestBody": CHECKPOINT_BODY})
async def upload_model(
    request: Request,
    store: Store,
    name: Annotated[str, Query(description="the stored model's name")],
) -> dict[str, Any]:
    """Store the checkpoint sent as the request body under ``name``."""
    data = await request.body()
    if not data:
        raise BadInput("body: empty; send the checkpoint file's bytes")
    try:
        return await run_in_threadpool(store.add, name, data)
    except ModelError as exc:
        raise BadInput(str(exc)) from None


@router.post("/models/train", status_code=202)
def train_model(req: TrainRequest, store: Store, jobs: Jobs) -> dict[str, Any]:
    """Start a training job; the model is "training" until it is "ready" or "failed"."""
    if req.generate is not None:  # refused here, naming the field, not later in the job
        for family in req.generate.families:
            try:
                plugin_for_family(family, req.generate.domain)
            except BadInput as exc:
                raise BadInput(f"generate.{exc.detail}") from None
    try:
        model_id = store.start_training(req.name, req.model_dump(mode="json"))
    except ModelError as exc:
        raise BadInput(str(exc)) from None
    jobs.start(model_id, req)
    return store.record(_or_404(store, model_id))


@router.delete("/models/{model_id:int}")
def delete_model(model_id: int, store: Store, jobs: Jobs) -> dict[str, Any]:
    _or_404(store, model_id)
    jobs.stop(model_id)
    row = store.delete(model_id)
    return {"id": model_id, "deleted": row is not None}


@router.get(
    "/models/{model_id:int}/events",
    response_class=StreamingResponse,
    responses={200: {"content": {"text/event-stream": {}}, "description": "the job's progress"}},
)
async def model_events(
    request: Request,
    model_id: int,
    store: Store,
    interval: Annotated[float, Query(gt=0, le=10, description="s between polls")] = 0.5,
) -> StreamingResponse:
    """A training job's progress as Server-Sent Events: a ``progress`` event per change of
    its figures, then ``end`` with the final status."""
    if await run_in_threadpool(store.get, model_id) is None:
        raise HTTPException(404, f"unknown model id {model_id}")

    async def stream() -> AsyncIterator[bytes]:
        last: Any = None
        while not await request.is_disconnected():
            row = await run_in_threadpool(store.get, model_id)
            if row is None:
                yield format_sse(None, "end", json.dumps({"status": "deleted"}))
                return
            record = store.record(row)
            if record["progress"] != last:
                last = record["progress"]
                yield format_sse(None, "progress", json.dumps(record))
            if record["status"] != "training":
                yield format_sse(None, "end", json.dumps(record))
                return
            await asyncio.sleep(interval)

    return StreamingResponse(
        stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"}
    )
