"""The grid of PDDLStream's discrete_tamp example: samplers and the replay of a plan.

The example's README facts: a pose is a cell (x, 0) of a row, x = 0, 1, ...; inverse kinematics
puts the robot's configuration one cell above the pose, (x, 1); two poses collide when they are
the same cell; a move costs the L1 distance between its configurations; the robot starts at
(0, 5), and the domain's constant ``q100`` is the configuration (100, 100).  ``stream_map``
gives the stream file's streams (``sample-pose``: the cells from the number of blocks on,
``inverse-kinematics``, ``test-cfree``, the ``Distance`` function; the ``:rule`` needs no
sampler), ``pddl_problem`` a problem of PDDLStream's tuple form and ``replay`` checks a plan on
the grid independently of the planner.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lazytamp.planner.pddlstream import PDDLProblem, from_fn, from_gen_fn, from_test

Cell = tuple[int, int]
START: Cell = (0, 5)  # the robot's start configuration
Q100: Cell = (100, 100)  # the value of the domain's constant q100


@dataclass(frozen=True)
class GridWorld:
    """One problem: blocks' start cells, the goal (a PDDLStream goal formula), and further
    cells named in the initial state (``(Pose (x, 0))``)."""

    blocks: dict[str, int]
    goal: tuple[Any, ...]
    extra: tuple[int, ...] = ()


def stream_map(world: GridWorld) -> dict[str, Any]:
    """The samplers and the cost function of the stream file."""

    def poses() -> Iterator[tuple[Cell]]:
        for x in itertools.count(len(world.blocks)):
            yield ((x, 0),)

    return {
        "sample-pose": from_gen_fn(poses),
        "inverse-kinematics": from_fn(lambda p: ((p[0], p[1] + 1),)),
        "test-cfree": from_test(lambda p1, p2: p1 != p2),
        "Distance": lambda q1, q2: abs(q1[0] - q2[0]) + abs(q1[1] - q2[1]),
    }


def initial_facts(world: GridWorld) -> list[tuple[Any, ...]]:
    """The example's initial state of ``world``."""
    init: list[tuple[Any, ...]] = [
        ("CanMove",),
        ("Conf", START),
        ("AtConf", START),
        ("HandEmpty",),
        ("=", ("total-cost",), 0),
    ]
    for b, x in world.blocks.items():
        init += [("Block", b), ("Pose", (x, 0)), ("AtPose", b, (x, 0))]
    init += [("Pose", (x, 0)) for x in world.extra]
    return init


def pddl_problem(domain: Path, stream: Path, world: GridWorld) -> PDDLProblem:
    """``world`` over the domain and stream files given."""
    return PDDLProblem(
        domain, {"q100": Q100}, stream, stream_map(world), initial_facts(world), world.goal
    )


def _cell(value: Any) -> Cell:
    x, y = value
    return (int(x), int(y))


def replay(world: GridWorld, plan: Sequence[tuple[str, Sequence[Any]]]) -> str | None:
    """Check a plan (per action its name and argument values, in the order of the action's
    parameters) on the grid: moves only after a pick or a place (and from the robot's conf),
    picks and places from the conf one cell above the pose, no place onto another block's cell,
    then the goal.  None: valid; else the first violation (``step I: ...``, I the action's
    index from 0, or the goal's)."""
    conf: Cell = START
    can_move, held = True, None
    poses: dict[str, Cell | None] = {b: (x, 0) for b, x in world.blocks.items()}
    for i, (name, args) in enumerate(plan):
        where = f"step {i}: {name}"
        if name == "move" and len(args) == 2:
            q1, q2 = (_cell(q) for q in args)
            if not can_move or q1 != conf:
                return f"{where}: the robot cannot move from {q1} (it is at {conf})"
            conf, can_move = q2, False
            continue
        if name not in ("pick", "place") or len(args) != 3 or args[0] not in poses:
            return f"{where}: unknown action, block or wrong number of arguments"
        b, p, q = args[0], _cell(args[1]), _cell(args[2])
        if q != conf or q != (p[0], p[1] + 1):
            return f"{where}: the robot at {conf} is not at the conf {q} above {p}"
        if name == "pick":
            if poses[b] != p or held is not None:
                return f"{where}: {b} is not at {p} or the hand is full"
            poses[b], held = None, b
        else:
            if held != b:
                return f"{where}: the robot does not hold {b}"
            clash = [o for o, op in poses.items() if op == p]
            if clash:
                return f"{where}: {b} at {p} collides with {', '.join(clash)}"
            poses[b], held = p, None
        can_move = True
    return _goal_failure(world.goal, held, poses)


def _goal_failure(goal: Any, held: str | None, poses: dict[str, Cell | None]) -> str | None:
    def holds(g: Any) -> bool:
        if g[0] == "and":
            return all(holds(x) for x in g[1:])
        if g[0] == "Holding":
            return bool(held == g[1])
        if g[0] == "AtPose":
            return poses.get(g[1]) == _cell(g[2])
        raise ValueError(f"replay: goal fact {g!r}")

    return None if holds(goal) else f"goal: {goal} does not hold at the end"
