"""The 2-D pick-and-place domain as a ``DomainPlugin``: documents -> problems, and its hooks.

Scene and geometry: ``scene.py`` (over the shared line geometry of ``domains/toy2d.py``);
streams: ``stream.pddl`` + ``samplers.py``; generator: ``generator.py``.  The graph encoding
(paper, Section "Architecture and Training of the Skeleton Search Policy") has a node per block
and per region (the regions are this domain's tables) and the ``on`` facts as its relations.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from lazytamp.domains.hooks import (
    Drawing,
    FluentView,
    GraphEncoding,
    GraphObject,
    encode_graph,
)
from lazytamp.domains.pickplace2d import generator
from lazytamp.domains.pickplace2d.samplers import stream_map
from lazytamp.domains.pickplace2d.scene import Scene, check_plan, region_of, validate_scene
from lazytamp.domains.registry import (
    CheckedDocument,
    GoalParameter,
    GoalPredicate,
    ObjectSource,
    ProblemDocument,
)
from lazytamp.domains.toy2d import (
    DEPTH,
    BlockModel,
    PlanValues,
    RegionModel,
    Toy2DPlugin,
    contained,
    draw_block,
    draw_box,
    draw_interval,
    goal_marker,
    pose_name,
)
from lazytamp.planner.pddl.model import And, Atom
from lazytamp.planner.structs import PDDLStreamProblem

HERE = Path(__file__).resolve().parent
Checked = CheckedDocument[Scene]
FINGER_LENGTH = 0.3  # drawn length of a gripper finger above its tip
GRIPPER_COLOUR = (0.3, 0.3, 0.3)


class PickPlace2D(Toy2DPlugin[Scene]):
    name = "pickplace2d"
    families = generator.FAMILIES
    folder = HERE
    scene_model = Scene
    goal_predicates = (
        GoalPredicate(
            "on",
            (GoalParameter("block", ("block",)), GoalParameter("region", ("region",))),
            "{0} on {1}",
        ),
    )
    object_types = MappingProxyType(
        {"block": (ObjectSource("blocks"),), "region": (ObjectSource("regions"),)}
    )

    def check(self, doc: ProblemDocument) -> Checked:
        scene = validate_scene(doc.scene)
        blocks = {b.name for b in scene.blocks}
        regions = {r.name for r in scene.regions}
        if doc.init:
            raise ValueError(
                "init.0: pickplace2d takes no extra initial facts (the scene implies them all)"
            )
        if not doc.goal:
            raise ValueError("goal: at least one goal fact is needed")
        for i, fact in enumerate(doc.goal):
            if len(fact) != 3 or fact[0].lower() != "on":
                raise ValueError(f"goal.{i}: expected ['on', BLOCK, REGION], got {fact}")
            if fact[1].lower() not in blocks:
                raise ValueError(f"goal.{i}: unknown block {fact[1]!r}")
            if fact[2].lower() not in regions:
                raise ValueError(f"goal.{i}: unknown region {fact[2]!r}")
        return CheckedDocument(doc, scene)

    def supports(self, scene: dict[str, Any]) -> dict[str, str | None]:
        """The region each block stands in (None: in none); ``{}`` for a scene without lists of
        regions and blocks."""
        raw_regions, raw_blocks = scene.get("regions"), scene.get("blocks")
        if not isinstance(raw_regions, list) or not isinstance(raw_blocks, list):
            return {}
        regions = [RegionModel.model_validate(r) for r in raw_regions]
        blocks = [BlockModel.model_validate(b) for b in raw_blocks]
        return {
            b.name: next((r.name for r in regions if contained(b.width, b.x, r.lo, r.hi)), None)
            for b in blocks
        }

    def place_at(
        self, scene: dict[str, Any], obj: str, x: float, y: float, yaw: float
    ) -> dict[str, Any]:
        """``scene`` with block ``obj`` centred at ``x`` on the line (blocks stand on the floor
        and do not turn: ``y`` and ``yaw`` are dropped); the scene check names the field when
        it lies in no region or overlaps another block."""
        blocks = scene.get("blocks", [])
        index = next(
            (i for i, b in enumerate(blocks) if isinstance(b, dict) and b.get("name") == obj), None
        )
        if index is None:
            raise ValueError(f"object: no block named {obj!r} in the scene")
        if not math.isfinite(x):
            raise ValueError(f"scene.blocks.{index}.x: {obj!r} cannot stand at x={x}")
        moved = [{**b, "x": float(x)} if i == index else b for i, b in enumerate(blocks)]
        placed = {**scene, "blocks": moved}
        validate_scene(placed)
        return placed

    def initial_facts(self, scene: Scene) -> tuple[set[Atom], dict[str, Any]]:
        """The initial state implied by the scene, and the values of its named objects."""
        init: set[Atom] = {Atom("handempty", ()), Atom("conf", ("q0",)), Atom("atconf", ("q0",))}
        values: dict[str, Any] = {"q0": (scene.gripper.x, scene.gripper.z)}
        for r in scene.regions:
            init.add(Atom("region", (r.name,)))
        for b in scene.blocks:
            p = pose_name(b.name)
            values[p] = b.x
            region = region_of(scene, b.name, b.x)
            assert region is not None  # the scene check puts every block in a region
            init |= {
                Atom("block", (b.name,)),
                Atom("pose", (b.name, p)),
                Atom("atpose", (b.name, p)),
                Atom("on", (b.name, region)),
            }
        return init, values

    def build(self, checked: Checked, seed: int = 0) -> PDDLStreamProblem:
        scene = checked.scene
        domain, streams = self.pddl()
        init, values = self.initial_facts(scene)
        goal = And(tuple(Atom("on", (f[1].lower(), f[2].lower())) for f in checked.goal))
        return PDDLStreamProblem(
            domain,
            streams,
            stream_map(scene, np.random.default_rng(seed)),
            frozenset(init),
            goal,
            values,
            checked.name,
        )

    def check_plan(self, checked: Checked, plan: PlanValues) -> list[str]:
        return check_plan(checked.scene, checked.goal, plan)

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        return generator.generate(family, split, count, seed)

    def draw(self, checked: Checked) -> Drawing:
        """Regions as flat boxes on the floor, blocks as boxes, the gripper's two fingers."""
        scene = checked.scene
        bodies = [draw_interval(r.name, r.lo, r.hi, "region") for r in scene.regions]
        bodies += [draw_block(b) for b in scene.blocks]
        g = scene.gripper
        for side, sign in (("left", -1), ("right", 1)):
            x = g.x + sign * (g.opening + g.finger) / 2
            bodies.append(
                draw_box(
                    f"gripper-{side}", x, g.z, g.finger, FINGER_LENGTH, GRIPPER_COLOUR, "robot"
                )
            )
        goals = []
        for f in checked.goal:
            r = scene.region(f[2].lower())
            goals.append(goal_marker(f, r.name, r.lo, r.hi))
        return Drawing(tuple(bodies), tuple(goals), title=checked.name)

    def encode(self, checked: Checked, state: Iterable[Atom] | None = None) -> GraphEncoding:
        """Regions (as tables) and blocks; ``on(b, r)`` relates b to region r."""
        scene = checked.scene
        facts = self.initial_facts(scene)[0] if state is None else state
        view = FluentView.of(facts, {b.name: pose_name(b.name) for b in scene.blocks})
        objects = [
            GraphObject(r.name, "table", ((r.lo + r.hi) / 2, 0.0, 0.0), (r.hi - r.lo, DEPTH, 0.0))
            for r in scene.regions
        ]
        objects += [
            GraphObject(
                b.name,
                "block",
                (b.x, 0.0, b.height / 2) if b.name in view.unmoved else None,
                (b.width, DEPTH, b.height),
                held=b.name in view.held,
            )
            for b in scene.blocks
        ]
        goal = {(f[1].lower(), f[2].lower()) for f in checked.goal}
        return encode_graph(objects, view.above, goal)


PLUGIN = PickPlace2D()
