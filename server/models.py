"""Pydantic models of the REST API's request bodies (the edges of the system, DESIGN.md).

``SolverConfig`` is LAZY's configuration (planner.lazy.LazyConfig, field for field, derived
from it so the two never drift) plus the run options the server adds: ``warm_start`` (start Φ
from the scene's aggregated Φ, paper Section "Incorporating Feedback") and ``record_events``
(store the event stream and search tree; off for bulk batches).
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

from lazytamp.planner.structs import LazyConfig
from pydantic import BaseModel, ConfigDict, Field, create_model

_lazy_hints = typing.get_type_hints(LazyConfig)
_lazy_fields: dict[str, Any] = {
    f.name: (_lazy_hints[f.name], f.default) for f in dataclasses.fields(LazyConfig)
}


class _SolverBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    warm_start: bool = Field(
        False, description="start Φ from the aggregated Φ of earlier runs on the same scene"
    )
    record_events: bool = Field(
        True, description="store the run's events and search tree (and stream them live)"
    )

    def lazy_config(self) -> LazyConfig:
        return LazyConfig(**{name: getattr(self, name) for name in _lazy_fields})


SolverConfig = create_model(  # type: ignore[call-overload]
    "SolverConfig",
    __base__=_SolverBase,
    __doc__="LAZY's configuration ({} is LAZY(A*, h_add) with feedback) plus run options.",
    **_lazy_fields,
)


class RunRequest(BaseModel):
    """One run (``problem``) or a batch (``problems`` x ``configs`` x ``seeds``)."""

    model_config = ConfigDict(extra="forbid")

    problem: int | None = Field(None, description="one problem id (same as problems=[id])")
    problems: list[int] | None = Field(None, description="problem ids")
    config: dict[str, Any] | None = Field(None, description="one solver configuration")
    configs: list[dict[str, Any]] | None = Field(None, description="solver configurations")
    seed: int | None = None
    seeds: list[int] | None = None
    time_limit: float = Field(60.0, gt=0, description="seconds per run")


class GenerateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    family: str
    split: str = "train"
    count: int = Field(1, ge=1)
    seed: int = 0
    domain: str | None = Field(None, description="the domain; found from the family if omitted")
