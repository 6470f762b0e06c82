"""The rearrangement domain as a ``DomainPlugin`` (issue 4; paper Sec. VI).

``build`` turns a problem document into the planner's input: the PDDLStream domain and streams of
``domain.pddl`` / ``stream.pddl``, a fresh ``World`` (own pybullet client) with the scene, the
samplers of ``streams.py`` seeded by the build seed, and the initial state: blocks, tables, each
block's initial pose ``p_<block>`` and the arm's initial conf ``q_init`` as named objects with
values, ``on`` / ``clear`` from the geometry.  ``solution_to_json`` writes the plan document of
``plan_format.py`` (per action the block's pose, the grasp and the joint trajectory segments).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np
from lazytamp.domains.rearrangement import generators
from lazytamp.domains.rearrangement.document import check_problem, supports
from lazytamp.domains.rearrangement.scene import Pose, World
from lazytamp.domains.rearrangement.streams import Conf, Grasp, RearrangementStreams, Trajectory
from lazytamp.domains.registry import ProblemDocument
from lazytamp.planner.pddl.model import And, Atom, Domain, StreamFile
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.structs import LazyResult, PDDLStreamProblem

HERE = Path(__file__).resolve().parent
INITIAL_CONF = "q_init"


@functools.cache
def pddl() -> tuple[Domain, StreamFile]:
    """The parsed domain.pddl and stream.pddl (parsed once per process)."""
    dpath, spath = HERE / "domain.pddl", HERE / "stream.pddl"
    domain = parse_domain(dpath.read_text(), str(dpath))
    streams = parse_streams(spath.read_text(), str(spath), domain)
    return domain, streams


def pose_name(block: str) -> str:
    return f"p_{block}"


def _json_value(v: Any) -> Any:
    if isinstance(v, Pose):
        return v.to_list()
    if isinstance(v, (Conf, Grasp)):
        return v.to_json()
    if isinstance(v, Trajectory):
        return {"segments": len(v.segments)}
    if isinstance(v, np.ndarray):
        return [float(x) for x in v]
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return repr(v)


class RearrangementPlugin:
    name = "rearrangement"
    families: tuple[str, ...] = tuple(generators.FAMILIES)

    def check_document(self, doc: ProblemDocument) -> ProblemDocument:
        checked, _ = check_problem(doc)
        return checked

    def build(self, doc: ProblemDocument, seed: int = 0) -> PDDLStreamProblem:
        doc, scene = check_problem(doc)
        domain, stream_file = pddl()
        world = World(scene)
        streams = RearrangementStreams(world, seed)
        init: set[Atom] = {Atom("handempty", ()), Atom("conf", (INITIAL_CONF,))}
        init.add(Atom("atconf", (INITIAL_CONF,)))
        values: dict[str, Any] = {INITIAL_CONF: Conf(tuple(float(x) for x in world.initial_conf))}
        for t in scene.tables:
            init.add(Atom("table", (t.name,)))
            values[t.name] = t.name
        sup = supports(scene)
        covered = {s for s in sup.values() if s is not None}
        for b in scene.blocks:
            p = pose_name(b.name)
            values[b.name] = b.name
            values[p] = Pose.from_xyz_yaw(*b.pose)
            init |= {
                Atom("block", (b.name,)),
                Atom("pose", (b.name, p)),
                Atom("atpose", (b.name, p)),
            }
            if sup[b.name] is not None:
                init.add(Atom("on", (b.name, sup[b.name])))
            if b.name not in covered:
                init.add(Atom("clear", (b.name,)))
        for fact in doc.init:
            init.add(Atom(fact[0], tuple(fact[1:])))
        goal = And(tuple(Atom(f[0], tuple(f[1:])) for f in doc.goal))
        problem = PDDLStreamProblem(
            domain=domain,
            streams=stream_file,
            stream_map=streams.stream_map(),
            init=frozenset(init),
            goal=goal,
            values=values,
            name=doc.name,
        )
        problem.rearrangement = streams  # type: ignore[attr-defined]  # keeps the world alive
        return problem

    def solution_to_json(self, doc: ProblemDocument, result: LazyResult) -> dict[str, Any]:
        _, scene = check_problem(doc)
        initial_poses = {pose_name(b.name): Pose.from_xyz_yaw(*b.pose) for b in scene.blocks}
        actions = []
        for step in result.plan or []:
            vals = dict(step.values)

            def value(param: str, vals: dict[str, Any] = vals) -> Any:
                v = vals[param]
                if isinstance(v, str) and v in initial_poses:
                    return initial_poses[v]
                return v

            pose = value("?p")
            grasp = value("?g")
            traj = value("?t")
            if not isinstance(traj, Trajectory) or not isinstance(grasp, Grasp):
                raise ValueError(f"action {step.name}: unbound trajectory or grasp in the solution")
            actions.append(
                {
                    "name": step.name,
                    "args": [str(value("?b")), str(value("?s"))],
                    "pose": pose.to_list(),
                    "grasp": grasp.pose.to_list(),
                    "segments": traj.to_json(),
                    "bindings": {k: _json_value(value(k)) for k in vals},
                }
            )
        stats = result.stats
        return {
            "domain": "rearrangement",
            "problem": doc.name,
            "actions": actions,
            "stats": {
                "status": result.status,
                "expansions": stats.expansions,
                "generated": stats.generated,
                "skeletons": stats.skeletons,
                "stream_evaluations": stats.stream_evaluations,
                "total_seconds": round(stats.total_seconds, 4)
                if math.isfinite(stats.total_seconds)
                else None,
            },
        }

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        return generators.generate(family, split, count, seed)


PLUGIN = RearrangementPlugin()
