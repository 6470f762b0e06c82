"""Fast collision checks for the rearrangement streams (at least 10,000 full-arm checks per second).

``resetJointStatesMultiDof`` then ``performCollisionDetection`` + ``getContactPoints`` is the fast
full-arm check (about 17,000 per second; ``getClosestPoints`` per pair is about 4x slower).  ``World``'s collision groups restrict the
broadphase to the pairs that matter for the *fixed* obstacles: arm vs itself, the floor and the
tables (inflated by ``ARM_TABLE_MARGIN``), and the held block vs the table tops.  Movable objects are
checked one at a time, the per-object tests of the PDDLStream domain (``CFreeTraj ?t ?o ?po``):
``getClosestPoints`` between the arm (and the held block) and that object placed at its pose,
with a clearance margin, after an axis-aligned bounding-box prefilter over the swept path.

Paths are interpolated so that no joint moves more than ``resolution`` radians between two
checked configurations (the replay validator checks at 0.01 rad; the margins cover the rest).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from lazytamp.domains.rearrangement.scene import JointValues, Pose, World

ARM_MARGIN = 0.004  # clearance of the arm from movable objects
HELD_MARGIN = 0.003  # clearance of a held block from other objects while it travels
CONTACT_TOL = 1e-4  # a held block may touch (not penetrate) its support at pick / place
FIXED_RESOLUTION = 0.01  # rad: final verification of a path against the fixed obstacles
EDGE_RESOLUTION = 0.05  # rad: RRT edges
OBJECT_RESOLUTION = 0.02  # rad: swept boxes of per-object tests (exact checks every 0.01)
SWEEP_SLACK = 0.02  # m: how far any point of the arm may move in 0.01 rad, added to the boxes


@dataclass(frozen=True)
class Held:
    """A block held in the hand: ``grasp`` is the block's pose in the grasp-target frame."""

    block: str
    grasp: Pose


def interpolate(q1: np.ndarray, q2: np.ndarray, resolution: float) -> np.ndarray:
    """Configurations from q1 to q2 (both included) at most ``resolution`` apart in every joint."""
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    n = max(1, math.ceil(float(np.max(np.abs(q2 - q1))) / resolution))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return q1[None, :] * (1 - t) + q2[None, :] * t


def densify(path: Sequence[np.ndarray], resolution: float) -> np.ndarray:
    """A waypoint path interpolated at ``resolution`` (every waypoint kept, no duplicates)."""
    if len(path) == 1:
        return np.asarray(path, dtype=float)
    parts = [interpolate(path[i], path[i + 1], resolution)[:-1] for i in range(len(path) - 1)]
    parts.append(np.asarray(path[-1], dtype=float)[None, :])
    return np.concatenate(parts)


@dataclass
class SweptPath:
    """A densified path with the axis-aligned boxes of every arm link (and the held block) at each
    conf."""

    confs: np.ndarray
    held: Held | None
    lo: np.ndarray = field(repr=False)  # (n, links, 3)
    hi: np.ndarray = field(repr=False)


class CollisionChecker:
    """Collision queries on one ``World``; counts the full-arm checks it performs."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.checks = 0
        # motion planning's memo tables (``motion.py``), per world: a fixed-obstacle edge's
        # verdict and a lifted conf, keyed by the confs' bytes
        self.edge_cache: dict[tuple[bytes, bytes, Held | None], bool] = {}
        self.lift_cache: dict[tuple[bytes, float, float | None], np.ndarray | None] = {}
        self._links = list(range(-1, pb.getNumJoints(world.robot, physicsClientId=world.client)))

    # ------------------------------------------------------------------ helpers
    def _hold(self, held: Held | None) -> None:
        w = self.world
        if held is None:
            if w.held is not None:
                w.detach()
        elif w.held != held.block:
            w.attach(held.block)

    def _place_held(self, held: Held) -> None:
        self.world.set_pose(held.block, self.world.ee_pose().multiply(held.grasp))

    # ------------------------------------------------------------------ fixed obstacles
    def fixed_collision(self, q: JointValues, held: Held | None = None) -> bool:
        """Whether the arm at ``q`` collides with itself, the floor or a table, or the held block
        penetrates a table top."""
        w = self.world
        c = w.client
        self.checks += 1
        self._hold(held)
        w.set_conf(q)
        if held is not None:
            self._place_held(held)
        pb.performCollisionDetection(physicsClientId=c)
        if pb.getContactPoints(bodyA=w.robot, physicsClientId=c):
            return True
        if held is not None:
            body = w.blocks[held.block].body
            for cp in pb.getContactPoints(bodyA=body, physicsClientId=c):
                if cp[8] < -CONTACT_TOL:
                    return True
        return False

    def path_fixed_free(
        self,
        path: Sequence[np.ndarray],
        held: Held | None = None,
        resolution: float = EDGE_RESOLUTION,
    ) -> bool:
        """Whether every configuration of ``path`` densified at ``resolution`` is free of the fixed
        obstacles."""
        for q in densify(path, resolution):
            if self.fixed_collision(q, held):
                return False
        return True

    # ------------------------------------------------------------------ movable objects
    def object_collision(
        self,
        q: JointValues,
        obj: str,
        pose: Pose,
        held: Held | None = None,
        arm_margin: float = ARM_MARGIN,
        held_margin: float = HELD_MARGIN,
    ) -> bool:
        """Whether the arm at ``q`` (or the held block) comes within the margin of ``obj`` at ``pose``."""
        w = self.world
        c = w.client
        self.checks += 1
        w.set_conf(q)
        body = w.blocks[obj].body
        w.set_pose(obj, pose)
        if pb.getClosestPoints(w.robot, body, max(arm_margin, 0.0), physicsClientId=c):
            return True
        if held is not None:
            self._place_held(held)
            hb = w.blocks[held.block].body
            for cp in pb.getClosestPoints(hb, body, max(held_margin, 0.0), physicsClientId=c):
                if cp[8] < held_margin:
                    return True
        return False

    def sweep(self, path: Sequence[np.ndarray], held: Held | None, resolution: float) -> SweptPath:
        """Densify ``path`` and record the bounding box of each link (+ held block) at every conf."""
        w = self.world
        c = w.client
        confs = densify(path, resolution)
        k = len(self._links) + (1 if held is not None else 0)
        lo = np.empty((len(confs), k, 3))
        hi = np.empty((len(confs), k, 3))
        hb = w.blocks[held.block].body if held is not None else None
        for i, q in enumerate(confs):
            w.set_conf(q)
            boxes = [pb.getAABB(w.robot, link, physicsClientId=c) for link in self._links]
            if held is not None:  # hb is its body
                self._place_held(held)
                boxes.append(pb.getAABB(hb, -1, physicsClientId=c))
            arr = np.array(boxes)  # (k, 2, 3)
            lo[i] = arr[:, 0]
            hi[i] = arr[:, 1]
        return SweptPath(confs, held, lo, hi)

    def object_aabb(self, obj: str, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """A conservative box around ``obj`` at ``pose`` (any rotation)."""
        size = np.array(self.world.blocks[obj].size)
        r = float(np.linalg.norm(size)) / 2
        p = np.array(pose.pos)
        return p - r, p + r

    def swept_object_free(
        self,
        swept: SweptPath,
        obj: str,
        pose: Pose,
        arm_margin: float = ARM_MARGIN,
        held_margin: float = HELD_MARGIN,
    ) -> bool:
        """Whether the swept path stays clear of ``obj`` at ``pose`` (exact checks only where the
        bounding boxes overlap)."""
        olo, ohi = self.object_aabb(obj, pose)
        # the boxes are taken at ``resolution``; the exact checks also cover the midpoints, so
        # the arm is checked every resolution / 2 rad near the object (the validator's 0.01)
        m = max(arm_margin, held_margin, 0.0) + SWEEP_SLACK
        overlap = np.any(
            np.all(swept.lo <= ohi + m, axis=2) & np.all(swept.hi >= olo - m, axis=2), axis=1
        )
        confs = swept.confs
        n = len(confs)
        done: set[int] = set()
        for i in map(int, np.nonzero(overlap)[0]):
            if self.object_collision(confs[i], obj, pose, swept.held, arm_margin, held_margin):
                return False
            for j in (i - 1, i):
                if 0 <= j < n - 1 and j not in done:
                    done.add(j)
                    mid = (confs[j] + confs[j + 1]) / 2
                    if self.object_collision(mid, obj, pose, swept.held, arm_margin, held_margin):
                        return False
        return True
