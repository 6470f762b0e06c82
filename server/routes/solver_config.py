"""``GET /solver-config``: the JSON schema of a run's solver configuration and its defaults
(LAZY's configuration, Algorithm 1, plus the run options), for a client's configuration form."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from lazytamp.server.models import solver_config_schema

router = APIRouter(tags=["runs"])


@router.get("/solver-config")
def get_solver_config() -> dict[str, Any]:
    return solver_config_schema()
