"""Sample replay: a warm start's refinement tries the prior's successful stream outputs first.

Paper, Algorithm "Skeleton Refinement" (the line ō = next(σ), one stream *evaluation*, Section
"Background: PDDL and PDDLStream") and Section "Incorporating Feedback" (Φ, per CG key of a
stream instance).  Φ counts attempts and successes; beside the counts it keeps, per CG key, a
few outputs that succeeded (``Sample``: the input values, with a fluent stream's state facts,
and the output values, both encoded by ``lazytamp.planner.values.ValueCodec``).  A warm run
starts from the Φ other runs of the scene left (a *prior*); with ``LazyConfig.replay`` its
``next(σ)`` first hands out the prior's *proven* samples of σ's key (outputs of a plan an earlier
run returned, ``in_plan``) whose inputs equal σ's concrete inputs, one per evaluation, and then
goes on with the sampler, as a cold run does (``SampleReplay.replayed_output``, the one place
refinement reads them).

Why that is sound:

* a CG key names an object by how it was made (``sample-grasp(b1)[0]``), so within one scene a
  key's samples are candidates for the same instance, and inputs are compared *by value* (their
  encodings): a stored IK solution is replayed only for the very grasp and pose it was solved
  for, so every certified fact of a replayed output holds as it did when it was sampled;
* only streams with outputs are replayed; every test (collision checks against the objects
  where this skeleton puts them) is evaluated as usual, so a replayed placement that an
  obstruction now blocks fails its test and refinement backtracks as for a fresh sample (the
  next ``next(σ)`` gives the next stored sample, then fresh ones); a plan is exact and passes
  the domain's validator like any other;
* Φ records a replayed output as an attempt and a success of its key, like a sampled one.

Why only a plan's samples: a stream's other successes (kept too, so the rule can change without
rerunning) are the first samples its sampler drew, and a warm run's sampler, seeded alike on
the same scene, likely draws much the same values again once the replayed ones are used up, so
replaying them spends refinement passes twice on the same candidates.  Measured on held-out
Clutter and Stacking problems whose cold run found no plan (only such samples to replay),
replaying every success took more evaluations than not replaying on three of the four goal
edits both solved (304 -> 501, 860 -> 1154) and lost one (clutter-test-7505 with an edited goal:
solved in 1.5 s without replay, not in 30 s with it); where a plan was kept its samples come
first either way.

A cold run (no prior, or ``LazyConfig.replay`` off) never replays, so its samples and plans
are unchanged.  Every run *keeps* samples for later runs (``Feasibility.keep_sample``): the
first ``SAMPLES_PER_KEY`` successes of each key, and at the end the outputs of the plan it
returns (``in_plan``, kept ahead of the others).  Values the codec cannot write (a type without
a ``ValueHook``) or whose encoding is longer than ``SAMPLE_CHARS_LIMIT`` are not kept (counted
in ``refused``).  Measured on Clutter and Stacking problems of the rearrangement domain
(encoded sizes, mean time of one evaluation): grasp ~0.1 kB / 0.05 ms, table or block
placement ~0.1 kB / 0.05 ms, IK (pre-grasp and grasp confs) ~0.3 kB / 3 ms, pick or place
motion ~1.4 kB / 11-16 ms.  Grasps and placements cost nothing to sample but are the inputs of
the IK and motions that do: only a replayed grasp lets the IK solved for it match, so every
stream's outputs are kept; the limit (16 kB) only keeps out an exceptionally long trajectory.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from lazytamp.planner.values import DEFAULT_CODEC, UnsupportedValue, ValueCodec

if TYPE_CHECKING:
    from lazytamp.planner.lazy.feasibility import Feasibility

SAMPLES_PER_KEY = 4
"""At most this many samples are kept per CG key (those of a plan first)."""

SAMPLE_CHARS_LIMIT = 16_000
"""A sample whose encoded inputs and outputs are longer than this is not kept."""


@dataclass(frozen=True, slots=True)
class Sample:
    """One successful evaluation of a stream instance, encoded (``ValueCodec.dumps``):
    ``inputs`` the input values (with a fluent stream's state facts: ``(inputs, facts)``),
    ``outputs`` the output tuple; ``in_plan`` when the outputs are part of a returned plan."""

    inputs: str
    outputs: str
    in_plan: bool = False

    def same(self, other: Sample) -> bool:
        """The same evaluation (inputs and outputs), whether or not in a plan."""
        return self.inputs == other.inputs and self.outputs == other.outputs


def merge_samples(
    newer: Iterable[Sample], older: Iterable[Sample], limit: int = SAMPLES_PER_KEY
) -> list[Sample]:
    """One key's samples after adding ``newer`` to ``older``: plan samples first (newer before
    older), then the others (newer first), each evaluation once (as a plan sample if it was one
    in either), at most ``limit``."""
    every = [*newer, *older]
    out: list[Sample] = []
    for want_plan in (True, False):
        for s in every:
            if s.in_plan != want_plan:
                continue
            if any(o.same(s) for o in out):
                continue
            out.append(s)
    return out[:limit]


class SampleShelf:
    """The samples of a run (or a prior), per CG key, bounded by ``limit`` per key."""

    __slots__ = ("_by_key", "limit")

    def __init__(
        self, rows: Iterable[tuple[str, Sample]] = (), limit: int = SAMPLES_PER_KEY
    ) -> None:
        self.limit = limit
        self._by_key: dict[str, list[Sample]] = {}
        for key, sample in rows:
            self.add(key, sample)

    def has_room(self, key: str) -> bool:
        """Whether a sample of ``key`` that is not a plan's would still be kept."""
        kept = self._by_key.get(key)
        return kept is None or len(kept) < self.limit

    def add(self, key: str, sample: Sample) -> None:
        """Keep ``sample`` (a plan's ahead of the others; nothing when the key is full of
        samples at least as good)."""
        kept = self._by_key.get(key)
        if kept is None:
            self._by_key[key] = [sample]
            return
        self._by_key[key] = merge_samples([sample], kept, self.limit)

    def get(self, key: str) -> Sequence[Sample]:
        return self._by_key.get(key, ())

    def items(self) -> Iterator[tuple[str, Sample]]:
        for key, samples in self._by_key.items():
            for s in samples:
                yield key, s

    def __len__(self) -> int:
        return sum(len(v) for v in self._by_key.values())

    def __bool__(self) -> bool:
        return bool(self._by_key)


class KeepsSamples:
    """Φ's side of the sample replay (``Feasibility.prior_samples`` and the rest), one
    implementation for every Φ that holds the prior's samples in ``_prior_samples`` and the
    samples this run kept in ``_samples``."""

    __slots__ = ()
    _prior_samples: SampleShelf
    _samples: SampleShelf

    def prior_samples(self, key: str) -> Sequence[Sample]:
        return self._prior_samples.get(key)

    def wants_sample(self, key: str) -> bool:
        return self._samples.has_room(key)

    def keep_sample(self, key: str, sample: Sample) -> None:
        self._samples.add(key, sample)

    def samples(self) -> Iterator[tuple[str, Sample]]:
        """The samples this run kept (not the prior's)."""
        return self._samples.items()


class SampleReplay:
    """What refinement does with Φ's samples in one run: replays the prior's (when ``replay``)
    and keeps its own successes (``Feasibility.keep_sample``).  Counters: ``replayed`` outputs
    handed out, ``kept`` samples given to Φ, ``refused`` successes the codec could not write or
    that were too long."""

    def __init__(self, table: Feasibility, codec: ValueCodec | None, *, replay: bool) -> None:
        self.table = table
        self.codec = codec if codec is not None else DEFAULT_CODEC
        self.replay = replay
        self.replayed = 0
        self.kept = 0
        self.refused = 0
        self._cursor: dict[tuple[str, str], int] = {}  # (key, encoded inputs) -> samples used
        self._decoded: dict[str, tuple[Any, ...]] = {}  # encoded outputs -> one decoded value

    def _inputs(self, inputs: tuple[Any, ...], facts: list[tuple[Any, ...]] | None) -> str | None:
        try:
            return self.codec.dumps(inputs if facts is None else (inputs, facts))
        except UnsupportedValue:
            return None

    def replayed_output(
        self,
        key: str,
        inputs: tuple[Any, ...],
        facts: list[tuple[Any, ...]] | None,
        arity: int,
    ) -> tuple[Any, ...] | None:
        """next(σ) from the prior: the next stored output of ``key`` for these concrete inputs
        (the same decoded object each time it is handed out), or None when none is left (the
        caller then evaluates the sampler).  A stored output that is not a tuple of ``arity``
        values (written for another version of the stream) is skipped."""
        if not self.replay:
            return None
        samples = self.table.prior_samples(key)
        if not samples:
            return None
        encoded = self._inputs(inputs, facts)
        if encoded is None:
            return None
        used = self._cursor.get((key, encoded), 0)
        matching = [s for s in samples if s.in_plan and s.inputs == encoded]
        if used >= len(matching):
            return None
        self._cursor[(key, encoded)] = used + 1
        text = matching[used].outputs
        out = self._decoded.get(text)
        if out is None:
            try:
                decoded = self.codec.loads(text)
            except (ValueError, KeyError):  # a sample this codec cannot read: sample instead
                return None
            if type(decoded) is not tuple or len(decoded) != arity:
                return None
            out = self._decoded[text] = decoded
        self.replayed += 1
        return out

    def keep(
        self,
        key: str,
        inputs: tuple[Any, ...],
        facts: list[tuple[Any, ...]] | None,
        outputs: tuple[Any, ...],
        *,
        in_plan: bool = False,
    ) -> None:
        """Give Φ one successful evaluation (bounded: nothing to encode when ``key`` is full,
        unless the outputs are a plan's)."""
        if not in_plan and not self.table.wants_sample(key):
            return
        encoded = self._inputs(inputs, facts)
        try:
            out = self.codec.dumps(outputs) if encoded is not None else None
        except UnsupportedValue:
            out = None
        if encoded is None or out is None or len(encoded) + len(out) > SAMPLE_CHARS_LIMIT:
            self.refused += 1
            return
        self.table.keep_sample(key, Sample(encoded, out, in_plan))
        self.kept += 1
