"""Pydantic models of the REST API's request bodies: every client input is checked here, once.

``SolverConfig`` is the one definition of a run's solver configuration, from the request
through the queue to the planner: LAZY's configuration (``planner.structs.LazyConfig``,
Algorithm 1) field for field, derived from the dataclass so the two never drift, plus the run
options the server adds: ``name`` (a named configuration of ``planner.configs.NAMED_CONFIGS``,
one per method of the paper's result tables, that the fields given beside it override; a bare
string ``"beam1"`` stands for ``{"name": "beam1"}``), ``warm_start`` (start Φ from the scene's
aggregated Φ, paper Section "Incorporating Feedback") and ``record_events`` (store the event
stream and search tree; off for bulk batches).  It is validated at the API edge (``RunRequest``), stored in SQLite as its
JSON, rebuilt once in the scheduler (``model_validate_json``) and handed to the planner as a
``LazyConfig`` (``lazy_config()``).  The ``lazytamp solve`` flags are generated from its
fields (server/cli_options.py), so a new LazyConfig field is one edit.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import TYPE_CHECKING, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from lazytamp.planner.configs import NAMED_CONFIGS, named_config
from lazytamp.planner.policy import POLICIES
from lazytamp.planner.structs import LazyConfig
from lazytamp.server.bounds import INT64_MAX, Int64, Seed, holds_int

# What the dataclass cannot say about its fields: a description (the CLI help and the JSON
# schema of the browser form) and bounds.  A LazyConfig field without an entry is still derived.
_FIELD_DETAILS: dict[str, dict[str, Any]] = {
    "beam_width": {"description": "W of Beam_W", "ge": 1},
    "priority": {
        "description": "priority of the skeleton search: A* or LevinTS (paper, Section"
        ' "Skeleton Search Routines and their Priority Functions")',
        "validate_default": True,  # checked against search (policy_only) when left out too
    },
    "heuristic": {"description": "h of the priority, on the optimistic problem"},
    "feedback": {
        "description": "feedback: the costs 1/φ of the feasibility database Φ in the priority"
        " (off: the ablation without feedback)"
    },
    "n_max": {"description": "N_max: refinement passes per skeleton", "ge": 1},
    "max_skeletons": {"description": "stop after this many skeletons (none: no bound)", "ge": 1},
    "search": {
        "description": "skeleton search routine: best-first (bfs), Beam_W (beam; appendix), or"
        " policy_only (the ablation: one greedy rollout of the policy, refined for the whole run)"
    },
    "policy": {"description": "LevinTS policy (none: uniform; gat: the learned policy)"},
    "model": {
        "description": "the learned policy's checkpoint: a packaged model's name (\"default\","
        " also when none is given) or a stored model's name (GET /models); on the command line"
        " also a file path"
    },
    "policy_mix": {
        "description": "LevinTS: ε of the policy's mix with the uniform policy, (1 - ε) π +"
        " ε / |children|: no action below ε / |children|, so feedback moves π̄ off an action"
        " the policy is sure of (0: the policy as it is)",
        "ge": 0.0,
        "le": 1.0,
    },
    "max_sampler_errors": {
        "description": "sampler errors (a sampler raised or returned a bare value / the wrong"
        " number of outputs) tolerated before the run stops naming the first (0: stop at the"
        " first; none: never stop for them)",
        "ge": 0,
    },
    "replay": {
        "description": "with warm_start: refinement first replays the stream outputs of the"
        " plans the scene's earlier runs returned (per CG key, when the inputs match), then"
        " samples"
    },
    "keep_groundings": {
        "description": "refinement keeps the partial groundings of skeleton prefixes from one"
        " refinement to the next, so a skeleton found again (or one sharing a prefix) goes on"
        " from them where fresh samples fail (off: each refinement's own only, the paper's)"
    },
    "beam_widening": {
        "description": "Beam_W: a pass that ends without a goal after dropping open nodes is"
        " followed by passes of Beam_2W, Beam_4W, ... until one finds a goal or drops nothing"
        " (off: the run ends no_skeleton when the Beam_W pass does, the paper's)"
    },
    "heuristic_costs": {
        "description": "A*: feedback costs 1/φ in g only, h on unit costs (unit: the paper's"
        " rule), or in h's relaxed operators too (feedback)"
    },
}

_lazy_hints = typing.get_type_hints(LazyConfig)
LAZY_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(LazyConfig))


def _lazy_field(field: dataclasses.Field[Any]) -> tuple[Any, Any]:
    """A LazyConfig field as a pydantic field: its type (an int bounded to what SQLite stores,
    ``le`` kept in the field so the CLI's generated flags still see ``int``), its default and
    details."""
    details = dict(_FIELD_DETAILS.get(field.name, {}))
    hint = _lazy_hints[field.name]
    if holds_int(hint):
        details.setdefault("le", INT64_MAX)
        details.setdefault("strict", True)  # a JSON integer, not ``true`` nor ``"5"``
    return hint, Field(field.default, **details)


_lazy_fields: dict[str, Any] = {f.name: _lazy_field(f) for f in dataclasses.fields(LazyConfig)}


if TYPE_CHECKING:
    ConfigName = str
else:  # the names of NAMED_CONFIGS, so the JSON schema (and the browser form) lists them
    ConfigName = typing.Literal[tuple(NAMED_CONFIGS.names())]


class SolverBase(BaseModel):
    """The run options; ``SolverConfig`` adds LazyConfig's fields to them."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: ConfigName | None = Field(
        default=None,
        description="a named configuration (a method of the paper's tables) that the other"
        " fields given override (none: LAZY's defaults)",
    )

    warm_start: bool = Field(
        default=False, description="start Φ from the aggregated Φ of earlier runs on the same scene"
    )
    record_events: bool = Field(
        default=True, description="store the run's events and search tree (and stream them live)"
    )

    @model_validator(mode="before")
    @classmethod
    def _start_from_named(cls, data: Any) -> Any:
        """A bare name is ``{"name": name}``; a known name's configuration fills the LazyConfig
        fields not given (an unknown one is left for the ``name`` field to refuse)."""
        if isinstance(data, str):
            data = {"name": data}
        if isinstance(data, dict):
            name = data.get("name")
            if isinstance(name, str) and name in NAMED_CONFIGS:
                return {**dataclasses.asdict(named_config(name)), **data}
        return data

    @field_validator("priority", check_fields=False)
    @classmethod
    def _policy_only_needs_levints(cls, value: str, info: ValidationInfo) -> str:
        """search "policy_only" follows LevinTS's π̄ (``planner.lazy.algorithm``)."""
        if info.data.get("search") == "policy_only" and value != "levints":
            raise ValueError(
                f"search 'policy_only' follows LevinTS's policy: needs priority levints, not"
                f" {value!r}"
            )
        return value

    @field_validator("policy", check_fields=False)
    @classmethod
    def _known_policy(cls, value: str | None) -> str | None:
        """A LevinTS policy registered in ``planner.policy.POLICIES`` (None: uniform)."""
        if value is not None and value not in POLICIES:
            raise ValueError(
                f"unknown policy {value!r}; choose one of {', '.join(POLICIES.choices())}"
            )
        return value

    def lazy_config(self) -> LazyConfig:
        """The planner's configuration: this model's LazyConfig fields."""
        return LazyConfig(**{name: getattr(self, name) for name in LAZY_FIELDS})


if TYPE_CHECKING:
    # mypy cannot see fields made at run time; to it the model is its base (every access to a
    # LazyConfig field goes through ``lazy_config()``, which mypy checks against the dataclass)
    class SolverConfig(SolverBase):
        """LAZY's configuration plus run options."""

else:
    SolverConfig = create_model(
        "SolverConfig",
        __base__=SolverBase,
        __doc__="LAZY's configuration ({} is LAZY(A*, h_add) with feedback) plus run options.",
        **_lazy_fields,
    )


def solver_config_schema() -> dict[str, Any]:
    """The JSON schema of ``SolverConfig``, its defaults and the named configurations (each
    with its description and LazyConfig fields), for a configuration form."""
    defaults = SolverConfig().model_dump(mode="json")
    return {
        "schema": SolverConfig.model_json_schema(),
        "defaults": defaults,
        # each with its LazyConfig fields, as a form fills them (not validated here: a named
        # policy may not be registered in this installation, which a run of it then reports)
        "named": {
            name: {
                "description": entry.description,
                "config": {"name": name, **dataclasses.asdict(entry.config)},
            }
            for name, entry in ((n, NAMED_CONFIGS.get(n)) for n in NAMED_CONFIGS)
        },
    }


class RunRequest(BaseModel):
    """One run (``problem``) or a batch (``problems`` x ``configs`` x ``seeds``)."""

    model_config = ConfigDict(extra="forbid")

    problem: Int64 | None = Field(None, description="one problem id (same as problems=[id])")
    problems: list[Int64] | None = Field(None, description="problem ids")
    config: SolverConfig | None = Field(
        None, description='one solver configuration (an object, or a named one: "beam1")'
    )
    configs: list[SolverConfig] | None = Field(
        None, description="solver configurations (objects or names)"
    )
    seed: Seed | None = Field(None, description="one seed, 0 <= seed < 2^63")
    seeds: list[Seed] | None = Field(None, description="seeds, each 0 <= seed < 2^63")
    time_limit: float = Field(
        60.0, gt=0, allow_inf_nan=False, strict=True, description="seconds per run (finite)"
    )


class GenerateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    family: str
    split: str = "train"
    count: int = Field(1, ge=1, le=INT64_MAX, strict=True)
    seed: Seed = 0
    domain: str | None = Field(None, description="the domain; found from the family if omitted")


class GenerateSource(BaseModel):
    """Problems a training job generates and solves with LAZY(h_add) for its demonstrations."""

    model_config = ConfigDict(extra="forbid")

    domain: str | None = Field(None, description="the domain (none: the default one)")
    families: list[str] = Field(min_length=1, description="problem families")
    split: str = Field("train", description="the split to generate from")
    count: int = Field(10, ge=1, le=1000, strict=True, description="problems per family")
    seed: Seed = 0
    time_limit: float = Field(
        30.0, gt=0, le=3600, allow_inf_nan=False, strict=True, description="s per problem"
    )


class TrainRequest(BaseModel):
    """A training job: behaviour cloning on the store's solved runs (no ``generate``) or on
    generated problems."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(description="the new model's name")
    generate: GenerateSource | None = Field(
        None, description="problems to generate and solve (none: every solved run of the store)"
    )
    epochs: int = Field(100, ge=1, le=100_000, strict=True, description="at most this many epochs")
    seed: Seed = 0
