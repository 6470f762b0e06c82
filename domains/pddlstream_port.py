"""What the ports of PDDLStream's examples (continuous_tamp, discrete_tamp) share.

Each port poses problems in the formalism of the paper's Section "Background: PDDL and
PDDLStream" on one of PDDLStream's own example domains: a scene document checked once
(``check``: the scene model, no extra initial facts, the goal facts), the plan's bound values
replayed on the example's world (``check_plan``) and seeded problem variations (``generate``).
``PDDLStreamPort`` implements those hooks once over the functions of a port's scene and world
modules (``PortFunctions``); ``goal_facts`` is the opening of both scenes' goal checks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from pydantic import BaseModel

from lazytamp.domains.registry import CheckedDocument, Fact, ProblemDocument
from lazytamp.domains.toy2d import PlanValues, Toy2DPlugin, validate_model

S = TypeVar("S", bound=BaseModel)  # a port's scene model
W = TypeVar("W")  # the example's world a scene describes


@dataclass(frozen=True)
class PortFunctions(Generic[S, W]):
    """The functions of a port's scene and world modules that its plugin hooks call:
    ``check_goal`` (a ``ValueError`` naming ``goal.I``), ``world_of`` (the example's world of
    a checked document), ``replay`` (a plan's first violation on that world, None: valid) and
    ``generate`` (the ``generate`` hook)."""

    check_goal: Callable[[S, list[Fact]], None]
    world_of: Callable[[CheckedDocument[S]], W]
    replay: Callable[[W, Sequence[tuple[str, Sequence[Any]]]], str | None]
    generate: Callable[[str, str, int, int], list[ProblemDocument]]


class PDDLStreamPort(Toy2DPlugin[S], Generic[S, W]):
    """The hooks every port implements alike; a port names its scene model and functions."""

    scene_model: type[S]
    functions: PortFunctions[S, W]

    def check(self, doc: ProblemDocument) -> CheckedDocument[S]:
        scene = validate_model(self.scene_model, doc.scene)
        if doc.init:
            raise ValueError(
                f"init.0: {self.name} takes no extra initial facts (the scene implies them all)"
            )
        self.functions.check_goal(scene, doc.goal)
        return CheckedDocument(doc, scene)

    def check_plan(self, checked: CheckedDocument[S], plan: PlanValues) -> list[str]:
        world = self.functions.world_of(checked)
        failure = self.functions.replay(world, [(name, list(v.values())) for name, v in plan])
        return [] if failure is None else [failure]

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        return self.functions.generate(family, split, count, seed)


def goal_facts(blocks: Iterable[str], goal: list[Fact]) -> Iterator[tuple[int, Fact, str, Fact]]:
    """Each goal fact as (index, fact, its predicate lower-cased, its arguments) once it names
    one of ``blocks`` first; a ``ValueError`` for an empty goal or a fact that does not (naming
    ``goal.I``)."""
    if not goal:
        raise ValueError("goal: at least one goal fact is needed")
    names = set(blocks)
    for i, fact in enumerate(goal):
        head, args = (fact[0].lower(), fact[1:]) if fact else ("", [])
        if not args or args[0] not in names:
            raise ValueError(f"goal.{i}: {fact} does not name a block of the scene first")
        yield i, fact, head, args
