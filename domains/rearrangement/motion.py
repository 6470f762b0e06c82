"""Arm motion planning for the motion streams: RRT-Connect with shortcutting.

Transit (empty hand) and transfer (held block attached) trajectories are planned against the fixed
obstacles only (floor, tables, self-collision, held block vs table tops); every movable object is
checked afterwards by the per-object tests of the domain (``CFreeTraj ?t ?o ?po``) at its pose at
that step of the plan.  To make those tests likely to pass, ``plan_motion`` first tries a *lifted*
path: raise the hand vertically to a cruise height above every block, swing over, descend to the
goal (a direct joint-space line often sweeps low over the tables).  When that path is
blocked it falls back to RRT-Connect (edge resolution 0.05 rad) between the lifted confs, and
shortcuts the result.  The returned path is verified at 0.01 rad, the validator's resolution.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lazytamp.domains.rearrangement.collision import (
    EDGE_RESOLUTION,
    FIXED_RESOLUTION,
    CollisionChecker,
    Held,
    interpolate,
)
from lazytamp.domains.rearrangement.kinematics import ik_attempt
from lazytamp.domains.rearrangement.scene import Pose
from lazytamp.planner.samplers import stop_requested

CRUISE_Z = 0.66  # grasp-target height when travelling (above towers and held blockers)
RETRACT = 0.3  # horizontal distance from the base of the pulled-in crossing (attempt 1)


def _edge_free(
    checker: CollisionChecker, q1: np.ndarray, q2: np.ndarray, held: Held | None, res: float
) -> bool:
    """Whether the straight joint-space line q1 -> q2 is free of the fixed obstacles (checked at
    ``res``; results at the fine resolution are cached, lifted paths share their end edges)."""
    key = None
    if res <= FIXED_RESOLUTION:
        key = (np.asarray(q1, dtype=float).tobytes(), np.asarray(q2, dtype=float).tobytes(), held)
        hit = checker.edge_cache.get(key)
        if hit is not None:
            return hit
    ok = checker.confs_fixed_free(interpolate(q1, q2, res)[1:], held)
    if key is not None:
        checker.edge_cache[key] = ok
    return ok


def rrt_connect(
    checker: CollisionChecker,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    held: Held | None,
    rng: np.random.Generator,
    *,
    max_iterations: int = 600,
    step: float = 0.4,
    resolution: float = EDGE_RESOLUTION,
) -> list[np.ndarray] | None:
    """Bidirectional RRT (Kuffner & LaValle's RRT-Connect) in the 7-D joint space."""
    lower, upper = checker.world.lower, checker.world.upper
    if checker.fixed_collision(q_start, held) or checker.fixed_collision(q_goal, held):
        return None
    if _edge_free(checker, q_start, q_goal, held, resolution):
        return [q_start, q_goal]
    trees: list[tuple[list[np.ndarray], list[int]]] = [([q_start], [-1]), ([q_goal], [-1])]

    def nearest(nodes: list[np.ndarray], q: np.ndarray) -> int:
        d = np.max(np.abs(np.asarray(nodes) - q), axis=1)
        return int(np.argmin(d))

    def extend(tree: tuple[list[np.ndarray], list[int]], q: np.ndarray) -> tuple[str, int]:
        nodes, parents = tree
        i = nearest(nodes, q)
        qn = nodes[i]
        d = float(np.max(np.abs(q - qn)))
        target = q if d <= step else qn + (q - qn) * (step / d)
        if not _edge_free(checker, qn, target, held, resolution):
            return "trapped", i
        nodes.append(target)
        parents.append(i)
        return ("reached" if d <= step else "advanced"), len(nodes) - 1

    def connect(tree: tuple[list[np.ndarray], list[int]], q: np.ndarray) -> tuple[str, int]:
        while True:
            status, idx = extend(tree, q)
            if status != "advanced":
                return status, idx

    def branch(tree: tuple[list[np.ndarray], list[int]], idx: int) -> list[np.ndarray]:
        nodes, parents = tree
        out = []
        while idx != -1:
            out.append(nodes[idx])
            idx = parents[idx]
        return out

    for it in range(max_iterations):
        if stop_requested():  # the planning run's deadline / cancel flag (planner.samplers)
            return None
        a, b = (trees[0], trees[1]) if it % 2 == 0 else (trees[1], trees[0])
        q_rand = rng.uniform(lower, upper)
        status, ia = extend(a, q_rand)
        if status == "trapped":
            continue
        status, ib = connect(b, a[0][ia])
        if status == "reached":
            pa, pb_ = branch(a, ia), branch(b, ib)
            path = pa[::-1] + pb_[1:] if a is trees[0] else pb_[::-1] + pa[1:]
            return path
    return None


def shortcut(
    checker: CollisionChecker,
    path: list[np.ndarray],
    held: Held | None,
    rng: np.random.Generator,
    *,
    attempts: int = 60,
    resolution: float = EDGE_RESOLUTION,
) -> list[np.ndarray]:
    """Random shortcutting: replace the stretch between two waypoints by a straight line when free."""
    path = list(path)
    for _ in range(attempts):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), size=2, replace=False))
        if j - i < 2:
            continue
        if _edge_free(checker, path[i], path[j], held, resolution):
            path = path[: i + 1] + path[j:]
    return path


def lift(
    checker: CollisionChecker,
    q: np.ndarray,
    held: Held | None,
    cruise_z: float,
    radius: float | None = None,
) -> np.ndarray | None:
    """A conf whose grasp target is straight above the one at ``q`` (same orientation), as high
    as IK reaches up to ``cruise_z`` (0.05 m steps down); with ``radius``, also pulled in towards
    the base to that horizontal distance.  IK seeded from ``q``; None when nothing above is
    reachable."""
    key = (np.asarray(q, dtype=float).tobytes(), cruise_z, radius)
    cache = checker.lift_cache
    if key in cache:
        hit = cache[key]
        return None if hit is None else hit.copy()
    cache[key] = out = _lift(checker, q, cruise_z, radius)
    return None if out is None else out.copy()


def _lift(
    checker: CollisionChecker, q: np.ndarray, cruise_z: float, radius: float | None
) -> np.ndarray | None:
    w = checker.world
    w.set_conf(q)
    ee = w.ee_pose()
    x, y = ee.pos[0], ee.pos[1]
    if radius is not None:
        r = float(np.hypot(x, y))
        if r > radius:
            x, y = x * radius / r, y * radius / r
    elif ee.pos[2] >= cruise_z - 1e-3:
        return np.asarray(q, dtype=float)
    z = cruise_z
    while z > ee.pos[2] + 0.02:
        sol = ik_attempt(w, Pose((x, y, z), ee.quat), q, rounds=2)
        if sol is not None:
            return sol
        z -= 0.05
    return None


def verify(checker: CollisionChecker, path: list[np.ndarray], held: Held | None) -> bool:
    """Final check of a path against the fixed obstacles at the validator's resolution."""
    for a, b in zip(path, path[1:], strict=False):
        if not _edge_free(checker, a, b, held, FIXED_RESOLUTION):
            return False
    return True


def _dedupe(path: list[np.ndarray]) -> list[np.ndarray]:
    out = [np.asarray(path[0], dtype=float)]
    for q in path[1:]:
        if float(np.max(np.abs(q - out[-1]))) > 1e-9:
            out.append(np.asarray(q, dtype=float))
    if len(out) == 1:
        out.append(out[0].copy())
    return out


def lifted_path(
    checker: CollisionChecker,
    q1: np.ndarray,
    q2: np.ndarray,
    held: Held | None,
    cruise_z: float = CRUISE_Z,
    retract: float | None = None,
) -> list[np.ndarray] | None:
    """q1 -> straight up -> (pulled in to ``retract`` from the base, at ``cruise_z``) -> over ->
    down -> q2, when IK and the fixed obstacles allow."""
    up1 = lift(checker, q1, held, cruise_z)
    up2 = lift(checker, q2, held, cruise_z)
    if up1 is None or up2 is None:
        return None
    way = [q1, up1]
    if retract is not None:
        r1 = lift(checker, up1, held, cruise_z, radius=retract)
        r2 = lift(checker, up2, held, cruise_z, radius=retract)
        if r1 is None or r2 is None:
            return None
        way += [r1, r2]
    path = _dedupe([*way, up2, q2])
    return path if verify(checker, path, held) else None


def plan_motion(
    checker: CollisionChecker,
    q1: np.ndarray,
    q2: np.ndarray,
    held: Held | None,
    rng: np.random.Generator,
    *,
    attempt: int = 0,
    on_rrt: Callable[[], None] | None = None,
) -> list[np.ndarray] | None:
    """A path from q1 to q2 free of the fixed obstacles (verified at 0.01 rad), or None.

    Attempts 0 and 1 are lifted paths (see ``lifted_path``); later attempts (and those when lifting fails) run
    RRT-Connect from the lifted confs (or the endpoints) and shortcut."""
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    if checker.fixed_collision(q1, held) or checker.fixed_collision(q2, held):
        return None
    if attempt <= 1:
        # attempt 0: up, over, down; attempt 1: also pulled in towards the base while crossing
        path = lifted_path(checker, q1, q2, held, retract=None if attempt == 0 else RETRACT)
        if path is not None:
            return path
    if on_rrt is not None:
        on_rrt()
    up1 = lift(checker, q1, held, CRUISE_Z)
    up2 = lift(checker, q2, held, CRUISE_Z)
    head: list[np.ndarray] = [q1]
    tail: list[np.ndarray] = [q2]
    start, goal = q1, q2
    if (
        up1 is not None
        and up2 is not None
        and _edge_free(checker, q1, up1, held, FIXED_RESOLUTION)
        and _edge_free(checker, up2, q2, held, FIXED_RESOLUTION)
    ):
        start, goal = up1, up2
        head, tail = [q1, up1], [up2, q2]
    middle = rrt_connect(checker, start, goal, held, rng)
    if middle is None:
        return None
    middle = shortcut(checker, middle, held, rng)
    path = _dedupe(head[:-1] + middle + tail[1:])
    if not verify(checker, path, held):
        return None
    return path
