"""The bottleneck domain as a ``DomainPlugin``: documents, samplers, generator (family
"bottleneck"), over the shared line geometry of ``domains/toy2d.py``.

In every generated problem the near bin is filled by clutter except for one gap exactly
1e-9 wider than the block, so a uniformly sampled placement fits with probability about
1e-9 / (bin width): the obvious two-action skeleton (pick, place near) essentially never
refines, while opening the far bin first (three actions) refines at once.  The domain offers
no graph encoding (its goal, ``stored``, relates a block to no object).
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from lazytamp.domains.bottleneck.scene import Scene, check_plan, clear_of_clutter, validate_scene
from lazytamp.domains.hooks import Drawing
from lazytamp.domains.registry import (
    CheckedDocument,
    GoalParameter,
    GoalPredicate,
    ObjectSource,
    ProblemDocument,
)
from lazytamp.domains.toy2d import (
    PlanValues,
    Toy2DPlugin,
    check_split,
    draw_block,
    draw_box,
    draw_interval,
    goal_marker,
    grasp_conf,
    grasp_sampler,
    place_sampler,
    pose_name,
    pose_test,
    problem_rng,
)
from lazytamp.planner.pddl.model import And, Atom
from lazytamp.planner.samplers import StreamMap, from_fn, from_gen_fn, from_test
from lazytamp.planner.structs import PDDLStreamProblem

HERE = Path(__file__).resolve().parent
FAMILIES = ("bottleneck",)
GAP_SLACK = 1e-9
CLUTTER_HEIGHT = 0.3  # drawn height of a bin's clutter
CLUTTER_COLOUR = (0.45, 0.45, 0.45)
LID_THICKNESS = 0.02
LID_COLOUR = (0.55, 0.4, 0.25)
Checked = CheckedDocument[Scene]


def stream_map(scene: Scene, rng: np.random.Generator) -> StreamMap:
    blocks = {b.name: b for b in scene.blocks}
    bins = {r.name: r for r in scene.bins}

    def inverse_kinematics(b: str, p: float, g: float) -> tuple[tuple[float, float]] | None:
        q = grasp_conf(blocks[b].height, p, g)
        return (q,) if scene.x_min <= q[0] <= scene.x_max else None

    def free(width: float, x: float, r: str) -> bool:
        return clear_of_clutter(width, x, bins[r].clutter)

    return {
        "sample-grasp": from_gen_fn(grasp_sampler(blocks, rng)),
        "sample-place": from_gen_fn(
            place_sampler(blocks, {r.name: (r.lo, r.hi) for r in scene.bins}, rng, free)
        ),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "test-cfree-pose": from_test(pose_test(blocks)),
    }


def _scene(rng: np.random.Generator, n: int) -> dict[str, Any]:
    """A shelf of n blocks, a near bin cluttered but for one gap, a far bin closed by a lid."""
    blocks: list[dict[str, Any]] = []
    for k in range(n):
        w = round(float(rng.uniform(0.1, 0.2)), 4)
        blocks.append(
            {
                "name": f"b{k + 1}",
                "x": 0.5 + 0.5 * k,
                "width": w,
                "height": round(float(rng.uniform(0.1, 0.3)), 4),
            }
        )
    wmax = max(b["width"] for b in blocks)
    gap = wmax + GAP_SLACK
    near = (2.0, 3.0)
    g0 = float(rng.uniform(near[0], near[1] - gap))
    clutter = [c for c in ((near[0], g0), (g0 + gap, near[1])) if c[1] - c[0] > 1e-12]
    return {
        "shelf": (0.0, 1.5),
        "bins": [
            {"name": "near", "lo": near[0], "hi": near[1], "clutter": clutter},
            {"name": "far", "lo": 4.0, "hi": 5.0, "lid": True},
        ],
        "blocks": blocks,
    }


class Bottleneck(Toy2DPlugin[Scene]):
    name = "bottleneck"
    families = FAMILIES
    folder = HERE
    scene_model = Scene
    goal_predicates = (
        GoalPredicate("stored", (GoalParameter("block", ("block",)),), "{0} stored"),
    )
    object_types = MappingProxyType({"block": (ObjectSource("blocks"),)})

    def check(self, doc: ProblemDocument) -> Checked:
        scene = validate_scene(doc.scene)
        if doc.init:
            raise ValueError("init.0: bottleneck takes no extra initial facts")
        if not doc.goal:
            raise ValueError("goal: at least one goal fact is needed")
        blocks = {b.name for b in scene.blocks}
        for i, fact in enumerate(doc.goal):
            if len(fact) != 2 or fact[0].lower() != "stored":
                raise ValueError(f"goal.{i}: expected ['stored', BLOCK], got {fact}")
            if fact[1].lower() not in blocks:
                raise ValueError(f"goal.{i}: unknown block {fact[1]!r}")
        return CheckedDocument(doc, scene)

    def build(self, checked: Checked, seed: int = 0) -> PDDLStreamProblem:
        scene = checked.scene
        domain, streams = self.pddl()
        init: set[Atom] = {Atom("handempty", ())}
        values: dict[str, Any] = {}
        for r in scene.bins:
            init.add(Atom("bin", (r.name,)))
            init.add(Atom("lid", (r.name,)) if r.lid else Atom("open", (r.name,)))
        for b in scene.blocks:
            p = pose_name(b.name)
            values[p] = b.x
            init |= {
                Atom("block", (b.name,)),
                Atom("pose", (b.name, p)),
                Atom("atpose", (b.name, p)),
            }
        goal = And(tuple(Atom("stored", (f[1].lower(),)) for f in checked.goal))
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
        if family not in FAMILIES:
            raise ValueError(
                f"unknown family {family!r} for bottleneck; known: {', '.join(FAMILIES)}"
            )
        checked_split = check_split(split)
        docs = []
        for i in range(count):
            scene = _scene(problem_rng(seed, i, split), 1 + i % 2)
            docs.append(
                ProblemDocument(
                    domain=self.name,
                    name=f"bottleneck-{split}-{seed}-{i}",
                    family=family,
                    split=checked_split,
                    seed=seed,
                    scene=scene,
                    goal=[["stored", b["name"]] for b in scene["blocks"]],
                )
            )
        return docs

    def draw(self, checked: Checked) -> Drawing:
        """The shelf and the bins flat on the floor, clutter as grey boxes, a lid as a slab over
        its bin, the blocks as boxes; a goal marker over every bin for each stored block."""
        scene = checked.scene
        bodies = [draw_interval("shelf", *scene.shelf, "shelf")]
        for r in scene.bins:
            bodies.append(draw_interval(r.name, r.lo, r.hi, "bin"))
            for k, (lo, hi) in enumerate(r.clutter):
                x, w = (lo + hi) / 2, hi - lo
                name = f"{r.name}-clutter-{k}"
                bodies.append(draw_box(name, x, 0.0, w, CLUTTER_HEIGHT, CLUTTER_COLOUR, "obstacle"))
            if r.lid:
                x, w = (r.lo + r.hi) / 2, r.hi - r.lo
                bottom = CLUTTER_HEIGHT
                bodies.append(
                    draw_box(f"{r.name}-lid", x, bottom, w, LID_THICKNESS, LID_COLOUR, "lid")
                )
        bodies += [draw_block(b) for b in scene.blocks]
        goals = [goal_marker(f, r.name, r.lo, r.hi) for f in checked.goal for r in scene.bins]
        return Drawing(tuple(bodies), tuple(goals), title=checked.name)


PLUGIN = Bottleneck()
