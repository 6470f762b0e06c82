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

The rule here (``phi_with_prior``): the prior's counts (A0, S0) of a key are scaled by
λ = min(1, m / A0), m = ``PRIOR_STRENGTH``, and added as pseudo-counts to the run's own
(a, s):

    φ(σ) = (s + λ·S0 + 1) / (a + λ·A0 + 1)

- With no prior (A0 = 0, every cold run) this is the paper's (s + 1) / (a + 1), computed by
  the same ``phi_of_counts``: cold runs are unchanged.
- The prior keeps its mean S0 / A0 but weighs at most m attempts, so by itself it prices an
  action at no more than m + 1 (``prior_cost_cap``).  With m = 1 a prior penalty never exceeds
  one unit action: the warm search, whose h does not see the prior, expands at most the states
  whose unit-cost f lies within one unit per penalised action of the cold search's, while
  among skeletons of equal length it tries those the prior trusts first.
- The run's own attempts enter at full weight, so the prior fades as the run gathers its own
  evidence (after a own attempts it is m / (a + m) of the estimate), and a key that fails
  again in this run is penalised by the paper's rule as if the prior were not there.

What the bound does not do: h still does not see the prior, so a warm run can expand more
than a cold one (on held-out Clutter problems up to about 3x the CPU time on a few, as often
faster on others).  It removes the blocking (with raw counts 6 of 10 warm runs found no
skeleton in 30 s; at m = 1, 1 of 20, on a problem cold did not solve either), not the
mismatch.  Giving the feedback-cost
heuristic entries from the prior would need the skeletons that earned them.

The store keeps raw counts (per run and per scene, ``lazytamp.db``); the rule is applied when a
run reads its starting Φ, so a prior can be recomputed under another rule without rerunning.
The same holds for Φ shared by different problems (goals) of one scene.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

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


PRIOR_STRENGTH = 1.0
"""m: the most attempts a warm start's prior counts weigh per key (``phi_with_prior``)."""


def _check_counts(key: str, attempts: int, successes: int) -> None:
    if not 0 <= successes <= attempts:
        raise ValueError(f"Φ[{key!r}]: need 0 <= successes <= attempts, got {successes}/{attempts}")


class InMemoryFeasibility:
    """Φ in a dict: key -> [attempts, successes].

    ``counts`` are this run's own (the paper's Φ, used as they are); ``prior`` are counts carried
    from other runs (a warm start), read through ``phi_with_prior``.  ``attempts`` / ``successes``
    / ``items`` report prior and own together; ``own_items`` what this run recorded."""

    __slots__ = ("_counts", "_prior", "_strength")

    def __init__(
        self,
        counts: dict[str, tuple[int, int]] | None = None,
        *,
        prior: Iterable[tuple[str, int, int]] = (),
        prior_strength: float = PRIOR_STRENGTH,
    ) -> None:
        self._counts: dict[str, list[int]] = {}
        for key, (attempts, successes) in (counts or {}).items():
            _check_counts(key, attempts, successes)
            self._counts[key] = [attempts, successes]
        self._prior: dict[str, tuple[int, int]] = {}
        for key, attempts, successes in prior:
            _check_counts(key, attempts, successes)
            self._prior[key] = (int(attempts), int(successes))
        self._strength = prior_strength

    def phi(self, key: str) -> float:
        """φ of ``key``: own counts with the prior's as bounded pseudo-counts (``phi_with_prior``)."""
        c = self._counts.get(key)
        a, s = (c[0], c[1]) if c is not None else (0, 0)
        p = self._prior.get(key) if self._prior else None
        if p is None:  # every key of a cold run
            return phi_of_counts(a, s)
        return phi_with_prior(a, s, p[0], p[1], self._strength)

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


def phi_with_prior(
    attempts: int,
    successes: int,
    prior_attempts: int,
    prior_successes: int,
    strength: float = PRIOR_STRENGTH,
) -> float:
    """φ of one key from this run's counts and a warm start's prior counts:
    (s + λ·S0 + 1) / (a + λ·A0 + 1) with λ = min(1, strength / A0) (the module docstring);
    ``phi_of_counts(attempts, successes)`` when there is no prior."""
    if prior_attempts <= 0:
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
    best = 1.0
    for inst in streams:
        v = stream_feasibility(inst.key, table)
        if v < best:
            best = v
    return best


class HasStreams(Protocol):
    """What φ(a|s) reads of an action: the stream instances it introduced."""

    @property
    def streams(self) -> Sequence[StreamInstance]: ...


def phi(action: HasStreams | None, table: Feasibility) -> float:
    """φ(a|s) of a GroundAction (anything with ``.streams``); 1.0 for the root's ``None``."""
    if action is None:
        return 1.0
    return phi_of_streams(action.streams, table)
