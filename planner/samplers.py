"""Stream samplers: the black-box procedures behind PDDLStream streams.

Paper, Section "Background: PDDL and PDDLStream": each stream comes with a
procedure that, given input values, produces output values satisfying its
certified facts; querying it is a stream *evaluation*.  The constructors follow
PDDLStream's names so that a PDDLStream user recognises them:

* ``from_gen_fn(f)``: ``f(*inputs)`` returns an iterator yielding output tuples.
* ``from_list_gen_fn(f)``: ``f(*inputs)`` returns an iterator yielding *lists* of
  output tuples (possibly empty: a failed attempt that may succeed next time).
* ``from_fn(f)``: ``f(*inputs)`` returns one output tuple, or ``None``.
* ``from_test(f)``: ``f(*inputs)`` returns a bool (streams without outputs).
* ``from_list_fn(f)``: ``f(*inputs)`` returns one list of output tuples (one evaluation).
* ``from_gen(it)``: the outputs of one iterable, whatever the inputs.
* ``from_sampler(f, max_attempts=inf)``: ``f(*inputs)`` returns one output tuple per call
  (``None``: a failed attempt), drawn again at each evaluation, at most ``max_attempts`` times.
* ``from_constant(outputs)``: always the same output tuple; ``negate_test(f)``: the test's
  negation.

Samples are drawn with replacement: each ``next()`` of an instance is one
evaluation.  The sampler of a fluent stream (``:fluents``) is called with PDDLStream's keyword
``fluents=[(predicate, value, ...), ...]``: the facts of the state it is evaluated in
(``lazytamp.planner.lazy.fluents``).  A sampler that raises is a failed evaluation whose ``error`` holds the
exception's type and message (``raised``); one that returns a bare value instead of a tuple
of outputs (``3.0`` for ``(3.0,)``) is one whose ``error`` says what it returned.  Neither
crashes the planner; LAZY names the first such error in its result
(``LazyConfig.max_sampler_errors``).

**Deadline of a long sampler.**  One evaluation may take long (a motion planner's RRT).  While
refinement (``lazytamp.planner.lazy.refine``) evaluates a stream it makes the run's deadline / cancel flag
visible through ``stop_requested()``: a sampler that loops for a long time may call it (it is
cheap, and False outside a planning run) and give up, returning ``None`` / an empty list (a
failed attempt) when it is True.  LAZY then reports ``deadline`` / ``cancelled`` promptly
instead of waiting for the sampler.  ``stop_scope(should_stop)`` installs the check
(a context variable, so threads and the server's workers do not see each other's runs).
"""

from __future__ import annotations

import contextvars
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal

SamplerKind = Literal["gen", "list_gen", "fn", "test"]

_STOP: contextvars.ContextVar[Callable[[], bool] | None] = contextvars.ContextVar(
    "lazytamp_sampler_stop", default=None
)


def stop_requested() -> bool:
    """True when the planning run that is evaluating this sampler has reached its deadline or
    was cancelled (see the module docstring); False outside a run.  For long samplers to poll."""
    check = _STOP.get()
    return check is not None and check()


@contextmanager
def stop_scope(should_stop: Callable[[], bool] | None) -> Iterator[None]:
    """Make ``should_stop`` what ``stop_requested()`` asks within the ``with`` block."""
    token = _STOP.set(should_stop)
    try:
        yield
    finally:
        _STOP.reset(token)


@dataclass(frozen=True)
class Outcome:
    """The result of one evaluation of a stream instance."""

    outputs: list[tuple[Any, ...]]  # empty list: this attempt failed
    error: str | None = None  # "Type: message" when the sampler raised; see ``raised``
    exhausted: bool = False  # no further evaluation can succeed
    raised: bool = False  # the sampler raised (else ``error`` says what it returned instead)

    @property
    def success(self) -> bool:
        return bool(self.outputs)


class SamplerInstance:
    """A sampler bound to concrete input values; ``next()`` performs one evaluation."""

    def __init__(
        self,
        sampler: Sampler,
        inputs: tuple[Any, ...],
        fluents: list[tuple[Any, ...]] | None = None,
    ) -> None:
        self.sampler = sampler
        self.inputs = inputs
        # a fluent stream's state facts, passed as PDDLStream's ``fluents=`` keyword
        self.kwargs: dict[str, Any] = {} if fluents is None else {"fluents": fluents}
        self.exhausted = False
        self.calls = 0
        self._iterator: Iterator[Any] | None = None
        self._cached: Outcome | None = None

    def next(self) -> Outcome:
        self.calls += 1
        if self.exhausted:
            return Outcome([], exhausted=True)
        kind = self.sampler.kind
        try:
            if kind in ("fn", "test"):
                if self._cached is None:
                    value = self.sampler.fn(*self.inputs, **self.kwargs)
                    if kind == "test":
                        outs = [()] if value else []
                    else:
                        outs = [] if value is None else [output_tuple(value)]
                    # Functions and tests are deterministic: one evaluation decides.
                    self._cached = Outcome(outs, exhausted=not outs)
                    self.exhausted = not outs
                return self._cached
            if self._iterator is None:
                self._iterator = iter(self.sampler.fn(*self.inputs, **self.kwargs))
            try:
                item = next(self._iterator)
            except StopIteration:
                self.exhausted = True
                return Outcome([], exhausted=True)
            if kind == "gen":
                outs = [] if item is None else [output_tuple(item)]
            else:
                if item is not None and not isinstance(item, (list, tuple)):
                    raise BadOutput(f"yielded {_short(item)}, not a list of output tuples")
                outs = [output_tuple(t) for t in (item or [])]
            return Outcome(outs)
        except BadOutput as bad:
            return Outcome([], error=str(bad))
        except Exception as exc:  # noqa: BLE001 - a failing sampler is data, not a crash
            return Outcome([], error=f"{type(exc).__name__}: {exc}", raised=True)


class BadOutput(Exception):
    """What a sampler returned is not an output tuple (a bare value instead of ``(value,)``)."""


def _short(value: Any, limit: int = 80) -> str:
    """``value``'s type and a shortened repr, for messages."""
    text = repr(value)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    kind = type(value).__name__
    return f"{'an' if kind[:1] in 'aeiou' else 'a'} {kind} {text}"


def output_tuple(value: Any) -> tuple[Any, ...]:
    """One output tuple of a sampler: a tuple or list of values (PDDLStream's convention); a
    bare value (a number, an array, a string) is a ``BadOutput``."""
    if isinstance(value, (tuple, list)):
        return tuple(value)
    raise BadOutput(f"returned {_short(value)}, not a tuple of output values")


@dataclass(frozen=True)
class Sampler:
    kind: SamplerKind
    fn: Callable[..., Any]

    def instance(
        self, inputs: tuple[Any, ...], fluents: list[tuple[Any, ...]] | None = None
    ) -> SamplerInstance:
        return SamplerInstance(self, tuple(inputs), fluents)


def from_gen_fn(fn: Callable[..., Iterator[tuple[Any, ...] | None]]) -> Sampler:
    return Sampler("gen", fn)


def from_list_gen_fn(fn: Callable[..., Iterator[list[tuple[Any, ...]]]]) -> Sampler:
    return Sampler("list_gen", fn)


def from_fn(fn: Callable[..., tuple[Any, ...] | None]) -> Sampler:
    return Sampler("fn", fn)


def from_test(fn: Callable[..., bool]) -> Sampler:
    return Sampler("test", fn)


def from_list_fn(fn: Callable[..., list[tuple[Any, ...]] | None]) -> Sampler:
    return Sampler("list_gen", lambda *args, **kwargs: iter([fn(*args, **kwargs)]))


def from_gen(gen: Iterable[tuple[Any, ...] | None]) -> Sampler:
    return Sampler("gen", lambda *args, **kwargs: iter(gen))


def from_sampler(
    fn: Callable[..., tuple[Any, ...] | None], max_attempts: float = float("inf")
) -> Sampler:
    def gen_fn(*args: Any, **kwargs: Any) -> Iterator[tuple[Any, ...] | None]:
        attempts = 0
        while attempts < max_attempts:
            attempts += 1
            yield fn(*args, **kwargs)

    return Sampler("gen", gen_fn)


def from_constant(outputs: tuple[Any, ...]) -> Sampler:
    return Sampler("fn", lambda *args, **kwargs: outputs)


def negate_test(fn: Callable[..., bool]) -> Callable[..., bool]:
    return lambda *args, **kwargs: not fn(*args, **kwargs)


StreamMap = dict[str, Sampler]

# the sampler of a PDDLStream ``:rule``: a test that always holds
RULE_SAMPLER = from_test(lambda *_inputs: True)


# ---------------------------------------------------------------------------
# One sampler instance per (stream, concrete inputs), kept across refinements


def freeze_value(value: Any) -> Any:
    """A hashable stand-in for a concrete value, equal for equal values.

    Hashable values stand for themselves; numpy arrays by dtype, shape and bytes;
    lists / tuples / dicts element-wise.  Anything else falls back to its identity
    (the pool keeps the value alive, so the id is not reused).
    """
    try:
        hash(value)
        return value
    except TypeError:
        pass
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(freeze_value(v) for v in value))
    if isinstance(value, dict):
        return ("dict", tuple(sorted((repr(k), freeze_value(v)) for k, v in value.items())))
    tobytes = getattr(value, "tobytes", None)
    if tobytes is not None and hasattr(value, "shape") and hasattr(value, "dtype"):
        return ("ndarray", str(value.dtype), tuple(value.shape), tobytes())
    return ("id", id(value))


class PooledInstance:
    """A sampler instance whose extra outputs (a list generator may yield several tuples at
    once) are buffered, so that each ``next()`` hands out one output tuple: one evaluation."""

    __slots__ = ("instance", "_buffer")

    def __init__(self, instance: SamplerInstance) -> None:
        self.instance = instance
        self._buffer: list[tuple[Any, ...]] = []

    def next(self) -> Outcome:
        if self._buffer:
            return Outcome([self._buffer.pop(0)])
        outcome = self.instance.next()
        if len(outcome.outputs) > 1 and self.instance.sampler.kind == "list_gen":
            self._buffer.extend(outcome.outputs[1:])
            return Outcome(outcome.outputs[:1], outcome.error, outcome.exhausted, outcome.raised)
        return outcome


class SamplerPool:
    """The sampler instances of one planning run, one per (stream name, concrete inputs).

    Refinement draws from the same instance whenever it meets the same stream on the
    same concrete inputs again (in a later pass, or for another skeleton), so that
    generators go on producing new samples (sampling with replacement) instead of
    restarting from their first one.
    """

    def __init__(self, stream_map: StreamMap) -> None:
        self.stream_map = stream_map
        self._instances: dict[tuple[Any, ...], PooledInstance] = {}

    def get(
        self,
        stream: str,
        inputs: tuple[Any, ...],
        fluents: list[tuple[Any, ...]] | None = None,
    ) -> PooledInstance:
        """The instance of ``stream`` on ``inputs`` (and, for a fluent stream, on the state's
        ``fluents`` facts: one instance per distinct facts)."""
        key: tuple[Any, ...] = (stream, freeze_value(inputs))
        if fluents is not None:
            key = (*key, freeze_value(fluents))
        inst = self._instances.get(key)
        if inst is None:
            sampler = self.stream_map.get(stream)
            if sampler is None:
                raise KeyError(f"no sampler for stream {stream!r} in the stream map")
            inst = self._instances[key] = PooledInstance(sampler.instance(inputs, fluents))
        return inst

    def __len__(self) -> int:
        return len(self._instances)
