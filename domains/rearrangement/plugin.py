"""The rearrangement domain as a ``DomainPlugin`` (paper, Section "Experimental Results": a
7-DoF arm rearranging blocks and blockers over four tables).

``check`` validates a problem document once (``document.check_problem``) into a
``CheckedDocument`` holding the parsed ``RearrangementScene``; every other hook reads that.
``build`` turns it into the planner's input: the PDDLStream domain and streams of
``domain.pddl`` / ``stream.pddl``, a fresh ``World`` (own pybullet client) with the scene, the
samplers of ``streams.py`` seeded by the build seed, and the initial state: blocks, tables, each
block's initial pose ``p_<block>`` and the arm's initial conf ``q_init`` as named objects with
values, ``on`` / ``clear`` from the geometry.  The stream map's samplers are bound methods of
the problem's ``RearrangementStreams``, so the problem keeps its world alive for as long as it
lives; ``build_streams`` also hands the streams (their counters) to the caller.
``solution_to_json`` writes the plan document of ``plan_format.py`` (per action the block's
pose, the grasp and the joint trajectory segments), ``validate`` replays one in a fresh world
(``validator.py``), ``draw`` describes the scene for a 3-D view and ``encode`` gives the
policy's graph (paper, Section "Architecture and Training of the Skeleton Search Policy");
``bodies_of_stream``, ``ghosts_of_stream`` and ``moved_by_action`` say what a run's events
mean in the 3-D view, ``plan_motion`` and ``held_pose`` how a plan plays back there
(``view_events.py``).
For a problem editor: the scene's model, the one goal predicate ``on(block, block or table)``
(a blocker "at home" is on its ``home`` table), ``summarize`` (blocks, blockers, the goal in
words) and ``place`` (``placing.py``); ``reference`` the paper's solve rates on the families
(``paper_results.py``).
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pybullet_data

from lazytamp.domains.hooks import (
    RGB,
    Body,
    Drawing,
    FluentView,
    GoalMarker,
    GraphEncoding,
    GraphObject,
    Quat,
    Vec3,
    encode_graph,
)
from lazytamp.domains.rearrangement import generators, view_events
from lazytamp.domains.rearrangement.constants import PANDA_URDF
from lazytamp.domains.rearrangement.document import (
    Block,
    RearrangementScene,
    Table,
    check_problem,
    parse_fields,
    supports,
)
from lazytamp.domains.rearrangement.paper_results import PAPER
from lazytamp.domains.rearrangement.placing import place_block, place_block_at
from lazytamp.domains.rearrangement.plan_format import load_plan
from lazytamp.domains.rearrangement.scene import Pose, World
from lazytamp.domains.rearrangement.streams import (
    VALUE_HOOKS,
    Conf,
    Grasp,
    RearrangementStreams,
    Trajectory,
)
from lazytamp.domains.rearrangement.validator import validate
from lazytamp.domains.registry import (
    CheckedDocument,
    DomainPlugin,
    GoalParameter,
    GoalPredicate,
    ObjectSource,
    Placement,
    ProblemDocument,
    ProblemSummary,
    Verdict,
)
from lazytamp.domains.view import Ghost, Move, PlanMotion
from lazytamp.planner.pddl.model import And, Atom, Domain, StreamFile
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.structs import BoundAction, LazyResult, PDDLStreamProblem
from lazytamp.planner.values import ValueHook

HERE = Path(__file__).resolve().parent
INITIAL_CONF = "q_init"
Checked = CheckedDocument[RearrangementScene]
COLOURS: dict[str, RGB] = {
    "red": (0.85, 0.2, 0.2),
    "blue": (0.2, 0.35, 0.85),
    "green": (0.2, 0.7, 0.3),
    "purple": (0.55, 0.3, 0.7),
}
KIND_COLOURS: dict[str, RGB] = {"block": (0.9, 0.6, 0.2), "blocker": (0.45, 0.45, 0.45)}
# the motion planners: deferred in refinement (a pass plans an action's motion, and tests it
# against every object, only once the action's grasp, IK and per-object kin / pose tests have
# succeeded; ``lazytamp.planner.lazy.refine.refinement_steps``)
MOTION_STREAMS = frozenset({"plan-pick-motion", "plan-place-motion"})
# the policy's graph relates two blocks (or blockers) whose centres are at most this far apart
# in x, y: the open hand's footprint about a top grasp (fingers 0.08 m apart plus their pads,
# the hand 0.2 m long at any of the four yaws), so an object that can block a grasp is near
NEAR_RADIUS = 0.15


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


def initial_facts(scene: RearrangementScene) -> tuple[set[Atom], dict[str, Any]]:
    """The initial state implied by the scene (the arm's conf, tables, blocks at their poses,
    ``on`` / ``clear`` from the geometry), and the values of its named objects."""
    init: set[Atom] = {Atom("handempty", ()), Atom("conf", (INITIAL_CONF,))}
    init.add(Atom("atconf", (INITIAL_CONF,)))
    values: dict[str, Any] = {INITIAL_CONF: Conf(tuple(float(x) for x in scene.arm.conf))}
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
        support = sup[b.name]
        if support is not None:
            init.add(Atom("on", (b.name, support)))
        if b.name not in covered:
            init.add(Atom("clear", (b.name,)))
    return init, values


def _action_json(step: BoundAction, initial_poses: dict[str, Pose]) -> dict[str, Any]:
    """One action of the plan document: its arguments, pose, grasp and trajectory segments."""
    vals = dict(step.values)

    def value(param: str) -> Any:
        v = vals[param]
        if isinstance(v, str) and v in initial_poses:
            return initial_poses[v]
        return v

    pose = value("?p")
    grasp = value("?g")
    traj = value("?t")
    if not isinstance(traj, Trajectory) or not isinstance(grasp, Grasp):
        raise ValueError(f"action {step.name}: unbound trajectory or grasp in the solution")
    return {
        "name": step.name,
        "args": [str(value("?b")), str(value("?s"))],
        "pose": pose.to_list(),
        "grasp": grasp.pose.to_list(),
        "segments": traj.to_json(),
        "bindings": {k: _json_value(value(k)) for k in vals},
    }


def _yaw_quat(yaw: float) -> Quat:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _table_body(t: Table) -> Body:
    cx, cy = t.center_xy
    return Body(
        name=t.name,
        shape="box",
        position=(cx, cy, t.top_z - t.thickness / 2),
        size=(t.size[0], t.size[1], t.thickness),
        orientation=_yaw_quat(t.yaw_angle),
        color=COLOURS.get(t.name, (0.7, 0.7, 0.7)),
        label=t.name,
        kind="table",
    )


def _block_body(b: Block) -> Body:
    x, y, z, yaw = b.pose
    sx, sy, sz = b.dims
    color = COLOURS.get(b.color or "", KIND_COLOURS.get(b.kind, (0.6, 0.6, 0.6)))
    return Body(
        name=b.name,
        shape="box",
        position=(x, y, z),
        size=(sx, sy, sz),
        orientation=_yaw_quat(yaw),
        color=color,
        label=b.name,
        kind=b.kind,
    )


def _body_names(checked: Checked) -> set[str]:
    """The names of the scene's blocks and tables (bodies of ``draw``)."""
    return {b.name for b in checked.scene.blocks} | {t.name for t in checked.scene.tables}


ON = GoalPredicate(
    "on",
    (GoalParameter("block", ("block",)), GoalParameter("support", ("block", "table"))),
    "{0} on {1}",
)


def goal_words(scene: RearrangementScene, goal: list[list[str]]) -> str:
    """The goal in words: "b1 on red, b2 on b1, x1 at home (blue)" (a blocker back on its
    ``home`` table is "at home")."""
    words = []
    for fact in goal:
        block = scene.block(fact[1]) if len(fact) == 3 else None
        if block is not None and block.kind == "blocker" and block.home == fact[2]:
            words.append(f"{fact[1]} at home ({fact[2]})")
        else:
            words.append(ON.words(fact[1:]) if fact[:1] == ["on"] else " ".join(fact))
    return ", ".join(words)


class RearrangementPlugin(DomainPlugin[RearrangementScene]):
    name = "rearrangement"
    families: tuple[str, ...] = tuple(generators.FAMILIES)
    scene_model = RearrangementScene
    goal_predicates = (ON,)
    object_types = MappingProxyType(
        {"block": (ObjectSource("blocks"),), "table": (ObjectSource("tables"),)}
    )
    placement = Placement("blocks", ("table", "block"), field="table")
    reference = PAPER

    def check(self, doc: ProblemDocument) -> Checked:
        doc, scene = check_problem(doc)
        return CheckedDocument(doc, scene)

    def summarize(self, checked: Checked) -> ProblemSummary:
        kinds = [b.kind for b in checked.scene.blocks]
        objects = {"blocks": kinds.count("block"), "blockers": kinds.count("blocker")}
        return ProblemSummary(objects, goal_words(checked.scene, checked.goal))

    def place(self, scene: dict[str, Any], obj: str, support: str) -> dict[str, Any]:
        """``scene`` with block ``obj`` moved onto the table or block ``support``
        (``placing.place_block``)."""
        assert self.placement is not None
        placed = place_block(parse_fields(scene), obj, support, self.placement.field)
        # the scene as given, but for the block's new pose (a size left out stays left out)
        blocks = [
            {**raw, "pose": list(b.pose)} if b.name == obj else raw
            for raw, b in zip(scene["blocks"], placed.blocks, strict=True)
        ]
        return {**scene, "blocks": blocks}

    def place_at(
        self, scene: dict[str, Any], obj: str, x: float, y: float, yaw: float
    ) -> dict[str, Any]:
        """``scene`` with block ``obj`` at ``(x, y, yaw)`` on the table or block under it
        (``placing.place_block_at``)."""
        placed = place_block_at(parse_fields(scene), obj, x, y, yaw)
        blocks = [
            {**raw, "pose": list(b.pose)} if b.name == obj else raw
            for raw, b in zip(scene["blocks"], placed.blocks, strict=True)
        ]
        return {**scene, "blocks": blocks}

    def supports(self, scene: dict[str, Any]) -> dict[str, str | None]:
        """The table or block each block rests on (``document.supports``)."""
        return supports(parse_fields(scene))

    def build_streams(
        self, checked: Checked, seed: int = 0
    ) -> tuple[PDDLStreamProblem, RearrangementStreams]:
        """The planner's input and the samplers behind its stream map (with their counters)."""
        domain, stream_file = pddl()
        streams = RearrangementStreams(World(checked.scene), seed)
        init, values = initial_facts(checked.scene)
        for fact in checked.document.init:
            init.add(Atom(fact[0], tuple(fact[1:])))
        goal = And(tuple(Atom(f[0], tuple(f[1:])) for f in checked.goal))
        problem = PDDLStreamProblem(
            domain=domain,
            streams=stream_file,
            stream_map=streams.stream_map(),
            init=frozenset(init),
            goal=goal,
            values=values,
            name=checked.name,
            codec=self.value_codec(),
            deferred=MOTION_STREAMS,
        )
        return problem, streams

    def build(self, checked: Checked, seed: int = 0) -> PDDLStreamProblem:
        return self.build_streams(checked, seed)[0]

    def solution_to_json(self, checked: Checked, result: LazyResult) -> dict[str, Any]:
        initial_poses = {
            pose_name(b.name): Pose.from_xyz_yaw(*b.pose) for b in checked.scene.blocks
        }
        actions = [_action_json(step, initial_poses) for step in result.plan or []]
        stats = result.stats
        return {
            "domain": self.name,
            "problem": checked.name,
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

    def validate(self, checked: Checked, plan: Any) -> Verdict:
        """Replay a plan document in a fresh pybullet world (``validator.validate``)."""
        return validate(checked, load_plan(plan))

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        return generators.generate(family, split, count, seed)

    def iter_problems(
        self, family: str, split: str, count: int, seed: int
    ) -> Iterator[ProblemDocument]:
        return generators.iter_problems(family, split, count, seed)

    def value_hooks(self) -> tuple[ValueHook, ...]:
        """Poses, grasps, confs and trajectories as JSON (``streams.VALUE_HOOKS``)."""
        return VALUE_HOOKS

    def draw(self, checked: Checked) -> Drawing:
        """The Panda (its URDF at the origin, at the scene's start conf), the table tops and the
        blocks as boxes; a marker above each goal support's top face."""
        scene = checked.scene
        robot = Body(
            name="panda",
            shape="urdf",
            position=(0.0, 0.0, 0.0),
            path=self.drawing_models()[0],
            joints=tuple(scene.arm.conf),
            label="panda",
            kind="robot",
        )
        bodies = [robot, *(_table_body(t) for t in scene.tables)]
        bodies += [_block_body(b) for b in scene.blocks]
        goals = []
        for fact in checked.goal:
            _, top, below = fact
            table = scene.table(below)
            if table is not None:
                cx, cy = table.center_xy
                where = (cx, cy, table.top_z)
            else:
                lower = scene.block(below)
                assert lower is not None  # the document check names every goal object
                where = (lower.pose[0], lower.pose[1], lower.top)
            color = COLOURS.get(below, (1.0, 0.85, 0.0))
            goals.append(GoalMarker(top, below, where, " ".join(fact), color))
        return Drawing(tuple(bodies), tuple(goals), title=checked.name)

    def drawing_models(self) -> tuple[str, ...]:
        """The Panda's URDF (pybullet's data)."""
        return (os.path.join(pybullet_data.getDataPath(), PANDA_URDF),)

    def bodies_of_stream(
        self, checked: Checked, stream: str, inputs: Sequence[Any]
    ) -> tuple[str, ...]:
        """The blocks and tables among the inputs (a failed collision test: the block moved
        and the object it hits)."""
        names = _body_names(checked)
        return tuple(dict.fromkeys(v for v in inputs if isinstance(v, str) and v in names))

    def ghosts_of_stream(
        self, checked: Checked, stream: str, inputs: Sequence[Any], outputs: Sequence[Any]
    ) -> tuple[Ghost, ...]:
        """A sampled placement as its block at the pose, an IK solution as the arm at the grasp
        conf, a planned motion as the grasp target's path (``view_events.ghosts``)."""
        blocks = {b.name for b in checked.scene.blocks}
        return view_events.ghosts(blocks, stream, inputs, outputs)

    def moved_by_action(self, checked: Checked, action: str) -> Move | None:
        """pick / unstack lift their block; place / stack put it on their table or block."""
        return view_events.moved_by_action(_body_names(checked), action)

    def plan_motion(self, checked: Checked, plan: Any) -> PlanMotion:
        """The plan document's segments; fingers open, or closed on the held block."""
        return view_events.plan_motion({b.name: b.dims for b in checked.scene.blocks}, plan)

    def held_pose(
        self, checked: Checked, robot: str, joints: Sequence[float], grasp: Any
    ) -> tuple[Vec3, Quat]:
        """The grasp target's pose at ``joints`` (forward kinematics) times the grasp."""
        if not isinstance(grasp, Pose):
            raise TypeError(f"a rearrangement grasp is a Pose, got {type(grasp).__name__}")
        return view_events.KINEMATICS.held(joints, grasp)

    def encode(self, checked: Checked, state: Iterable[Atom] | None = None) -> GraphEncoding:
        """A node per table (the centre of its top, its extents) and per block (its initial
        centre while it has not moved, its extents, held flag); ``on`` facts relate them."""
        scene = checked.scene
        facts = initial_facts(scene)[0] if state is None else state
        view = FluentView.of(facts, {b.name: pose_name(b.name) for b in scene.blocks})
        objects = [
            GraphObject(
                t.name,
                "table",
                (*t.center_xy, t.top_z),
                (t.size[0], t.size[1], t.thickness),
            )
            for t in scene.tables
        ]
        objects += [
            GraphObject(
                b.name,
                "block",
                (b.pose[0], b.pose[1], b.pose[2]) if b.name in view.unmoved else None,
                b.dims,
                held=b.name in view.held,
            )
            for b in scene.blocks
        ]
        goal = {(f[1], f[2]) for f in checked.goal}
        return encode_graph(objects, view.above, goal, NEAR_RADIUS)


PLUGIN = RearrangementPlugin()
