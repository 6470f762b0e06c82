"""Algorithm 1 of the paper ("Lazy Bi-Level Search"): search -> refine -> feedback.

CONTRACT FILE: the dataclasses and the signature of ``lazy`` below are the
interface other parts (server, domains, CLI) build against.  The LAZY-core work
fills in the body; fields may be added, not removed or renamed.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Literal

from planner.events import EventCallback
from planner.problem import PDDLStreamProblem

LazyStatus = Literal["solved", "no_skeleton", "deadline", "cancelled", "max_skeletons"]


@dataclass(frozen=True)
class LazyConfig:
    search: Literal["bfs", "beam"] = "bfs"
    beam_width: int = 1
    priority: Literal["astar", "levints"] = "astar"
    heuristic: Literal["hadd", "hmax", "hff", "goalcount", "zero"] = "hadd"
    feedback: bool = True
    n_max: int = 10  # refinement passes per skeleton (Algorithm "Skeleton Refinement")
    max_skeletons: int | None = None
    policy: str | None = None  # LevinTS policy: None = uniform


@dataclass(frozen=True)
class BoundAction:
    """One step of a solution: the action name, its arguments as in the skeleton, and concrete values."""

    name: str
    args: tuple[str, ...]  # object names (initial objects by name, sampled ones as "#o<k>")
    values: dict[str, Any]  # parameter name ("?g") -> concrete Python value


@dataclass
class LazyStats:
    expansions: int = 0
    generated: int = 0
    skeletons: int = 0
    stream_evaluations: int = 0
    search_seconds: float = 0.0
    refine_seconds: float = 0.0
    total_seconds: float = 0.0


@dataclass
class LazyResult:
    status: LazyStatus
    plan: list[BoundAction] | None
    stats: LazyStats = field(default_factory=LazyStats)
    message: str = ""

    @property
    def solved(self) -> bool:
        return self.status == "solved"


def lazy(
    problem: PDDLStreamProblem,
    config: LazyConfig = LazyConfig(),
    *,
    time_limit: float = 60.0,
    seed: int = 0,
    cancel: threading.Event | None = None,
    on_event: EventCallback | None = None,
    feasibility: Any
    | None = None,  # a planner.feasibility.Feasibility to start from (Φ), else empty
) -> LazyResult:
    raise NotImplementedError("filled in by the LAZY core work")
