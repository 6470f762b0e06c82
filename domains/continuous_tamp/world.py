"""The line world of PDDLStream's continuous_tamp example: samplers and the geometric replay.

The example's README facts: blocks stand on a line (a pose is the point (x, 0) of a block's
centre), regions are intervals [lo, hi] of the line, a robot's configuration is a point (x, z),
there is one grasp (the gripper 2.5 above the block's centre: the offset (0, -2.5)), inverse
kinematics puts the robot at (x, 5) above a block at x, a motion is the straight segment between
two configurations and costs 10 plus its L1 length, and two blocks collide when their intervals
overlap.  ``stream_map`` gives the streams of the domain's stream file (``s-region``,
``s-grasp``, ``s-ik``, ``s-motion``, ``t-cfree``, ``t-region``, the ``Dist`` function) and
``pddl_problem`` a problem of PDDLStream's tuple form (``lazytamp.planner.pddlstream``,
known-value binding as for every PDDLStream problem); ``replay`` checks a plan on the geometry
independently of the planner.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lazytamp.planner.pddlstream import And, PDDLProblem, from_fn, from_gen_fn, from_test

Interval = tuple[float, float]
Point = tuple[float, float]
GRASP: Point = (0.0, -2.5)  # the one grasp: gripper to block offset
CARRY = 5.0  # IK puts the conf at (x, CARRY) above a block at (x, 0)
WIDTH = 2.0  # the example's blocks are 2 wide
Q0: Point = (-5.0, 6.0)  # the example's robot start conf (a second robot: Q1)
Q1: Point = (5.0, 6.0)


@dataclass(frozen=True)
class LineWorld:
    """One problem: regions (x intervals), blocks' start x (and widths: ``WIDTH`` unless given),
    robots' start confs, the stove region (if any), goal poses (``(Pose b p)`` in init) and the
    goal (a PDDLStream goal formula; the robots also end at their start confs)."""

    regions: dict[str, Interval]
    blocks: dict[str, float]
    goal: tuple[Any, ...]
    robots: dict[str, Point]
    stove: str | None = None
    poses: tuple[tuple[str, Point], ...] = ()
    widths: dict[str, float] = field(default_factory=dict)

    def width(self, block: str) -> float:
        return self.widths.get(block, WIDTH)

    def inside(self, block: str, x: float, region: str) -> bool:
        """Whether ``block`` at ``x`` lies within ``region``."""
        lo, hi = self.regions[region]
        half = self.width(block) / 2
        return lo <= x - half + 1e-9 and x + half <= hi + 1e-9

    def collide(self, b1: str, x1: float, b2: str, x2: float) -> bool:
        """Whether two distinct blocks at these x overlap (touching counts)."""
        return b1 != b2 and abs(x1 - x2) <= (self.width(b1) + self.width(b2)) / 2

    def full_goal(self) -> tuple[Any, ...]:
        return And(self.goal, *(("AtConf", r, q) for r, q in self.robots.items()))


def stream_map(world: LineWorld, rng: np.random.Generator) -> dict[str, Any]:
    """The samplers and the cost function of the stream file, drawing from ``rng``."""
    regions = world.regions

    def s_region(b: str, r: str) -> Iterator[tuple[Point]]:
        lo, hi = regions[r]
        half = world.width(b) / 2
        while hi - lo >= 2 * half:
            yield ((float(rng.uniform(lo + half, hi - half)), 0.0),)

    return {
        "s-region": from_gen_fn(s_region),
        "s-grasp": from_fn(lambda b: (GRASP,)),
        "s-ik": from_fn(lambda b, p, g: ((p[0], CARRY),)),
        "s-motion": from_fn(lambda q1, q2: ((q1, q2),)),
        "t-cfree": from_test(lambda b1, p1, b2, p2: not world.collide(b1, p1[0], b2, p2[0])),
        "t-region": from_test(lambda b, p, r: world.inside(b, p[0], r)),
        "Dist": lambda q1, q2: 10.0 + abs(q1[0] - q2[0]) + abs(q1[1] - q2[1]),
    }


def initial_facts(world: LineWorld) -> list[tuple[Any, ...]]:
    """The example's initial state of ``world``: robots, blocks at their poses, regions."""
    init: list[tuple[Any, ...]] = [("=", ("total-cost",), 0), ("=", ("Cost",), 1)]
    for r, q in world.robots.items():
        init += [("Robot", r), ("CanMove", r), ("Conf", q), ("AtConf", r, q), ("HandEmpty", r)]
    for b, x in world.blocks.items():
        init += [("Block", b), ("Pose", b, (x, 0.0)), ("AtPose", b, (x, 0.0))]
        init += [("Placeable", b, r) for r in world.regions]
    init += [("Pose", b, p) for b, p in world.poses]
    init += [("Region", r) for r in world.regions]
    if world.stove is not None:
        init.append(("Stove", world.stove))
    return init


def pddl_problem(domain: Path, stream: Path, world: LineWorld, seed: int = 0) -> PDDLProblem:
    """``world`` over the domain and stream files given, samplers seeded by ``seed``."""
    sm = stream_map(world, np.random.default_rng(seed))
    return PDDLProblem(domain, {}, stream, sm, initial_facts(world), world.full_goal())


def _tup(value: Any) -> Any:
    """JSON lists back into the tuples the samplers made."""
    return tuple(_tup(v) for v in value) if isinstance(value, (list, tuple)) else value


def replay(world: LineWorld, plan: Sequence[tuple[str, Sequence[Any]]]) -> str | None:
    """Check a plan (per action its name and argument values, in the order of the action's
    parameters) on the geometry: motions start where the robot is, only after a pick or a place,
    and follow their segment; picks and places happen at the IK conf above the pose with the one
    grasp, a place onto no other block; cooking happens on the stove; then the goal.  None: valid;
    else the first violation (``step I: ...``, I the action's index from 0, or the goal's)."""
    conf = dict(world.robots)
    can_move = dict.fromkeys(world.robots, True)
    held: dict[str, tuple[str, Point] | None] = dict.fromkeys(world.robots)
    poses: dict[str, Point | None] = {b: (x, 0.0) for b, x in world.blocks.items()}
    cooked: set[str] = set()
    for i, (name, raw) in enumerate(plan):
        args = [_tup(a) for a in raw]
        where = f"step {i}: {name}"
        if name == "move" and len(args) == 4:
            r, q1, t, q2 = args
            if r not in conf or not can_move[r] or conf[r] != q1 or t != (q1, q2):
                return f"{where}: robot {r} cannot move from {q1} along {t}"
            conf[r], can_move[r] = q2, False
        elif name in ("pick", "place") and len(args) == 5:
            r, b, p, g, q = args
            if r not in conf or b not in poses:
                return f"{where}: unknown robot {r!r} or block {b!r}"
            if conf[r] != q or q != (p[0], CARRY) or g != GRASP or p[1]:
                return f"{where}: robot {r} at {conf[r]} is not at the IK conf {q} of {b} at {p}"
            if name == "pick":
                if poses[b] != p or held[r] is not None:
                    return f"{where}: {b} is not at {p} or robot {r}'s hand is full"
                poses[b], held[r] = None, (b, g)
            else:
                if held[r] != (b, g):
                    return f"{where}: robot {r} does not hold {b}"
                clash = [o for o, at in poses.items() if at and world.collide(b, p[0], o, at[0])]
                if clash:
                    return f"{where}: {b} at {p} collides with {', '.join(clash)}"
                poses[b], held[r] = p, None
            can_move[r] = True
        elif name == "cook" and len(args) == 2:
            b, st = args
            at = poses.get(b)
            if st != world.stove or at is None or not world.inside(b, at[0], st):
                return f"{where}: {b} is not on the stove"
            cooked.add(b)
        else:
            return f"{where}: unknown action or wrong number of arguments"
    return _goal_failure(world, conf, poses, cooked)


def _goal_failure(
    world: LineWorld,
    conf: dict[str, Point],
    poses: dict[str, Point | None],
    cooked: set[str],
) -> str | None:
    def holds(g: Any) -> bool:
        head = g[0]
        if head in ("and", "or"):
            parts = [holds(x) for x in g[1:]]
            return all(parts) if head == "and" else any(parts)
        if head == "In":
            at = poses[g[1]]
            return at is not None and world.inside(g[1], at[0], g[2])
        if head == "AtPose":
            return poses[g[1]] == tuple(g[2])
        if head == "Cooked":
            return g[1] in cooked
        if head == "AtConf":
            return conf[g[1]] == tuple(g[2])
        raise ValueError(f"replay: goal fact {g!r}")

    goal = world.full_goal()
    return None if holds(goal) else f"goal: {goal} does not hold at the end"
