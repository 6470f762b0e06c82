"""Typed, serialisable events emitted by LAZY while it runs (DESIGN.md, "The planner's contract").

Every event is a frozen dataclass with a ``kind`` and ``to_dict()`` giving plain
JSON-compatible data, so the server can store and relay it and tests can assert
on it.  The planner emits through an optional callback; with no listener the
emitting code must not even build the event (check ``emitter.active`` first).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar


@dataclass(frozen=True)
class Event:
    kind: ClassVar[str] = "event"
    t: float = field(default_factory=time.time, kw_only=True)  # wall-clock creation time (s)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["kind"] = self.kind
        return d


@dataclass(frozen=True)
class NodeExpanded(Event):
    kind: ClassVar[str] = "node_expanded"
    node_id: int
    parent_id: int | None
    action: str | None  # "(pick b1 red)" for the action leading to the node; None at the root
    depth: int
    priority: float
    children: int  # number of children generated


@dataclass(frozen=True)
class SkeletonFound(Event):
    kind: ClassVar[str] = "skeleton_found"
    skeleton_id: int  # 0, 1, 2, ... in order found
    node_id: int
    actions: list[str]
    cg: list[dict[str, Any]]  # stream instances: {"stream", "inputs", "outputs", "key"}


@dataclass(frozen=True)
class RefinementStarted(Event):
    kind: ClassVar[str] = "refinement_started"
    skeleton_id: int


@dataclass(frozen=True)
class StreamEvaluated(Event):
    kind: ClassVar[str] = "stream_evaluated"
    skeleton_id: int
    stream: str
    cg_key: str
    inputs: list[Any]  # JSON-safe renderings of the concrete input values
    outputs: list[Any] | None  # None when the evaluation failed
    error: str | None = None


@dataclass(frozen=True)
class RefinementFailed(Event):
    kind: ClassVar[str] = "refinement_failed"
    skeleton_id: int
    action_index: int  # index of the deepest action that could not be grounded
    action: str


@dataclass(frozen=True)
class FeasibilityUpdated(Event):
    kind: ClassVar[str] = "feasibility_updated"
    cg_key: str
    attempts: int
    successes: int


@dataclass(frozen=True)
class Solved(Event):
    kind: ClassVar[str] = "solved"
    skeleton_id: int
    actions: list[str]


EventCallback = Callable[[Event], None]


class Emitter:
    """Wraps an optional callback.  ``if em.active: em.emit(Event(...))`` costs one attribute read with no listener."""

    __slots__ = ("active", "_callback")

    def __init__(self, callback: EventCallback | None = None) -> None:
        self._callback = callback
        self.active = callback is not None

    def emit(self, event: Event) -> None:
        if self._callback is not None:
            self._callback(event)


_INF = float("inf")


def to_jsonable(value: Any) -> Any:
    """A JSON-safe rendering of a concrete value (numpy arrays and scalars become lists / numbers)."""
    # fast path for the exact built-in types most stream values are made of (hot: one call per
    # stream input and output of every evaluation when a listener is attached)
    t = type(value)
    if t is str or t is int or t is bool or value is None:
        return value
    if t is float:
        return value if -_INF < value < _INF else str(value)  # NaN fails both comparisons
    if t is tuple or t is list:
        return [to_jsonable(v) for v in value]
    if isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return (
            value if value == value and value not in (float("inf"), float("-inf")) else str(value)
        )
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    tolist = getattr(value, "tolist", None)
    if tolist is not None:
        return to_jsonable(tolist())
    to_json = getattr(value, "to_json", None)
    if to_json is not None:
        return to_jsonable(to_json())
    return repr(value)
