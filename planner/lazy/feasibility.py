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


class InMemoryFeasibility:
    """Φ in a dict: key -> [attempts, successes]."""

    __slots__ = ("_counts",)

    def __init__(self, counts: dict[str, tuple[int, int]] | None = None) -> None:
        self._counts: dict[str, list[int]] = {}
        for key, (attempts, successes) in (counts or {}).items():
            if not 0 <= successes <= attempts:
                raise ValueError(
                    f"Φ[{key!r}]: need 0 <= successes <= attempts, got {successes}/{attempts}"
                )
            self._counts[key] = [attempts, successes]

    def attempts(self, key: str) -> int:
        c = self._counts.get(key)
        return c[0] if c is not None else 0

    def successes(self, key: str) -> int:
        c = self._counts.get(key)
        return c[1] if c is not None else 0

    def record(self, key: str, success: bool) -> None:
        c = self._counts.get(key)
        if c is None:
            c = self._counts[key] = [0, 0]
        c[0] += 1
        if success:
            c[1] += 1

    def items(self) -> Iterator[tuple[str, int, int]]:
        for key, (a, s) in self._counts.items():
            yield key, a, s

    def __len__(self) -> int:
        return len(self._counts)

    def to_dict(self) -> dict[str, dict[str, int]]:
        return {k: {"attempts": a, "successes": s} for k, a, s in self.items()}


def phi_of_counts(attempts: int, successes: int) -> float:
    """φ of one stream instance from its counts: (N_success + 1) / (N_attempts + 1), the paper's
    estimate with one optimistic success before any attempt (1.0 when never attempted)."""
    return (successes + 1) / (attempts + 1)


def stream_feasibility(key: str, table: Feasibility) -> float:
    """φ of one stream-instance key in ``table`` (``phi_of_counts`` of its counts)."""
    return phi_of_counts(table.attempts(key), table.successes(key))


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
