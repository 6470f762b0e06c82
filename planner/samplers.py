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

Samples are drawn with replacement: each ``next()`` of an instance is one
evaluation.  A sampler that raises is a failed evaluation whose ``error`` holds the
message; it never crashes the planner.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Literal

SamplerKind = Literal["gen", "list_gen", "fn", "test"]


@dataclass(frozen=True)
class Outcome:
    """The result of one evaluation of a stream instance."""

    outputs: list[tuple[Any, ...]]  # empty list: this attempt failed
    error: str | None = None  # the exception message when the sampler raised
    exhausted: bool = False  # no further evaluation can succeed

    @property
    def success(self) -> bool:
        return bool(self.outputs)


class SamplerInstance:
    """A sampler bound to concrete input values; ``next()`` performs one evaluation."""

    def __init__(self, sampler: Sampler, inputs: tuple[Any, ...]) -> None:
        self.sampler = sampler
        self.inputs = inputs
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
                    value = self.sampler.fn(*self.inputs)
                    if kind == "test":
                        outs = [()] if value else []
                    else:
                        outs = [] if value is None else [tuple(value)]
                    # Functions and tests are deterministic: one evaluation decides.
                    self._cached = Outcome(outs, exhausted=not outs)
                    self.exhausted = not outs
                return self._cached
            if self._iterator is None:
                self._iterator = iter(self.sampler.fn(*self.inputs))
            try:
                item = next(self._iterator)
            except StopIteration:
                self.exhausted = True
                return Outcome([], exhausted=True)
            if kind == "gen":
                outs = [] if item is None else [tuple(item)]
            else:
                outs = [tuple(t) for t in (item or [])]
            return Outcome(outs)
        except Exception as exc:  # noqa: BLE001 - a failing sampler is data, not a crash
            return Outcome([], error=f"{type(exc).__name__}: {exc}")


@dataclass(frozen=True)
class Sampler:
    kind: SamplerKind
    fn: Callable[..., Any]

    def instance(self, inputs: tuple[Any, ...]) -> SamplerInstance:
        return SamplerInstance(self, tuple(inputs))


def from_gen_fn(fn: Callable[..., Iterator[tuple[Any, ...] | None]]) -> Sampler:
    return Sampler("gen", fn)


def from_list_gen_fn(fn: Callable[..., Iterator[list[tuple[Any, ...]]]]) -> Sampler:
    return Sampler("list_gen", fn)


def from_fn(fn: Callable[..., tuple[Any, ...] | None]) -> Sampler:
    return Sampler("fn", fn)


def from_test(fn: Callable[..., bool]) -> Sampler:
    return Sampler("test", fn)


StreamMap = dict[str, Sampler]
