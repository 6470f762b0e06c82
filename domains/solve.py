"""Solve a problem document with LAZY: the one entry point of the CLI and the server's workers.

``solve_document`` checks the document once (envelope, then the domain's own scene model:
``lazytamp.domains.registry.load_document``), builds the domain's PDDLStream problem from the
checked document with samplers seeded by ``seed``, runs Algorithm 1
(``lazytamp.planner.lazy.algorithm.lazy``) and returns the result with the domain's solution
JSON (None when unsolved).  Bad documents raise ``DocumentError`` whose message names the
field.
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from typing import Any

from pydantic import ValidationError

from lazytamp.domains.registry import CheckedDocument, DomainPlugin, load_document
from lazytamp.planner.events import EventCallback
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.policy import import_policy
from lazytamp.planner.structs import LazyConfig, LazyResult


class DocumentError(ValueError):
    """A problem document that cannot be solved as given; the message names the field."""


def validation_message(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors()[:3]:
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        parts.append(f"{loc}: {msg}" if loc else msg)
    return "; ".join(parts)


def load(data: Any) -> tuple[CheckedDocument[Any], DomainPlugin[Any]]:
    """The validated document and its domain plugin, or a DocumentError naming the field."""
    if not isinstance(data, dict):
        raise DocumentError(f"a problem document is a JSON object, got {type(data).__name__}")
    try:
        return load_document(data)
    except ValidationError as exc:
        raise DocumentError(validation_message(exc)) from None
    except (ValueError, KeyError) as exc:
        msg = exc.args[0] if exc.args else str(exc)
        if isinstance(exc, KeyError) or str(msg).startswith("unknown domain"):
            msg = f"domain: {msg}"
        raise DocumentError(str(msg)) from None


def solve_document(
    data: dict[str, Any],
    config: LazyConfig,
    *,
    seed: int,
    time_limit: float,
    cancel: threading.Event | None = None,
    on_event: EventCallback | None = None,
    feasibility: Any | None = None,
) -> tuple[LazyResult, dict[str, Any] | None]:
    """Validate, build and solve one problem document; the result and the solution JSON.

    The time limit runs from the start of building the problem; the code of a learned policy
    (torch) is imported before it, once per process."""
    if config.priority == "levints":
        import_policy(config.policy)
    started = time.perf_counter()  # building the problem counts against the time limit
    checked, plugin = load(data)
    problem = replace(
        plugin.build(checked, seed=seed),
        encoder=plugin.encoder(checked),
        codec=plugin.value_codec(),
    )
    result = lazy(
        problem,
        config,
        time_limit=time_limit,
        seed=seed,
        cancel=cancel,
        on_event=on_event,
        feasibility=feasibility,
        started=started,
    )
    solution = plugin.solution_to_json(checked, result) if result.solved else None
    return result, solution
