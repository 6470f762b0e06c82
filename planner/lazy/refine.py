"""Skeleton refinement (the inner search): Algorithm "Skeleton Refinement" of the paper.

Paper, Section "Skeleton Refinement (Inner Search)":

    def refine(π, N_max, Φ)
      for d := 0 to N_max
        x := ∅
        for a ∈ π
          for σ ∈ a.streams
            ō = next(σ);  Φ[σ].attempts++
            if ō = null: break            # stream failed
            Φ[σ].success++;  x := x ∪ {ō}
          if all streams successful: record x as partial grounding of a
          elif any partial grounding x' of a exists: x := x'
          else break                      # dead end
      return x if all actions grounded else null

Here: ``n_max`` passes; within a pass the stream instances of each action are
evaluated in CG order (a problem's *deferred* streams, and what reads their outputs, after the
action's other instances: ``refinement_steps``) on *concrete* inputs (an initial object's value from
``problem.value``; an optimistic object's value sampled earlier in this pass or
taken from the reused partial grounding).  Φ is updated on every attempt under the
instance's CG key.  Sampler instances come from a ``SamplerPool`` that the caller
keeps across refinements (one instance per stream and concrete inputs: samples with
replacement).  A sampler that raises, or returns something other than an output tuple of the
stream's arity, is a failed evaluation and a *sampler error*: ``SamplerErrors`` counts them
over a run with the stream's name and what went wrong, and once more than its ``limit`` have
occurred refinement returns at once with ``sampler_error`` set (LAZY then ends the run with
that message: a user's bug is named, not retried until the deadline).  ``should_stop`` (deadline,
cancel) is checked between evaluations and is what ``lazytamp.planner.samplers.stop_requested()``
answers during one, so that a long sampler (a motion planner) can give up early; a failed
evaluation after which ``should_stop`` holds is not recorded in Φ (it was cut short, not
refuted) and refinement returns ``stopped``.  When several partial groundings of an action
were recorded, the one reused is drawn uniformly with the seeded ``rng``; with
``PartialGroundings`` (LAZY's default, ``LazyConfig.keep_groundings``) the recorded groundings of
a skeleton prefix outlive the refinement, so a skeleton found again, or one that shares a prefix
of tree actions with an earlier one, goes on from them where its fresh samples fail.  A fluent
stream's sampler receives the facts of the state its action is applied in (``fluents=[...]``,
on concrete values) and Φ counts its evaluations under the key that includes them
(``lazytamp.planner.lazy.fluents``).  A negated test ``~<test>`` (``lazytamp.planner.lazy.negated``)
evaluates ``<test>``'s sampler and succeeds iff it returns no output; Φ records that under the
negated instance's own key, so a negation that turned out false steers the search away (a
negated fluent test's sampler, like its test's, receives the state's facts).  A disjunction of
tests ``<test>|<test>`` evaluates the tests in order and succeeds at the first that succeeds.

**Sample replay (warm start).**  The line ō = next(σ) is ``next_output``: given a
``SampleReplay`` whose Φ carries a prior's samples, a stream instance with outputs first gets
the outputs its CG key had, on the same concrete inputs, in a plan an earlier run returned, one
per evaluation, then its sampler's (``lazytamp.planner.lazy.replay``); tests are always evaluated.
Φ records either kind of evaluation alike, and every success is offered to Φ to keep for later
runs, as are the outputs of the solution when the refinement grounds every action.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from lazytamp.planner.events import Emitter, FeasibilityUpdated, StreamEvaluated
from lazytamp.planner.lazy.cg import disjunct_streams, is_optimistic, negated_base
from lazytamp.planner.lazy.feasibility import Feasibility
from lazytamp.planner.lazy.fluents import FluentStreams
from lazytamp.planner.lazy.replay import SampleReplay
from lazytamp.planner.pddl.model import Atom, StreamSchema
from lazytamp.planner.samplers import Outcome, SamplerPool, stop_scope
from lazytamp.planner.structs import PDDLStreamProblem


@dataclass
class SamplerErrors:
    """The sampler errors of one run: how many, the first (for the message), and how many are
    tolerated (``limit``; None: any number, each only a failed evaluation)."""

    limit: int | None = None
    count: int = 0
    first: str | None = None

    def note(self, message: str) -> bool:
        """Count one error; True when the run is now over its limit."""
        self.count += 1
        if self.first is None:
            self.first = message
        return self.limit is not None and self.count > self.limit


def sampler_error_message(
    inst: Any, outcome: Any, out: tuple[Any, ...] | None, problem: PDDLStreamProblem
) -> str | None:
    """What went wrong in one evaluation of ``inst`` (None: nothing, a plain failure)."""
    if outcome.error is None and (out is None or len(out) == len(inst.outputs)):
        return None
    try:
        declared = " ".join(problem.streams.stream(inst.stream).outputs)
    except KeyError:
        declared = " ".join(inst.outputs)
    where = f"the sampler of stream {inst.stream!r} (instance {inst.key})"
    if out is not None and len(out) != len(inst.outputs):
        text = repr(out)
        text = text if len(text) <= 80 else text[:77] + "..."
        return (
            f"{where} returned {len(out)} values, expected {len(inst.outputs)} "
            f"(:outputs ({declared})): {text}"
        )
    if outcome.error is None:
        return None
    if outcome.raised:
        hint = ""
        if "keyword argument 'fluents'" in outcome.error:
            hint = " (a stream with :fluents: its sampler is called with fluents=[...], PDDLStream's keyword)"
        return f"{where} raised {outcome.error}{hint}"
    return f"{where} {outcome.error}; expected a tuple of {len(inst.outputs)} value(s)"


def disjunctive_outcome(tests: Sequence[Callable[[], Outcome]]) -> Outcome:
    """The evaluation of a disjunction of tests (``lazytamp.planner.lazy.negated``) from its
    tests' (evaluated in order, up to the first that succeeds): it succeeds, with no outputs,
    iff one does; a sampler error stays an error."""
    exhausted = True
    for evaluate in tests:
        outcome = evaluate()
        if outcome.error is not None:
            return outcome
        if outcome.outputs:
            return Outcome([()])
        exhausted = exhausted and outcome.exhausted
    return Outcome([], exhausted=exhausted)


def negated_outcome(test: Outcome) -> Outcome:
    """The evaluation of a negated test (PDDLStream's negated stream) from one of its test: it
    succeeds, with no outputs, iff the test returned none; a sampler error stays an error."""
    if test.error is not None:
        return test
    if test.outputs:
        return Outcome([], exhausted=test.exhausted)
    return Outcome([()])


@dataclass(frozen=True, slots=True)
class PartialGrounding:
    """A partial grounding of a skeleton prefix: its parent's (the prefix one step shorter)
    and the outputs the last step's stream instances bound (so kept groundings share their
    common prefixes instead of copying them)."""

    parent: PartialGrounding | None
    outputs: tuple[tuple[str, Any], ...]

    def bindings(self) -> dict[str, Any]:
        """Optimistic object -> concrete value, for every step of the prefix."""
        chain: list[tuple[tuple[str, Any], ...]] = []
        at: PartialGrounding | None = self
        while at is not None:
            chain.append(at.outputs)
            at = at.parent
        out: dict[str, Any] = {}
        for outputs in reversed(chain):
            out.update(outputs)
        return out


@dataclass
class PartialGroundings:
    """Partial groundings of skeleton prefixes kept across the refinements of one run.

    The paper's refinement records, per action of the skeleton, the partial groundings of the
    passes that grounded it, and a later pass whose action fails continues from one of them.
    LAZY's search tree is kept across iterations, so a skeleton found again (Beam_1 finds the
    same one until feedback turns the policy away) or one that shares a prefix with an earlier
    skeleton refines the same tree actions: this table keeps their partial groundings from
    refinement to refinement, keyed by the prefix (the actions and their stream instances, so
    the same optimistic objects made the same way).  A pass still samples every action first
    and falls back on a kept grounding only where that fails, so each refinement reaches the
    later actions, whose streams are then the ones tried and recorded in Φ.  At most ``limit``
    groundings are kept per prefix (one chosen at random is replaced when it is full)."""

    limit: int = 16
    prefixes: dict[tuple[int, tuple[Any, ...]], int] = field(default_factory=dict)
    kept: list[list[PartialGrounding]] = field(default_factory=list)

    def lists(
        self, steps: Sequence[tuple[int, tuple[Any, ...]]], skeleton: Sequence[Any]
    ) -> list[list[PartialGrounding]]:
        """The kept groundings of each prefix of ``steps`` (lists this table owns)."""
        out: list[list[PartialGrounding]] = []
        parent = -1
        for i, instances in steps:
            sig = (str(skeleton[i]), tuple((x.stream, x.inputs, x.outputs) for x in instances))
            at = self.prefixes.get((parent, sig))
            if at is None:
                at = self.prefixes[(parent, sig)] = len(self.kept)
                self.kept.append([])
            out.append(self.kept[at])
            parent = at
        return out

    def keep(
        self, kept: list[PartialGrounding], grounding: PartialGrounding, rng: random.Random
    ) -> None:
        """Add ``grounding`` to a prefix's ``kept`` list (replacing one at random when full)."""
        if len(kept) < self.limit:
            kept.append(grounding)
        else:
            kept[rng.randrange(len(kept))] = grounding


@dataclass
class RefinementResult:
    bindings: dict[str, Any] | None  # optimistic object -> concrete value; None on failure
    failed_index: int | None  # deepest action index where a pass hit a dead end
    evaluations: int  # stream evaluations performed (replayed samples included)
    passes: int  # passes started
    stopped: bool = False  # interrupted by should_stop (deadline / cancel)
    sampler_error: str | None = None  # set when the run's sampler errors went over their limit

    @property
    def success(self) -> bool:
        return self.bindings is not None


def refine_detailed(
    skeleton: Sequence[Any],
    n_max: int,
    table: Feasibility,
    problem: PDDLStreamProblem,
    *,
    pool: SamplerPool | None = None,
    rng: random.Random | None = None,
    should_stop: Callable[[], bool] | None = None,
    emitter: Emitter | None = None,
    skeleton_id: int = 0,
    errors: SamplerErrors | None = None,
    fluents: FluentStreams | None = None,
    states: Sequence[frozenset[Atom]] | None = None,
    replay: SampleReplay | None = None,
    partials: PartialGroundings | None = None,
) -> RefinementResult:
    """Algorithm "Skeleton Refinement" on a list of GroundActions; see the module docstring.
    With fluent streams, ``states[i]`` is the state action i is applied in (``fluents``);
    ``replay`` replays a prior's samples and keeps this run's (``next_output``); ``partials``
    keeps the partial groundings across refinements (``PartialGroundings``; None: this
    refinement's only)."""
    if n_max < 1:
        raise ValueError(f"n_max must be at least 1, got {n_max}")
    pool = pool if pool is not None else SamplerPool(problem.stream_map)
    rng = rng if rng is not None else random.Random(0)
    em = emitter if emitter is not None and emitter.active else None
    value = problem.value
    record = table.record
    steps = refinement_steps(skeleton, problem.deferred)
    partial: list[list[PartialGrounding]] = (
        [[] for _ in steps] if partials is None else partials.lists(steps, skeleton)
    )
    deepest: int | None = None
    evaluations = 0
    for d in range(n_max):
        groundings: dict[str, Any] = {}
        base: PartialGrounding | None = None  # the partial grounding the step extends
        grounded_all = True
        for k, (i, instances) in enumerate(steps):
            ok = True
            bound: list[tuple[str, Any]] = []
            for inst in instances:
                if should_stop is not None and should_stop():
                    return RefinementResult(None, deepest, evaluations, d + 1, stopped=True)
                try:
                    inputs = tuple(
                        groundings[x] if is_optimistic(x) else value(x) for x in inst.inputs
                    )
                except KeyError as exc:
                    raise ValueError(
                        f"stream instance {inst} of action {skeleton[i]} uses {exc.args[0]} before "
                        "any earlier instance in CG order produces it"
                    ) from None
                key = inst.key
                state_facts = None
                if fluents is not None and inst.stream in fluents.fluents:
                    if states is None:
                        raise ValueError(f"stream {inst.stream!r} reads fluents: give the states")
                    facts = fluents.facts(inst.stream, states[i])
                    key = fluents.key(inst, facts)
                    state_facts = [
                        (
                            f.predicate,
                            *(groundings[x] if is_optimistic(x) else value(x) for x in f.args),
                        )
                        for f in facts
                    ]
                outcome, replayed = next_output(
                    inst,
                    key,
                    inputs,
                    state_facts,
                    pool,
                    replay,
                    should_stop,
                    problem.streams.stream,
                )
                evaluations += 1
                if not outcome.outputs and should_stop is not None and should_stop():
                    # cut short by the deadline / cancel flag: not a refutation, keep Φ as is
                    return RefinementResult(None, deepest, evaluations, d + 1, stopped=True)
                out: tuple[Any, ...] | None = outcome.outputs[0] if outcome.outputs else None
                error = sampler_error_message(inst, outcome, out, problem)
                if error is not None:
                    out = None
                record(key, out is not None)
                if em is not None:
                    em.emit(
                        StreamEvaluated(
                            skeleton_id=skeleton_id,
                            stream=inst.stream,
                            cg_key=key,
                            inputs=inputs,  # raw values: to_dict() renders them JSON-safe
                            outputs=out,
                            error=error,
                            replayed=replayed,
                        )
                    )
                    em.emit(
                        FeasibilityUpdated(
                            cg_key=key,
                            attempts=table.attempts(key),
                            successes=table.successes(key),
                        )
                    )
                if error is not None and errors is not None and errors.note(error):
                    return RefinementResult(
                        None, deepest, evaluations, d + 1, sampler_error=errors.first
                    )
                if out is None:
                    ok = False
                    break  # stream failed
                if replay is not None and not replayed and inst.outputs:
                    replay.keep(key, inputs, state_facts, out)
                for obj, v in zip(inst.outputs, out, strict=True):
                    groundings[obj] = v
                    bound.append((obj, v))
            if ok:  # a partial grounding up to step k
                base = PartialGrounding(base, tuple(bound))
                if partials is None:
                    partial[k].append(base)
                else:
                    partials.keep(partial[k], base, rng)
            elif partial[k]:
                base = partial[k][rng.randrange(len(partial[k]))]
                groundings = base.bindings()
            else:
                deepest = i if deepest is None else max(deepest, i)
                grounded_all = False
                break  # dead end: back to the first action
        if grounded_all:
            if replay is not None:
                keep_plan_samples(skeleton, groundings, problem, replay, fluents, states)
            return RefinementResult(groundings, deepest, evaluations, d + 1)
    return RefinementResult(None, deepest, evaluations, n_max)


def refinement_steps(
    skeleton: Sequence[Any], deferred: frozenset[str] = frozenset()
) -> list[tuple[int, tuple[Any, ...]]]:
    """The steps of one refinement pass: (action index, stream instances in CG order).

    Without deferred streams, one step per action: the paper's order.  With them, each action
    has two steps, in action order: first its instances that neither are of a deferred stream
    nor read an output of one of its deferred instances, then those (PDDLStream's deferred
    evaluation: an expensive stream that rarely fails, a motion planner, runs only once its
    action's cheaper streams have succeeded in the pass).  Every instance still follows the
    instances whose outputs it reads.  Deferral stays within an action: a later action's
    failure does not skip an earlier action's motion, whose tests are feedback Φ would
    otherwise not get (deferring every motion to the end of the pass made LAZY(h_add) solve
    fewer Clutter problems: its feedback missed the trajectories' collisions)."""
    if not deferred:
        return [(i, tuple(action.streams)) for i, action in enumerate(skeleton)]
    steps: list[tuple[int, tuple[Any, ...]]] = []
    for i, action in enumerate(skeleton):
        late: set[str] = set()  # outputs of this action's deferred instances (and readers')
        now, later = [], []
        for inst in action.streams:
            if inst.stream in deferred or any(x in late for x in inst.inputs):
                later.append(inst)
                late.update(inst.outputs)
            else:
                now.append(inst)
        steps.append((i, tuple(now)))
        if later:
            steps.append((i, tuple(later)))
    return steps


def next_output(
    inst: Any,
    key: str,
    inputs: tuple[Any, ...],
    state_facts: list[tuple[Any, ...]] | None,
    pool: SamplerPool,
    replay: SampleReplay | None,
    should_stop: Callable[[], bool] | None,
    schema_of: Callable[[str], StreamSchema] | None = None,
) -> tuple[Outcome, bool]:
    """ō = next(σ): one evaluation of stream instance ``inst`` (CG key ``key``) on concrete
    ``inputs``; True beside the outcome when it is a prior's sample replayed (``SampleReplay``:
    a stream with outputs, under a warm start), else the sampler was evaluated (a negated
    test's: its test's sampler, ``negated_outcome``; a disjunction of tests': theirs, on the
    inputs split by their arities and the state's facts on their own ``:fluents``, read from
    ``schema_of``, ``disjunctive_outcome``)."""
    if replay is not None and inst.outputs:
        out = replay.replayed_output(key, inputs, state_facts, len(inst.outputs))
        if out is not None:
            return Outcome([out]), True
    base = negated_base(inst.stream)
    tests = disjunct_streams(inst.stream) if base is None else None
    with stop_scope(should_stop):
        if tests is not None:
            assert schema_of is not None, "a disjunction of tests needs its tests' schemas"
            calls = []
            start = 0
            for test in tests:
                schema = schema_of(test)
                part = inputs[start : start + len(schema.inputs)]
                start += len(schema.inputs)
                facts = None
                if schema.fluents:
                    mine = set(schema.fluents)
                    facts = [f for f in state_facts or () if f[0] in mine]
                calls.append(lambda t=test, p=part, f=facts: pool.get(t, p, f).next())
            return disjunctive_outcome(calls), False
        if base is None:
            return pool.get(inst.stream, inputs, state_facts).next(), False
        # a negated test (no outputs, never replayed): succeeds iff the test fails
        return negated_outcome(pool.get(base, inputs, state_facts).next()), False


def keep_plan_samples(
    skeleton: Sequence[Any],
    groundings: dict[str, Any],
    problem: PDDLStreamProblem,
    replay: SampleReplay,
    fluents: FluentStreams | None,
    states: Sequence[frozenset[Atom]] | None,
) -> None:
    """Offer Φ the outputs of every stream instance of a grounded skeleton (``in_plan``: kept
    ahead of the other samples of their keys)."""
    value = problem.value

    def concrete(x: str) -> Any:
        return groundings[x] if is_optimistic(x) else value(x)

    for i, action in enumerate(skeleton):
        for inst in action.streams:
            if not inst.outputs:
                continue
            key, state_facts = inst.key, None
            if fluents is not None and states is not None and inst.stream in fluents.fluents:
                facts = fluents.facts(inst.stream, states[i])
                key = fluents.key(inst, facts)
                state_facts = [(f.predicate, *(concrete(x) for x in f.args)) for f in facts]
            inputs = tuple(concrete(x) for x in inst.inputs)
            outputs = tuple(groundings[o] for o in inst.outputs)
            replay.keep(key, inputs, state_facts, outputs, in_plan=True)


def refine(
    skeleton: Sequence[Any],
    n_max: int,
    table: Feasibility,
    problem: PDDLStreamProblem,
    **kwargs: Any,
) -> dict[str, Any] | None:
    """The binding of every optimistic object of the skeleton, or None (Algorithm "Skeleton
    Refinement"); keyword arguments as for ``refine_detailed``."""
    return refine_detailed(skeleton, n_max, table, problem, **kwargs).bindings
