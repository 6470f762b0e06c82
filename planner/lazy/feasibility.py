"""Φ, the feasibility database, and the edge feasibility estimate φ(a|s).

Paper, Section "Incorporating Feedback" (Eq. for φ) and Section "Computation Graph
Keys": Φ keeps, per CG key of a stream instance, how many times refinement
evaluated it (attempts) and how many evaluations produced outputs (successes).
The feasibility of an action is the least feasible of the stream instances it
introduced:

    φ(a|s) = min over σ in a.streams of (N_success(σ) + 1) / (N_attempts(σ) + 1)

so an action whose streams were never evaluated has φ = 1 (optimism), and an
action without streams has φ = 1.

``Feasibility`` is the interface; ``InMemoryFeasibility`` implements it with a dict.
An SQLite-backed table (db/) implements the same four methods.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:  # only the .streams attribute of a GroundAction is used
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


def stream_feasibility(key: str, table: Feasibility) -> float:
    """(N_success + 1) / (N_attempts + 1) for one stream-instance key."""
    return (table.successes(key) + 1) / (table.attempts(key) + 1)


def phi_of_streams(streams: Iterable[StreamInstance], table: Feasibility) -> float:
    """min over the instances of (N_success + 1) / (N_attempts + 1); 1.0 for no instances."""
    best = 1.0
    for inst in streams:
        v = (table.successes(inst.key) + 1) / (table.attempts(inst.key) + 1)
        if v < best:
            best = v
    return best


def phi(action: object, table: Feasibility) -> float:
    """φ(a|s) of a GroundAction (anything with ``.streams``); 1.0 for the root's ``None``."""
    if action is None:
        return 1.0
    return phi_of_streams(action.streams, table)  # type: ignore[attr-defined]
