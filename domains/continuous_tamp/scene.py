"""The continuous_tamp scene document and its problems: the one home of the domain's checks.

A scene is the line world of ``world.py`` as data: regions (intervals [lo, hi] of the line),
blocks (start x and width; a height only for drawing), robots (start configuration (x, z)),
the stove region (if any) and named goal poses.  A goal is a list of facts: ``["in", B, R1,
R2, ...]`` (block B ends within one of the regions listed), ``["atpose", B, POSE]`` (at a named
goal pose) and ``["cooked", B]``; the robots also end at their start configurations, as in the
example's problems.  ``PROBLEMS`` are the example's six problems (its README) as documents,
``problem`` one of them and ``generate`` seeded variations of their block positions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from lazytamp.domains.continuous_tamp.world import Q0, Q1, LineWorld
from lazytamp.domains.pddlstream_port import goal_facts
from lazytamp.domains.registry import CheckedDocument, ProblemDocument
from lazytamp.domains.toy2d import RegionModel, check_split, pddl_name, problem_rng
from lazytamp.planner.pddlstream import And, Or

DOMAIN = "continuous_tamp"


class BlockModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    x: float = Field(description="start x of the block's centre on the line")
    width: float = Field(2.0, gt=0)
    height: float = Field(2.0, gt=0, description="drawn height (the geometry is the line)")

    _check_name = field_validator("name")(pddl_name)


class RobotModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    x: float = Field(description="start configuration: x")
    z: float = Field(description="start configuration: height")

    _check_name = field_validator("name")(pddl_name)


class PoseModel(BaseModel):
    """A named goal pose of one block (x on the line)."""

    model_config = ConfigDict(extra="forbid")
    name: str
    block: str
    x: float

    _check_name = field_validator("name")(pddl_name)


class Scene(BaseModel):
    """A continuous_tamp scene; cross-field checks name the offending field."""

    model_config = ConfigDict(extra="forbid")
    regions: list[RegionModel] = Field(min_length=1)
    blocks: list[BlockModel] = Field(default_factory=list)
    robots: list[RobotModel] = Field(
        default_factory=lambda: [RobotModel(name="r0", x=Q0[0], z=Q0[1])], min_length=1
    )
    stove: str | None = Field(None, description="the region that cooks a block on it")
    poses: list[PoseModel] = Field(default_factory=list)

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        names: dict[str, str] = {}
        items: list[tuple[str, list[Any]]] = [
            ("regions", self.regions),
            ("blocks", self.blocks),
            ("robots", self.robots),
            ("poses", self.poses),
        ]
        for array, objs in items:
            for i, o in enumerate(objs):
                if o.name in names:
                    raise ValueError(f"{array}.{i}.name: {o.name!r} also names {names[o.name]}")
                names[o.name] = f"{array}.{i}"
        regions = {r.name for r in self.regions}
        if self.stove is not None and self.stove not in regions:
            raise ValueError(f"stove: {self.stove!r} is not a region")
        blocks = {b.name: b for b in self.blocks}
        for i, p in enumerate(self.poses):
            if p.block not in blocks:
                raise ValueError(f"poses.{i}.block: {p.block!r} is not a block")
        for i, b in enumerate(self.blocks):
            for o in self.blocks[:i]:
                if abs(b.x - o.x) <= (b.width + o.width) / 2:
                    raise ValueError(f"blocks.{i}.x: {b.name} at {b.x} overlaps {o.name}")
        return self

    def pose(self, name: str) -> PoseModel | None:
        return next((p for p in self.poses if p.name == name), None)


def check_goal(scene: Scene, goal: list[list[str]]) -> None:
    """Each goal fact against the scene; ``ValueError`` naming ``goal.I``."""
    regions = {r.name for r in scene.regions}
    for i, fact, head, args in goal_facts((b.name for b in scene.blocks), goal):
        if head == "in":
            if len(args) < 2 or any(r not in regions for r in args[1:]):
                raise ValueError(f"goal.{i}: expected ['in', BLOCK, REGION, ...], got {fact}")
        elif head == "atpose":
            pose = scene.pose(args[1]) if len(args) == 2 else None
            if pose is None or pose.block != args[0]:
                raise ValueError(f"goal.{i}: expected ['atpose', BLOCK, POSE of it], got {fact}")
        elif head == "cooked":
            if len(args) != 1 or scene.stove is None:
                raise ValueError(f"goal.{i}: expected ['cooked', BLOCK] and a stove, got {fact}")
        else:
            raise ValueError(f"goal.{i}: unknown goal predicate {fact[0]!r} (in, atpose, cooked)")


def world_of(checked: CheckedDocument[Scene]) -> LineWorld:
    """The line world of a checked document (its goal as a PDDLStream formula)."""
    scene = checked.scene
    parts: list[Any] = []
    for fact in checked.goal:
        head, b = fact[0].lower(), fact[1]
        if head == "in":
            ins = [("In", b, r) for r in fact[2:]]
            parts.append(ins[0] if len(ins) == 1 else Or(*ins))
        elif head == "atpose":
            pose = scene.pose(fact[2])
            assert pose is not None  # check_goal
            parts.append(("AtPose", b, (pose.x, 0.0)))
        else:
            parts.append(("Cooked", b))
    return LineWorld(
        regions={r.name: (r.lo, r.hi) for r in scene.regions},
        blocks={b.name: b.x for b in scene.blocks},
        goal=parts[0] if len(parts) == 1 else And(*parts),
        robots={r.name: (r.x, r.z) for r in scene.robots},
        stove=scene.stove,
        poses=tuple((p.block, (p.x, 0.0)) for p in scene.poses),
        widths={b.name: b.width for b in scene.blocks},
    )


# ---------------------------------------------------------------------------
# The example's six problems

GREY = {"name": "grey", "lo": -10.0, "hi": 10.0}
RED = {"name": "red", "lo": 5.0, "hi": 10.0}
R0 = {"name": "r0", "x": Q0[0], "z": Q0[1]}
R1 = {"name": "r1", "x": Q1[0], "z": Q1[1]}


def _blocks(**xs: float) -> list[dict[str, Any]]:
    return [{"name": b, "x": x} for b, x in xs.items()]


def _cook(rng: np.random.Generator) -> dict[str, Any]:
    return {
        "regions": [
            {"name": "grey", "lo": -10.0, "hi": -5.0},
            {"name": "table", "lo": -2.0, "hi": 2.0},
            {"name": "stove", "lo": 5.0, "hi": 10.0},
        ],
        "blocks": _blocks(a=float(rng.uniform(-9.0, -6.0)), b=float(rng.uniform(-1.0, 1.0))),
        "robots": [R0],
        "stove": "stove",
    }


# name -> (scene, goal); cook's block positions come from the seed
PROBLEMS: dict[str, tuple[dict[str, Any], list[list[str]]]] = {
    "tight": (
        {"regions": [GREY, RED], "blocks": _blocks(a=0.0, b=-3.0), "robots": [R0]},
        [["in", "a", "red"], ["in", "b", "red"]],
    ),
    "blocked": (
        {"regions": [GREY, RED], "blocks": _blocks(a=0.0, b=7.5, c=-9.0), "robots": [R0]},
        [["in", "a", "red"]],
    ),
    "blocked_cost": (
        {
            "regions": [GREY, {"name": "red", "lo": 2.0, "hi": 10.0}],
            "blocks": _blocks(a=0.0, b=5.0),
            "robots": [R0],
        },
        [["in", "a", "red"], ["in", "b", "red"]],
    ),
    "dual": (
        {
            "regions": [
                GREY,
                {"name": "red", "lo": -10.0, "hi": -8.5},
                {"name": "green", "lo": 5.0, "hi": 10.0},
            ],
            "blocks": _blocks(a=0.0, b=-3.0),
            "robots": [R0],
        },
        [["in", "a", "red", "green"], ["in", "b", "red", "green"]],
    ),
    "cook": ({}, [["cooked", "a"], ["in", "a", "table"]]),
    "mirror": (
        {
            "regions": [GREY, RED],
            "blocks": _blocks(a=-2.0),
            "robots": [R0, R1],
            "poses": [{"name": "goal-a", "block": "a", "x": 2.0}],
        },
        [["atpose", "a", "goal-a"]],
    ),
}
FAMILIES = tuple(PROBLEMS)
JITTER = 0.25  # how far ``generate`` moves a block from its place in the named problem


def problem(name: str, seed: int = 0) -> ProblemDocument:
    """The example's problem ``name`` (cook: its block positions drawn from ``seed``)."""
    if name not in PROBLEMS:
        raise ValueError(f"unknown family {name!r} for {DOMAIN}; known: {', '.join(FAMILIES)}")
    scene, goal = PROBLEMS[name]
    if name == "cook":
        scene = _cook(np.random.default_rng(1000 + seed))
    return ProblemDocument(
        domain=DOMAIN, name=f"{DOMAIN}-{name}", family=name, seed=seed, scene=scene, goal=goal
    )


def generate(family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
    """``count`` variations of the problem ``family``: each block moved up to ``JITTER`` from
    its place (cook: drawn anew), seeded by (seed, index, split); a draw whose blocks overlap
    is drawn again."""
    base = problem(family)
    checked_split = check_split(split)
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    docs = []
    for i in range(count):
        rng = problem_rng(seed, i, split)
        for _ in range(100):
            if family == "cook":
                scene = _cook(rng)
            else:
                scene = dict(base.scene)
                scene["blocks"] = [
                    {**b, "x": round(b["x"] + float(rng.uniform(-JITTER, JITTER)), 4)}
                    for b in scene["blocks"]
                ]
            try:
                Scene.model_validate(scene)
                break
            except ValueError:
                continue
        docs.append(
            base.model_copy(
                update={
                    "name": f"{DOMAIN}-{family}-{split}-{seed}-{i}",
                    "split": checked_split,
                    "seed": seed,
                    "scene": scene,
                }
            )
        )
    return docs
