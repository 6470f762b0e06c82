"""The workbench's REST API (FastAPI; OpenAPI page at /docs) over the SQLite store and the
run scheduler: one router per resource (server/routes/), assembled here.

Every error a client can cause is a 4xx with a message naming the field, never a 500
(server/errors.py); request bodies are bounded (server/guard.py); with a token set, every
request but a read needs it (server/deps.py); the OpenAPI document says all of it, and HEAD
is answered for the GETs (server/openapi.py).
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from lazytamp.db.connection import Database
from lazytamp.server.config import ServerConfig
from lazytamp.server.deps import read_gate
from lazytamp.server.errors import install_error_handlers
from lazytamp.server.guard import BodyLimit
from lazytamp.server.openapi import allow_head, document
from lazytamp.server.routes import (
    batches,
    docs,
    domains,
    events,
    feasibility,
    health,
    models,
    problems,
    runs,
    solver_config,
    tree,
    workbench,
)
from lazytamp.server.scheduler import Scheduler
from lazytamp.server.sse import EventHub
from lazytamp.server.training_jobs import TrainingJobs
from lazytamp.web.view.server import start_view

ROUTERS = (
    health,
    problems,
    domains,
    runs,
    tree,
    solver_config,
    feasibility,
    models,
    events,
    batches,
    docs,
    workbench,
)


def create_app(config: ServerConfig | None = None) -> FastAPI:
    """The FastAPI app: opens (and migrates) the database and starts the scheduler on startup."""
    config = config or ServerConfig()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        db = Database(config.db_path)
        hub = EventHub()
        scheduler = Scheduler(db, hub, config)
        scheduler.start()
        app.state.db, app.state.hub, app.state.scheduler = db, hub, scheduler
        app.state.training = TrainingJobs(db, config.db_path)
        view = app.state.view = (
            None if config.headless else start_view(db, config.viser_port, config.view_metrics, hub)
        )
        try:
            yield
        finally:
            if view is not None:
                view.stop()
            app.state.training.close()
            scheduler.stop()
            db.close()

    app = FastAPI(
        title="lazytamp",
        version="0.1.0",
        description="LAZY task and motion planning workbench: problems, runs, search trees, Φ.",
        lifespan=lifespan,
        docs_url=None,  # /docs and /redoc come from routes/docs.py, with packaged assets
        redoc_url=None,
    )
    app.state.config = config
    app.state.read_gate = read_gate(config)
    app.state.view = None  # the 3D view (web/view/server.py) while the server runs
    app.add_middleware(BodyLimit, max_body=config.max_body_bytes)
    install_error_handlers(app)
    for module in ROUTERS:
        allow_head(module.router)
        app.include_router(module.router)
    # /openapi.json: every status and error body the server answers
    document(app, config, [module.router for module in ROUTERS])
    docs.mount_static(app)
    return app
