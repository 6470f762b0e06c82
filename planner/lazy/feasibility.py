"""Φ, the feasibility database, and the edge feasibility estimate φ(a|s).

Paper, Section "Incorporating Feedback" (Eq. for φ) and Section "Computation Graph
Keys": Φ keeps, per CG key of a stream instance, how many times refinement
evaluated it (attempts) and how many evaluations produced outputs (successes).
The feasibility of an action is the least feasible of the stream instances it
introduced:

    φ(a|s) = min over σ in a.streams of (N_success(σ) + 1) / (N_attempts(σ) + 1)

so an action whose streams were never evaluated has φ = 1 (optimism), and an
action without streams has φ = 1.

The formula is written once, in ``phi_of_counts``; every table and every priority reads φ
through it.  ``Feasibility`` is the interface; ``InMemoryFeasibility`` implements it with a
dict.  An SQLite-backed table (``lazytamp.db.feasibility``) implements the same four methods.

Φ carried across runs (a warm start) is a *prior*, not evidence of this run
---------------------------------------------------------------------------

Within one run the paper's rule c(a|s) = 1/φ(a|s) is exactly right: every failure was seen in
this problem, and A* meets each penalty together with the skeleton that earned it (with
feedback costs in h, ``lazytamp.planner.lazy.optimistic.FeedbackCostHeuristic`` registers an
entry for it, so h prices the same action ahead of every later state).  A warm start begins
from the Φ other runs of the scene left, and a CG key names an object by how it was made
(``grasp(b1)``), not by the state it is used in, so counts gathered under an obstruction that
is gone (or for another goal) stay attached to the key.  Taken as raw counts they raise g at
once while h knows nothing of them (the feedback heuristic's entries come only from skeletons
refined in *this* run): every state before a penalised action keeps its unit-cost f, and A*
must exhaust all of them below the penalised solution's cost before it pops a single
skeleton.  Measured on a Clutter problem solved cold in 4 skeletons: the raw prior's largest
cost was only 7 (12 of 199 keys below φ = 1), yet the warm search expanded 1282 nodes in 30 s
and found no skeleton; with the rule below it solved in 2 skeletons and half the CPU time.

The rule here (``phi_with_prior``), measured on held-out Clutter problems:

- **A prior key that ever succeeded carries no penalty.**  In one scene a CG key names the same
  stream instance (the same object, pose or grasp made the same way), so a success proves that
  instance feasible; its failures were sampling luck (an IK or motion sample that missed).
  Priced as counts, they made the known solution's keys dearer than untried alternatives
  (φ = 1): on one problem the warm run refined 8 skeletons where the cold run refined 3.
- **A prior key that never succeeded** (A0 attempts, S0 = 0) is a likely infeasibility (a grasp
  blocked by its neighbour): its counts are scaled by λ = min(1, m / A0) and added as
  pseudo-counts to the run's own (a, s):

      φ(σ) = (s + 1) / (a + λ·A0 + 1)

  so by itself the prior prices an action at most m + 1 (``prior_cost_cap``), and the run's own
  attempts enter at full weight (a key that fails again is penalised by the paper's rule).
- **h sees the prior.**  With feedback costs in h (``FeedbackCostHeuristic``), the first time
  the search generates an action whose instance the prior saw fail, the instance becomes an
  entry of the heuristic, with the state it is applied in as its conditions, as a failure of
  this run does after its refinement.  Then m = ``PRIOR_STRENGTH_SEEN`` (3): on Clutter
  problems solved cold in 6 and 7 skeletons the warm run refined 1, in a fifth of the CPU time;
  with m = 1 it refined 5 and 7.  Where h cannot see the prior (h on unit costs, LevinTS), a
  penalty that only g knows makes A* exhaust every state below it first, so m =
  ``PRIOR_STRENGTH`` (1): a prior penalty never exceeds one unit action.  ``lazy`` chooses
  between the two (``resolve_prior_strength``) unless the table was given a strength.
- With no prior (every cold run) φ is the paper's (s + 1) / (a + 1), computed by the same
  ``phi_of_counts``: cold runs are unchanged.

The store keeps raw counts (per run and per scene, ``lazytamp.db``); the rule is applied when a
run reads its starting Φ, so a prior can be recomputed under another rule without rerunning.
The same holds for Φ shared by different problems (goals) of one scene.

Samples beside the counts
-------------------------

Φ also keeps a few successful outputs per key (``keep_sample``, bounded, encoded: a
``lazytamp.planner.lazy.replay.Sample``), and a warm start's prior brings the ones earlier runs
kept (``prior_samples``), whose plan samples refinement replays before it samples
(``SampleReplay``).  They
change no count and no φ.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, Protocol, cast, runtime_checkable

from lazytamp.planner.lazy.replay import KeepsSamples, Sample, SampleShelf

if TYPE_CHECKING:  # only the .key attribute of a stream instance is used
    from lazytamp.planner.lazy.cg import StreamInstance


@runtime_checkable
class Feasibility(Protocol):
    """Φ: attempts and successes per stream-instance CG key."""

    def attempts(self, key: str) -> int: ...

    def successes(self, key: str) -> int: ...

    def record(self, key: str, success: bool) -> None: ...

    def items(self) -> Iterable[tuple[str, int, int]]:
        """Every (key, attempts, successes) recorded so far."""
        ...

    def phi(self, key: str) -> float:
        """φ of ``key``: ``phi_of_counts`` of the run's counts, with a warm start's prior
        counts as bounded pseudo-counts (``phi_with_prior``)."""
        ...

    def prior_failures(self) -> frozenset[str]:
        """The keys a warm start's prior priced: attempted, never succeeded (empty for a cold
        run); the feedback-cost heuristic learns them when the search first meets them."""
        ...

    def prior_proven(self) -> frozenset[str]:
        """The keys a warm start's prior saw succeed (empty for a cold run): A* breaks ties in
        f towards the nodes whose skeletons use fewest other keys (``LazyAStarPriority.tie_break``)."""
        ...

    def resolve_prior_strength(self, strength: float) -> None:
        """The run's choice of m for the prior (``lazy``: by whether h sees it); kept only if the
        table was made without an explicit ``prior_strength``."""
        ...

    def prior_samples(self, key: str) -> Sequence[Sample]:
        """The successful outputs of ``key`` a warm start's prior kept (plan samples first;
        none for a cold run): what refinement replays (``SampleReplay``)."""
        ...

    def wants_sample(self, key: str) -> bool:
        """Whether this run still keeps a sample of ``key`` that is not a plan's (bounded)."""
        ...

    def keep_sample(self, key: str, sample: Sample) -> None:
        """Keep one of this run's successful outputs of ``key`` (bounded per key, a plan's
        ahead of the others)."""
        ...

    def samples(self) -> Iterable[tuple[str, Sample]]:
        """Every (key, sample) this run kept (not the prior's)."""
        ...


PRIOR_STRENGTH = 1.0
"""m: the most attempts a warm start's prior counts weigh per key (``phi_with_prior``) when h
does not see the prior."""

PRIOR_STRENGTH_SEEN = 3.0
"""m when the feedback-cost heuristic learns the prior's failures (module docstring)."""


def _check_counts(key: str, attempts: int, successes: int) -> None:
    if not 0 <= successes <= attempts:
        raise ValueError(f"Φ[{key!r}]: need 0 <= successes <= attempts, got {successes}/{attempts}")


class InMemoryFeasibility(KeepsSamples):
    """Φ in a dict: key -> [attempts, successes].

    ``counts`` are this run's own (the paper's Φ, used as they are); ``prior`` are counts carried
    from other runs (a warm start), read through ``phi_with_prior``.  ``attempts`` / ``successes``
    / ``items`` report prior and own together; ``own_items`` what this run recorded."""

    __slots__ = ("_counts", "_explicit", "_prior", "_prior_samples", "_samples", "_strength")

    def __init__(
        self,
        counts: dict[str, tuple[int, int]] | None = None,
        *,
        prior: Iterable[tuple[str, int, int]] = (),
        prior_strength: float | None = None,
        prior_samples: Iterable[tuple[str, Sample]] = (),
    ) -> None:
        """``prior_strength``: m of ``phi_with_prior``; None lets the run choose it
        (``resolve_prior_strength``; ``PRIOR_STRENGTH`` until then).  ``prior_samples``:
        (key, sample) rows earlier runs kept, for refinement to replay."""
        self._samples = SampleShelf()
        self._prior_samples = SampleShelf(prior_samples)
        self._counts: dict[str, list[int]] = {}
        for key, (attempts, successes) in (counts or {}).items():
            _check_counts(key, attempts, successes)
            self._counts[key] = [attempts, successes]
        self._prior: dict[str, tuple[int, int]] = {}
        for key, attempts, successes in prior:
            _check_counts(key, attempts, successes)
            self._prior[key] = (int(attempts), int(successes))
        self._explicit = prior_strength is not None
        self._strength = prior_strength if prior_strength is not None else PRIOR_STRENGTH

    def resolve_prior_strength(self, strength: float) -> None:
        if not self._explicit:
            self._strength = strength

    def phi(self, key: str) -> float:
        """φ of ``key``: own counts with the prior's as bounded pseudo-counts (``phi_with_prior``)."""
        c = self._counts.get(key)
        a, s = (c[0], c[1]) if c is not None else (0, 0)
        p = self._prior.get(key) if self._prior else None
        if p is None:  # every key of a cold run
            return phi_of_counts(a, s)
        return phi_with_prior(a, s, p[0], p[1], self._strength)

    def prior_failures(self) -> frozenset[str]:
        return prior_failures_of(self._prior)

    def prior_proven(self) -> frozenset[str]:
        return prior_proven_of(self._prior)

    def attempts(self, key: str) -> int:
        c = self._counts.get(key)
        p = self._prior.get(key)
        return (c[0] if c is not None else 0) + (p[0] if p is not None else 0)

    def successes(self, key: str) -> int:
        c = self._counts.get(key)
        p = self._prior.get(key)
        return (c[1] if c is not None else 0) + (p[1] if p is not None else 0)

    def record(self, key: str, success: bool) -> None:
        c = self._counts.get(key)
        if c is None:
            c = self._counts[key] = [0, 0]
        c[0] += 1
        if success:
            c[1] += 1

    def items(self) -> Iterator[tuple[str, int, int]]:
        for key, (a, s) in self._counts.items():
            p = self._prior.get(key)
            yield (key, a + p[0], s + p[1]) if p is not None else (key, a, s)
        for key, (a, s) in self._prior.items():
            if key not in self._counts:
                yield key, a, s

    def own_items(self) -> Iterator[tuple[str, int, int]]:
        """What this run recorded (without the prior)."""
        for key, (a, s) in self._counts.items():
            yield key, a, s

    def __len__(self) -> int:
        return len(self._counts) + sum(1 for k in self._prior if k not in self._counts)

    def to_dict(self) -> dict[str, dict[str, int]]:
        return {k: {"attempts": a, "successes": s} for k, a, s in self.items()}


def phi_of_counts(attempts: float, successes: float) -> float:
    """φ of one stream instance from its counts: (N_success + 1) / (N_attempts + 1), the paper's
    estimate with one optimistic success before any attempt (1.0 when never attempted)."""
    return (successes + 1) / (attempts + 1)


def prior_failures_of(prior: dict[str, tuple[int, int]]) -> frozenset[str]:
    """The keys of a prior (key -> (attempts, successes)) that ``phi_with_prior`` prices:
    attempted and never successful."""
    return frozenset(k for k, (a, s) in prior.items() if a > 0 and s == 0)


def prior_proven_of(prior: dict[str, tuple[int, int]]) -> frozenset[str]:
    """The keys of a prior (key -> (attempts, successes)) that ever succeeded."""
    return frozenset(k for k, (_, s) in prior.items() if s > 0)


def phi_with_prior(
    attempts: int,
    successes: int,
    prior_attempts: int,
    prior_successes: int,
    strength: float = PRIOR_STRENGTH,
) -> float:
    """φ of one key from this run's counts and a warm start's prior counts: (s + 1) /
    (a + λ·A0 + 1) with λ = min(1, strength / A0) for a prior that never succeeded (the module
    docstring); ``phi_of_counts(attempts, successes)`` when there is no prior or it succeeded."""
    if prior_attempts <= 0 or prior_successes > 0:
        return phi_of_counts(attempts, successes)
    lam = min(1.0, strength / prior_attempts)
    return phi_of_counts(attempts + lam * prior_attempts, successes + lam * prior_successes)


def prior_cost_cap(strength: float = PRIOR_STRENGTH) -> float:
    """The most c = 1/φ a prior alone can give an action: strength + 1."""
    return strength + 1.0


def stream_feasibility(key: str, table: Feasibility) -> float:
    """φ of one stream-instance key in ``table`` (its ``phi``: ``phi_of_counts``, with a warm
    start's prior through ``phi_with_prior``)."""
    return table.phi(key)


def phi_of_streams(streams: Iterable[StreamInstance], table: Feasibility) -> float:
    """min over the instances of their φ (``stream_feasibility``); 1.0 for no instances."""
    return phi_of_keys([inst.key for inst in streams], table)


def phi_of_keys(keys: Iterable[str], table: Feasibility) -> float:
    """min over the stream-instance keys of their φ (``stream_feasibility``); 1.0 for none."""
    best = 1.0
    for key in keys:
        v = stream_feasibility(key, table)
        if v < best:
            best = v
    return best


def action_stream_keys(node: Any) -> Sequence[str]:
    """The CG keys of the instances of ``node.action.streams`` (none at the root): the node's
    ``stream_keys`` where it has them (a skeleton-search node, without building its instances)."""
    keys = getattr(node, "stream_keys", None)
    if keys is not None:
        return cast(Sequence[str], keys)
    action = node.action
    return () if action is None else [inst.key for inst in action.streams]


class HasStreams(Protocol):
    """What φ(a|s) reads of an action: the stream instances it introduced."""

    @property
    def streams(self) -> Sequence[StreamInstance]: ...


def phi(action: HasStreams | None, table: Feasibility) -> float:
    """φ(a|s) of a GroundAction (anything with ``.streams``); 1.0 for the root's ``None``."""
    if action is None:
        return 1.0
    return phi_of_streams(action.streams, table)
