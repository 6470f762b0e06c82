"""A PDDLStream problem instance: domain (P, A, Psi) with samplers, initial state I and goal G.

Paper, Section "Background: PDDL and PDDLStream".  This is the planner's whole
input (DESIGN.md, "The planner's contract"): the domain and stream declarations,
the stream map from stream names to samplers, the initial facts over named
initial objects, and the goal.  ``values`` maps each initial object name to its
Python value (a pose, a configuration, ...); purely symbolic objects map to
themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lazytamp.planner.pddl.model import Atom, Condition, Domain, StreamFile
from lazytamp.planner.samplers import StreamMap


@dataclass
class PDDLStreamProblem:
    domain: Domain
    streams: StreamFile
    stream_map: StreamMap
    init: frozenset[Atom]
    goal: Condition
    values: dict[str, Any] = field(default_factory=dict)
    name: str = "problem"

    def value(self, name: str) -> Any:
        return self.values.get(name, name)
