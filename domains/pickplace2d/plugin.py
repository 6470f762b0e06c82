"""The 2-D pick-and-place domain as a DomainPlugin (domains/registry.py): documents -> problems.

Scene and geometry: domains/pickplace2d/scene.py; streams: stream.pddl + samplers.py;
generator: generator.py.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from lazytamp.domains.pickplace2d import generator
from lazytamp.domains.pickplace2d.samplers import stream_map
from lazytamp.domains.pickplace2d.scene import Scene, check_plan, region_of, validate_scene
from lazytamp.domains.registry import ProblemDocument
from lazytamp.planner.events import to_jsonable
from lazytamp.planner.pddl import load_domain, load_streams
from lazytamp.planner.pddl.model import And, Atom, Domain, StreamFile
from lazytamp.planner.structs import LazyResult, PDDLStreamProblem

HERE = Path(__file__).resolve().parent


@cache
def pddl() -> tuple[Domain, StreamFile]:
    domain = load_domain(HERE / "domain.pddl")
    return domain, load_streams(HERE / "stream.pddl", domain)


def pose_name(block: str) -> str:
    return f"p-{block}"


def solution_json(
    domain: str,
    doc: ProblemDocument,
    result: LazyResult,
    check: Callable[[ProblemDocument, LazyResult], list[str]],
) -> dict[str, Any]:
    """The solution document of the numpy domains: per action its name, arguments and bound
    values, plus the violations ``check`` finds when the plan is replayed."""
    plan = [
        {"action": a.name, "args": list(a.args), "values": to_jsonable(a.values)}
        for a in result.plan or []
    ]
    out: dict[str, Any] = {"domain": domain, "problem": doc.name, "plan": plan}
    if result.plan is not None:
        out["violations"] = check(doc, result)
    return out


class PickPlace2D:
    name = "pickplace2d"
    families = generator.FAMILIES

    def scene(self, doc: ProblemDocument) -> Scene:
        return validate_scene(doc.scene)

    def check_document(self, doc: ProblemDocument) -> ProblemDocument:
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
        return doc

    def build(self, doc: ProblemDocument, seed: int = 0) -> PDDLStreamProblem:
        scene = validate_scene(doc.scene)
        domain, streams = pddl()
        init: set[Atom] = {Atom("handempty", ()), Atom("conf", ("q0",)), Atom("atconf", ("q0",))}
        values: dict[str, Any] = {"q0": (scene.gripper.x, scene.gripper.z)}
        for r in scene.regions:
            init.add(Atom("region", (r.name,)))
        for b in scene.blocks:
            p = pose_name(b.name)
            values[p] = b.x
            r = region_of(scene, b.name, b.x)
            init |= {
                Atom("block", (b.name,)),
                Atom("pose", (b.name, p)),
                Atom("atpose", (b.name, p)),
                Atom("on", (b.name, r)),
            }
        goal = And(tuple(Atom("on", (f[1].lower(), f[2].lower())) for f in doc.goal))
        return PDDLStreamProblem(
            domain,
            streams,
            stream_map(scene, np.random.default_rng(seed)),
            frozenset(init),
            goal,
            values,
            doc.name,
        )

    def plan_values(self, result: LazyResult) -> list[tuple[str, dict[str, Any]]]:
        return [(a.name, a.values) for a in result.plan or []]

    def check(self, doc: ProblemDocument, result: LazyResult) -> list[str]:
        """Replay the plan's bound values through the scene geometry; the violations found."""
        return check_plan(validate_scene(doc.scene), doc.goal, self.plan_values(result))

    def solution_to_json(self, doc: ProblemDocument, result: LazyResult) -> dict[str, Any]:
        return solution_json(self.name, doc, result, self.check)

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        return generator.generate(family, split, count, seed)


PLUGIN = PickPlace2D()
