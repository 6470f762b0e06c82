"""Typed, serialisable events emitted by LAZY (paper, Algorithm 1) while it runs.

One event per step of Algorithm 1 and of its refinement (Algorithm "Skeleton Refinement"): a
node expanded by the skeleton search, a skeleton found, its refinement started, each stream
evaluated (its inputs, its outputs or its failure, its CG key), the refinement failed (at
which action), Φ updated (the counts of one CG key), solved.  The server stores them and
relays them to the browser; tests assert on them; the planner runs the same with no listener.

Every event is a slotted dataclass (treat it as read-only) with a ``kind`` and ``to_dict()``
giving plain JSON-compatible data.  The planner emits through an optional callback; with no listener the emitting code
must not even build the event (check ``emitter.active`` first).

Building an event is kept cheap because a listener's cost is paid inside the planner's own
time: the classes are not frozen (a frozen dataclass assigns every field through
``object.__setattr__``, 2.5x slower), and ``stream_evaluated`` carries the concrete stream
values as the sampler gave them; ``to_dict()`` renders them JSON-safe (``to_jsonable``), so a
worker process can ship the raw values and the server converts them (``event_row`` /
``row_to_dict``: the compact form an event travels in between processes).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from operator import attrgetter
from typing import Any, ClassVar


@dataclass(slots=True)
class Event:
    kind: ClassVar[str] = "event"
    t: float = field(default_factory=time.time, kw_only=True)  # wall-clock creation time (s)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-compatible data: the fields (lists copied) and ``kind``."""
        return row_to_dict(event_row(self))


@dataclass(slots=True)
class NodeExpanded(Event):
    kind: ClassVar[str] = "node_expanded"
    node_id: int
    parent_id: int | None
    action: str | None  # "(pick b1 red)" for the action leading to the node; None at the root
    depth: int
    priority: float | None  # the node's priority f; None where it is not finite (JSON-safe)
    children: int  # number of children generated


@dataclass(slots=True)
class SkeletonFound(Event):
    kind: ClassVar[str] = "skeleton_found"
    skeleton_id: int  # 0, 1, 2, ... in order found
    node_id: int
    actions: list[str]
    cg: list[dict[str, Any]]  # stream instances: {"stream", "inputs", "outputs", "key"}


@dataclass(slots=True)
class RefinementStarted(Event):
    kind: ClassVar[str] = "refinement_started"
    skeleton_id: int


@dataclass(slots=True)
class StreamEvaluated(Event):
    kind: ClassVar[str] = "stream_evaluated"
    skeleton_id: int
    stream: str
    cg_key: str
    inputs: Sequence[Any]  # the concrete input values (to_dict() renders them JSON-safe)
    outputs: Sequence[Any] | None  # the concrete output values; None when it failed
    error: str | None = None
    replayed: bool = False  # the outputs are a warm start's prior sample (lazy.replay)


@dataclass(slots=True)
class RefinementFailed(Event):
    kind: ClassVar[str] = "refinement_failed"
    skeleton_id: int
    action_index: int  # index of the deepest action that could not be grounded
    action: str


@dataclass(slots=True)
class FeasibilityUpdated(Event):
    kind: ClassVar[str] = "feasibility_updated"
    cg_key: str
    attempts: int
    successes: int


@dataclass(slots=True)
class Solved(Event):
    kind: ClassVar[str] = "solved"
    skeleton_id: int
    actions: list[str]


EventCallback = Callable[[Event], None]

EVENT_TYPES: dict[str, type[Event]] = {
    c.kind: c
    for c in (
        NodeExpanded,
        SkeletonFound,
        RefinementStarted,
        StreamEvaluated,
        RefinementFailed,
        FeasibilityUpdated,
        Solved,
    )
}
# field names per kind, in declaration order (``t`` first), and a C-level getter of them
_FIELDS: dict[str, tuple[str, ...]] = {
    k: tuple(f.name for f in fields(c)) for k, c in EVENT_TYPES.items()
}
_GETTERS: dict[type, Callable[[Any], Any]] = {
    c: attrgetter(*_FIELDS[k]) for k, c in EVENT_TYPES.items()
}


def event_row(event: Event) -> tuple[Any, ...]:
    """The compact form of an event between processes: ``(kind, field values)``; the values
    are the event's own (raw stream values included), so this is cheap and picklable whenever
    the values are."""
    getter = _GETTERS.get(type(event))
    if getter is None:  # a subclass or an event type defined elsewhere
        names = tuple(f.name for f in fields(event))
        return event.kind, tuple(getattr(event, n) for n in names), names
    return event.kind, getter(event)


def _copy(value: Any) -> Any:
    """A copy of nested lists / dicts (what ``dataclasses.asdict`` made of them)."""
    t = type(value)
    if t is list:
        return [_copy(v) for v in value]
    if t is dict:
        return {k: _copy(v) for k, v in value.items()}
    return value


def row_to_dict(row: Sequence[Any], copy: bool = True) -> dict[str, Any]:
    """``event_row``'s inverse as plain JSON-compatible data (what ``Event.to_dict()`` gives).
    ``copy=False`` leaves lists and dicts shared with the row (for a row just unpickled)."""
    kind, values = row[0], row[1]
    if len(row) > 2:  # an event type this module does not know: its field names travel along
        d = dict(zip(row[2], values, strict=True))
        if copy:
            d = {k: _copy(v) for k, v in d.items()}
    else:
        d = dict(zip(_FIELDS[kind], values, strict=True))
        if kind == "stream_evaluated":
            d["inputs"] = [to_jsonable(v) for v in d["inputs"]]
            if d["outputs"] is not None:
                d["outputs"] = [to_jsonable(v) for v in d["outputs"]]
        elif copy and kind in _LIST_FIELDS:
            for k in _LIST_FIELDS[kind]:
                d[k] = _copy(d[k])
    d["kind"] = kind
    return d


# the fields holding lists (copied by to_dict, as dataclasses.asdict did)
_LIST_FIELDS = {"skeleton_found": ("actions", "cg"), "solved": ("actions",)}


class Emitter:
    """Wraps an optional callback.  ``if em.active: em.emit(Event(...))`` costs one attribute read with no listener.

    ``emit`` is the callback itself (no wrapper frame per event); without one it discards."""

    __slots__ = ("active", "emit")

    def __init__(self, callback: EventCallback | None = None) -> None:
        self.active = callback is not None
        self.emit: EventCallback = callback if callback is not None else _discard


def _discard(event: Event) -> None:
    pass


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
