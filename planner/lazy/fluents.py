"""Fluent streams: a stream whose sampler reads the state it is evaluated in (PDDLStream's
``:fluents (P ...)``).

Paper, Section "Computation Graph Keys": two stream instances share a CG key iff their
computations are the same up to a renaming of objects.  A fluent stream's computation also
reads the state's facts on its ``:fluents`` predicates, so its instance key is the plain key's
stream and inputs followed by those facts (each written as a key, ``atpose(b1,p0)``, objects by
their CG keys; sorted), built with ``lazytamp.planner.lazy.cg.instance_key`` like every key:
``motion(q0,grasp(b1)[0],atpose(b1,p0),atpose(b2,p1))``.  Without such facts, or for a stream
without ``:fluents``, the key is the plain one.  A fluent test's negated test ``~<test>``
(``lazytamp.planner.lazy.negated``) reads the same facts, under its own key
``~test-covered(b1,atpose(b1,p0),atpose(b2,p1))``.

The state of an action a_i of a skeleton is the one it is applied in (the skeleton's node
before it); a ``:fluents`` predicate that no action changes is read from the initial facts.
Refinement (``lazytamp.planner.lazy.refine``) hands the facts, on concrete values, to the
sampler as ``fluents=[(predicate, value, ...), ...]`` (PDDLStream's keyword), draws it from a
sampler instance per (stream, inputs, fluent facts), and records Φ under the fluent key; A*'s
g and LevinTS's π̄ (``lazytamp.planner.lazy.priority``) read φ under the same key (the feedback
costs in the relaxed h, ``lazytamp.planner.lazy.optimistic``, read the plain key).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from lazytamp.planner.lazy.cg import StreamInstance, instance_key, negated_stream
from lazytamp.planner.pddl.model import Atom, StreamSchema
from lazytamp.planner.structs import PDDLStreamProblem


class FluentStreams:
    """The fluent streams of a problem, and their facts and keys in a state."""

    def __init__(
        self,
        problem: PDDLStreamProblem,
        key_of: Callable[[str], str],
        derived: Iterable[StreamSchema] = (),
    ) -> None:
        """``derived``: the streams a search space made of the problem's (the disjunctions of
        tests, ``SkeletonSpace.negated_tests``): those with ``:fluents`` read them too."""
        self.key_of = key_of
        self.fluents: dict[str, frozenset[str]] = {
            s.name: frozenset(s.fluents) for s in problem.streams.streams if s.fluents
        }
        # a fluent test's negated test ``~<test>`` reads the same facts (its key is its own)
        for s in problem.streams.streams:
            if s.fluents and s.is_test and not s.rule:
                self.fluents[negated_stream(s.name)] = frozenset(s.fluents)
        for s in derived:
            if s.fluents:
                self.fluents[s.name] = frozenset(s.fluents)
        changing = problem.domain.fluent_predicates
        wanted = {p for preds in self.fluents.values() for p in preds if p not in changing}
        # facts of :fluents predicates that no action changes: the initial ones, in every state
        self.static = tuple(sorted((a for a in problem.init if a.predicate in wanted), key=str))

    def __bool__(self) -> bool:
        return bool(self.fluents)

    def facts(self, stream: str, state: frozenset[Atom]) -> tuple[Atom, ...]:
        """The facts of ``state`` (and the initial facts that never change) on the stream's
        ``:fluents`` predicates, sorted; () for a stream without ``:fluents``."""
        preds = self.fluents.get(stream)
        if not preds:
            return ()
        found = [a for a in state if a.predicate in preds]
        found.extend(a for a in self.static if a.predicate in preds)
        return tuple(sorted(found, key=str))

    def key(self, inst: StreamInstance, facts: Sequence[Atom]) -> str:
        """The CG key of ``inst`` evaluated with ``facts`` (module docstring)."""
        if not facts:
            return inst.key
        key_of = self.key_of
        fact_keys = sorted(instance_key(f.predicate, [key_of(a) for a in f.args]) for f in facts)
        return instance_key(inst.stream, [*(key_of(x) for x in inst.inputs), *fact_keys])

    def keys(self, action: Any, state: frozenset[Atom]) -> list[str]:
        """The CG key of each stream instance of ``action`` applied in ``state``."""
        return [self.key(inst, self.facts(inst.stream, state)) for inst in action.streams]
