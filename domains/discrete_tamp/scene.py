"""The discrete_tamp scene document and its problems: the one home of the domain's checks.

A scene is the grid of ``world.py`` as data: blocks at start cells and named cells (poses the
initial state names besides the blocks'; a goal pose is one of them).  A goal is a list of
facts, ``["holding", B]`` or ``["atpose", B, CELL]``.  ``PROBLEMS`` are the problems posed on the
example (``pick``, ``move-one``, and ``place-beside``: a place while another block is down, which
the domain's ``Unsafe`` axiom over the negated ``CFree`` decides), ``problem`` one of them and
``generate`` seeded variations (the goal cell drawn from a few free cells, the held block from
the blocks).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from lazytamp.domains.discrete_tamp.world import GridWorld
from lazytamp.domains.pddlstream_port import goal_facts
from lazytamp.domains.registry import CheckedDocument, ProblemDocument
from lazytamp.domains.toy2d import check_split, pddl_name, problem_rng
from lazytamp.planner.pddlstream import And

DOMAIN = "discrete_tamp"


class CellModel(BaseModel):
    """A block at its start cell, or a named cell."""

    model_config = ConfigDict(extra="forbid")
    name: str
    x: int = Field(ge=0, description="the cell (x, 0) of the row")

    _check_name = field_validator("name")(pddl_name)


class Scene(BaseModel):
    """A discrete_tamp scene; cross-field checks name the offending field."""

    model_config = ConfigDict(extra="forbid")
    blocks: list[CellModel] = Field(min_length=1)
    cells: list[CellModel] = Field(default_factory=list, description="named cells (poses)")

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        names: dict[str, str] = {}
        for array, objs in (("blocks", self.blocks), ("cells", self.cells)):
            for i, o in enumerate(objs):
                if o.name in names:
                    raise ValueError(f"{array}.{i}.name: {o.name!r} also names {names[o.name]}")
                names[o.name] = f"{array}.{i}"
        for i, b in enumerate(self.blocks):
            other = next((o for o in self.blocks[:i] if o.x == b.x), None)
            if other is not None:
                raise ValueError(f"blocks.{i}.x: {b.name} shares cell {b.x} with {other.name}")
        return self

    def cell(self, name: str) -> CellModel | None:
        return next((c for c in self.cells if c.name == name), None)


def check_goal(scene: Scene, goal: list[list[str]]) -> None:
    """Each goal fact against the scene; ``ValueError`` naming ``goal.I``."""
    for i, fact, head, _ in goal_facts((b.name for b in scene.blocks), goal):
        if head == "holding":
            if len(fact) != 2:
                raise ValueError(f"goal.{i}: expected ['holding', BLOCK], got {fact}")
        elif head == "atpose":
            if len(fact) != 3 or scene.cell(fact[2]) is None:
                raise ValueError(f"goal.{i}: expected ['atpose', BLOCK, CELL], got {fact}")
        else:
            raise ValueError(f"goal.{i}: unknown goal predicate {fact[0]!r} (holding, atpose)")


def world_of(checked: CheckedDocument[Scene]) -> GridWorld:
    """The grid of a checked document (its goal as a PDDLStream formula)."""
    scene = checked.scene
    parts: list[tuple[Any, ...]] = []
    for fact in checked.goal:
        if fact[0].lower() == "holding":
            parts.append(("Holding", fact[1]))
        else:
            cell = scene.cell(fact[2])
            assert cell is not None  # check_goal
            parts.append(("AtPose", fact[1], (cell.x, 0)))
    return GridWorld(
        blocks={b.name: b.x for b in scene.blocks},
        goal=parts[0] if len(parts) == 1 else And(*parts),
        extra=tuple(c.x for c in scene.cells),
    )


# name -> (scene, goal)
PROBLEMS: dict[str, tuple[dict[str, Any], list[list[str]]]] = {
    "pick": (
        {"blocks": [{"name": "b0", "x": 0}, {"name": "b1", "x": 1}]},
        [["holding", "b0"]],
    ),
    "move-one": (
        {"blocks": [{"name": "b0", "x": 0}], "cells": [{"name": "c3", "x": 3}]},
        [["atpose", "b0", "c3"]],
    ),
    # placed while b1 is down: the place's (not (Unsafe ?p)) needs test-cfree against b1's pose
    "place-beside": (
        {
            "blocks": [{"name": "b0", "x": 0}, {"name": "b1", "x": 1}],
            "cells": [{"name": "c3", "x": 3}],
        },
        [["atpose", "b0", "c3"]],
    ),
}
FAMILIES = tuple(PROBLEMS)


def problem(name: str) -> ProblemDocument:
    """The problem ``name`` as posed on the example."""
    if name not in PROBLEMS:
        raise ValueError(f"unknown family {name!r} for {DOMAIN}; known: {', '.join(FAMILIES)}")
    scene, goal = PROBLEMS[name]
    return ProblemDocument(
        domain=DOMAIN, name=f"{DOMAIN}-{name}", family=name, seed=None, scene=scene, goal=goal
    )


def generate(family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
    """``count`` variations of the problem ``family``, seeded by (seed, index, split): the goal
    cell moved to one of the 4 cells after the blocks (``atpose`` goals), or the held block
    drawn from the blocks (``holding``)."""
    base = problem(family)
    checked_split = check_split(split)
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    docs = []
    for i in range(count):
        rng = problem_rng(seed, i, split)
        scene = dict(base.scene)
        blocks = scene["blocks"]
        if family == "pick":
            goal = [["holding", str(blocks[int(rng.integers(len(blocks)))]["name"])]]
        else:
            x = len(blocks) + int(rng.integers(0, 4))
            scene["cells"] = [{"name": f"c{x}", "x": x}]
            goal = [["atpose", "b0", f"c{x}"]]
        docs.append(
            base.model_copy(
                update={
                    "name": f"{DOMAIN}-{family}-{split}-{seed}-{i}",
                    "split": checked_split,
                    "seed": seed,
                    "scene": scene,
                    "goal": goal,
                }
            )
        )
    return docs
