"""The bottleneck domain as a DomainPlugin: documents, samplers, generator (family "bottleneck").

In every generated problem the near bin is filled by clutter except for one gap exactly
1e-9 wider than the block, so a uniformly sampled placement fits with probability about
1e-9 / (bin width): the obvious two-action skeleton (pick, place near) essentially never
refines, while opening the far bin first (three actions) refines at once.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from lazytamp.domains.bottleneck.scene import (
    GRASP_RANGE,
    Scene,
    check_plan,
    clear_of_clutter,
    grasp_conf,
    validate_scene,
)
from lazytamp.domains.pickplace2d.plugin import solution_json
from lazytamp.domains.pickplace2d.scene import pose_free
from lazytamp.domains.registry import ProblemDocument
from lazytamp.planner.pddl import load_domain, load_streams
from lazytamp.planner.pddl.model import And, Atom, Domain, StreamFile
from lazytamp.planner.samplers import StreamMap, from_fn, from_gen_fn, from_test
from lazytamp.planner.structs import LazyResult, PDDLStreamProblem

HERE = Path(__file__).resolve().parent
FAMILIES = ("bottleneck",)
GAP_SLACK = 1e-9


@cache
def pddl() -> tuple[Domain, StreamFile]:
    domain = load_domain(HERE / "domain.pddl")
    return domain, load_streams(HERE / "stream.pddl", domain)


def stream_map(scene: Scene, rng: np.random.Generator) -> StreamMap:
    blocks = {b.name: b for b in scene.blocks}
    bins = {r.name: r for r in scene.bins}

    def sample_grasp(b: str) -> Iterator[tuple[float]]:
        h = blocks[b].height
        while True:
            yield (float(rng.uniform(GRASP_RANGE[0] * h, GRASP_RANGE[1] * h)),)

    def sample_place(b: str, r: str) -> Iterator[tuple[float] | None]:
        w = blocks[b].width
        reg = bins[r]
        lo, hi = reg.lo + w / 2, reg.hi - w / 2
        if lo > hi:
            return
        while True:
            x = float(rng.uniform(lo, hi))
            yield (x,) if clear_of_clutter(w, x, reg.clutter) else None

    def inverse_kinematics(b: str, p: float, g: float) -> tuple[tuple[float, float]] | None:
        q = grasp_conf(blocks[b].height, p, g)
        return (q,) if scene.x_min <= q[0] <= scene.x_max else None

    def test_cfree_pose(b: str, p: float, o: str, p2: float) -> bool:
        return pose_free(blocks[b].width, p, blocks[o].width, p2)

    return {
        "sample-grasp": from_gen_fn(sample_grasp),
        "sample-place": from_gen_fn(sample_place),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "test-cfree-pose": from_test(test_cfree_pose),
    }


class Bottleneck:
    name = "bottleneck"
    families = FAMILIES

    def check_document(self, doc: ProblemDocument) -> ProblemDocument:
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
        return doc

    def build(self, doc: ProblemDocument, seed: int = 0) -> PDDLStreamProblem:
        scene = validate_scene(doc.scene)
        domain, streams = pddl()
        init: set[Atom] = {Atom("handempty", ())}
        values: dict[str, Any] = {}
        for r in scene.bins:
            init.add(Atom("bin", (r.name,)))
            init.add(Atom("lid", (r.name,)) if r.lid else Atom("open", (r.name,)))
        for b in scene.blocks:
            p = f"p-{b.name}"
            values[p] = b.x
            init |= {
                Atom("block", (b.name,)),
                Atom("pose", (b.name, p)),
                Atom("atpose", (b.name, p)),
            }
        goal = And(tuple(Atom("stored", (f[1].lower(),)) for f in doc.goal))
        return PDDLStreamProblem(
            domain,
            streams,
            stream_map(scene, np.random.default_rng(seed)),
            frozenset(init),
            goal,
            values,
            doc.name,
        )

    def check(self, doc: ProblemDocument, result: LazyResult) -> list[str]:
        plan = [(a.name, a.values) for a in result.plan or []]
        return check_plan(validate_scene(doc.scene), doc.goal, plan)

    def solution_to_json(self, doc: ProblemDocument, result: LazyResult) -> dict[str, Any]:
        return solution_json(self.name, doc, result, self.check)

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        if family not in FAMILIES:
            raise ValueError(
                f"unknown family {family!r} for bottleneck; known: {', '.join(FAMILIES)}"
            )
        if split not in ("train", "test"):
            raise ValueError(f"split must be 'train' or 'test', got {split!r}")
        docs = []
        for i in range(count):
            rng = np.random.default_rng([seed, i, 0 if split == "train" else 1])
            n = 1 + i % 2
            blocks = []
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
            scene = {
                "shelf": (0.0, 1.5),
                "bins": [
                    {"name": "near", "lo": near[0], "hi": near[1], "clutter": clutter},
                    {"name": "far", "lo": 4.0, "hi": 5.0, "lid": True},
                ],
                "blocks": blocks,
            }
            docs.append(
                ProblemDocument(
                    domain=self.name,
                    name=f"bottleneck-{split}-{seed}-{i}",
                    family=family,
                    split=split,  # type: ignore[arg-type]
                    seed=seed,
                    scene=scene,
                    goal=[["stored", b["name"]] for b in blocks],
                )
            )
        return docs


PLUGIN = Bottleneck()
