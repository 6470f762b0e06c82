"""Fast collision checks for the rearrangement streams (at least 10,000 full-arm checks per second).

``resetJointStatesMultiDof`` then ``performCollisionDetection`` + ``getContactPoints`` is the fast
full-arm check (about 17,000 per second; ``getClosestPoints`` per pair is about 4x slower).  ``World``'s collision groups restrict the
broadphase to the pairs that matter for the *fixed* obstacles: arm vs itself, the floor and the
tables (inflated by ``ARM_TABLE_MARGIN``), and the held block vs the table tops.  Movable objects are
checked one at a time, the per-object tests of the PDDLStream domain (``CFreeTraj ?t ?o ?po``):
``getClosestPoints`` between the arm (and the held block) and that object placed at its pose,
with a clearance margin, after an axis-aligned bounding-box prefilter over the swept path.
The prefilter's boxes (pybullet's box of every link at every conf of the path) are read from
pybullet only at the confs where a box could come near the object tested: numpy forward
kinematics gives at every conf a box that holds each link's (``armbounds``), and where those
miss the object so do the links' boxes; the verdicts are those of reading every box.  The arm's
contacts with the fixed obstacles are the same with and without a held block (the groups never
pair the two), so one query answers both (``fixed_collisions``).

Paths are interpolated so that no joint moves more than ``resolution`` radians between two
checked configurations (the replay validator checks at 0.01 rad; the margins cover the rest).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from lazytamp.domains.rearrangement.armbounds import FIT_TOL, SLACK, ArmBounds, matrix
from lazytamp.domains.rearrangement.constants import ARM_JOINTS, FINGER_JOINTS, GRASP_TARGET_LINK
from lazytamp.domains.rearrangement.scene import JointValues, Pose, World

ARM_MARGIN = 0.004  # clearance of the arm from movable objects
HELD_MARGIN = 0.003  # clearance of a held block from other objects while it travels
CONTACT_TOL = 1e-4  # a held block may touch (not penetrate) its support at pick / place
FIXED_RESOLUTION = 0.01  # rad: final verification of a path against the fixed obstacles
EDGE_RESOLUTION = 0.05  # rad: RRT edges
OBJECT_RESOLUTION = 0.02  # rad: swept boxes of per-object tests (exact checks every 0.01)
SWEEP_SLACK = 0.02  # m: how far any point of the arm may move in 0.01 rad, added to the boxes
BOUND_SAMPLES = 16  # random confs at which the link box radii of ``armbounds`` are read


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
    path: np.ndarray = q1[None, :] * (1 - t) + q2[None, :] * t
    return path


def densify(path: Sequence[np.ndarray], resolution: float) -> np.ndarray:
    """A waypoint path interpolated at ``resolution`` (every waypoint kept, no duplicates)."""
    if len(path) == 1:
        return np.asarray(path, dtype=float)
    parts = [interpolate(path[i], path[i + 1], resolution)[:-1] for i in range(len(path) - 1)]
    parts.append(np.asarray(path[-1], dtype=float)[None, :])
    return np.concatenate(parts)


@dataclass
class SweptBoxes:
    """The axis-aligned boxes of every arm link (and the held block, last) at each conf of a
    densified path, read from pybullet only where asked (``need``); ``bound_lo`` / ``bound_hi``
    hold them at every conf (``armbounds``), so a conf whose bound misses an object has a box
    that misses it too."""

    confs: np.ndarray
    held: Held | None
    bound_lo: np.ndarray = field(repr=False)  # (n, boxes, 3)
    bound_hi: np.ndarray = field(repr=False)
    lo: np.ndarray = field(repr=False)  # (n, boxes, 3), NaN where not read yet
    hi: np.ndarray = field(repr=False)
    known: np.ndarray = field(repr=False)  # (n,) bool: lo / hi read at that conf
    read: Callable[[np.ndarray], np.ndarray] = field(repr=False)  # idx -> (len, boxes, 2, 3)

    _unions: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)

    def union(self, width: int) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3) boxes holding the first ``width`` bounds at each conf."""
        hit = self._unions.get(width)
        if hit is None:
            hit = (self.bound_lo[:, :width].min(axis=1), self.bound_hi[:, :width].max(axis=1))
            self._unions[width] = hit
        return hit

    def need(self, idx: np.ndarray) -> None:
        """Read the pybullet boxes at the confs ``idx`` not read yet."""
        todo = idx[~self.known[idx]]
        if len(todo):
            arr = self.read(todo)
            self.lo[todo] = arr[:, :, 0]
            self.hi[todo] = arr[:, :, 1]
            self.known[todo] = True


@dataclass
class SweptPath:
    """A densified path with the axis-aligned boxes of every arm link (and the held block) at each
    conf: the first ``width`` boxes of ``boxes`` (a path with and one without the held block
    share the arm's)."""

    confs: np.ndarray
    held: Held | None
    boxes: SweptBoxes = field(repr=False)
    width: int = field(repr=False)

    @property
    def lo(self) -> np.ndarray:
        """(n, width, 3): every box, read from pybullet now where not yet."""
        self.boxes.need(np.arange(len(self.confs)))
        return self.boxes.lo[:, : self.width]

    @property
    def hi(self) -> np.ndarray:
        self.boxes.need(np.arange(len(self.confs)))
        return self.boxes.hi[:, : self.width]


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
        self._bounds: ArmBounds | None = None  # read at the first sweep
        self._fingers: tuple[float, ...] = ()  # the finger joints' positions it was read at

    # ------------------------------------------------------------------ helpers
    def _hold(self, held: Held | None) -> None:
        w = self.world
        if held is None:
            if w.held is not None:
                w.detach()
        elif w.held != held.block:
            w.attach(held.block)

    def _place_held(self, held: Held) -> None:
        """Put the held block where ``held.grasp`` puts it at the arm's current conf (the same
        ``multiplyTransforms`` as ``ee_pose().multiply(grasp)``, without the Pose objects)."""
        w = self.world
        c = w.client
        ls = pb.getLinkState(
            w.robot, GRASP_TARGET_LINK, computeForwardKinematics=1, physicsClientId=c
        )
        pos, quat = pb.multiplyTransforms(ls[4], ls[5], held.grasp.pos, held.grasp.quat)
        pb.resetBasePositionAndOrientation(w.blocks[held.block].body, pos, quat, physicsClientId=c)

    def _set_conf(self, values: list[list[float]]) -> None:
        """``World.set_conf`` for a conf given as pybullet's per-joint lists of floats (a row of
        ``confs[:, :, None].tolist()``)."""
        w = self.world
        pb.resetJointStatesMultiDof(w.robot, ARM_JOINTS, values, physicsClientId=w.client)

    def _fixed_hits(self, held: Held | None) -> tuple[bool, bool]:
        """At the arm's current conf (the held block attached, not yet placed): whether the arm
        touches a fixed obstacle, and whether the held block penetrates a table top.  The two are
        independent: the collision groups never pair the arm with the held block."""
        w = self.world
        c = w.client
        if held is not None:
            self._place_held(held)
        pb.performCollisionDetection(physicsClientId=c)
        arm = bool(pb.getContactPoints(bodyA=w.robot, physicsClientId=c))
        block = False
        if held is not None:
            body = w.blocks[held.block].body
            block = any(
                cp[8] < -CONTACT_TOL for cp in pb.getContactPoints(bodyA=body, physicsClientId=c)
            )
        return arm, block

    # ------------------------------------------------------------------ fixed obstacles
    def fixed_collision(self, q: JointValues, held: Held | None = None) -> bool:
        """Whether the arm at ``q`` collides with itself, the floor or a table, or the held block
        penetrates a table top."""
        self.checks += 1
        self._hold(held)
        self.world.set_conf(q)
        arm, block = self._fixed_hits(held)
        return arm or block

    def fixed_collisions(self, q: JointValues, held: Held) -> tuple[bool, bool]:
        """``(fixed_collision(q), fixed_collision(q, held))`` from one query: the arm's contacts
        are the same with and without the held block (counted as the checks of
        ``fixed_collision(q) or fixed_collision(q, held)``: one when the arm collides)."""
        self._hold(held)
        self.world.set_conf(q)
        arm, block = self._fixed_hits(held)
        self.checks += 1 if arm else 2
        return arm, arm or block

    def confs_fixed_free(self, confs: np.ndarray, held: Held | None = None) -> bool:
        """Whether no conf (row) of ``confs`` is in ``fixed_collision``, checked in order up to
        the first that is (the same queries as calling ``fixed_collision`` on each row)."""
        self._hold(held)
        for values in np.asarray(confs, dtype=float)[:, :, None].tolist():
            self.checks += 1
            self._set_conf(values)
            arm, block = self._fixed_hits(held)
            if arm or block:
                return False
        return True

    def path_fixed_free(
        self,
        path: Sequence[np.ndarray],
        held: Held | None = None,
        resolution: float = EDGE_RESOLUTION,
    ) -> bool:
        """Whether every configuration of ``path`` densified at ``resolution`` is free of the fixed
        obstacles."""
        return self.confs_fixed_free(densify(path, resolution), held)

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
        self.checks += 1
        self.world.set_conf(q)
        self.world.set_pose(obj, pose)
        return self._object_hit(self.world.blocks[obj].body, held, arm_margin, held_margin)

    def _object_hit(
        self, body: int, held: Held | None, arm_margin: float, held_margin: float
    ) -> bool:
        """``object_collision`` at the arm's current conf, the object already at its pose."""
        w = self.world
        c = w.client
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
        """Densify ``path``; the bounding box of each link (+ held block) at every conf is read
        from pybullet when a test first needs it."""
        boxes = self._sweep(densify(path, resolution), held)
        return SweptPath(boxes.confs, held, boxes, boxes.lo.shape[1])

    def sweep_pair(
        self, path: Sequence[np.ndarray], held: Held, resolution: float
    ) -> tuple[SweptPath, SweptPath]:
        """``(sweep(path, None, resolution), sweep(path, held, resolution))`` sharing their boxes:
        a link's box does not depend on what the hand holds."""
        boxes = self._sweep(densify(path, resolution), held)
        k = len(self._links)
        return SweptPath(boxes.confs, None, boxes, k), SweptPath(boxes.confs, held, boxes, k + 1)

    def _arm_bounds(self) -> ArmBounds:
        """The link box bounds, read again when the fingers (fixed in them) have moved."""
        w = self.world
        fingers = tuple(
            s[0] for s in pb.getJointStates(w.robot, FINGER_JOINTS, physicsClientId=w.client)
        )
        if self._bounds is None or fingers != self._fingers:
            rng = np.random.default_rng(0)
            samples = rng.uniform(w.lower, w.upper, (BOUND_SAMPLES, 7))
            self._bounds = ArmBounds.of(w.robot, self._links, w.client, samples)
            self._fingers = fingers
        return self._bounds

    def _held_bound(self, held: Held) -> tuple[np.ndarray, np.ndarray, float]:
        """The held block's box as ``armbounds`` models a link's: its centre in the block's
        frame, its half extents ``h`` (half its size) and padding ``t`` read from its box at its
        current pose; when that box does not fit the model, ``h`` = 0 and the radius bound."""
        w = self.world
        body = w.blocks[held.block].body
        pos, quat = pb.getBasePositionAndOrientation(body, physicsClientId=w.client)
        lo, hi = (np.array(v) for v in pb.getAABB(body, -1, physicsClientId=w.client))
        rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        e = (hi - lo) / 2
        local = rot.T @ ((lo + hi) / 2 - np.array(pos))
        h = np.array(w.blocks[held.block].size) / 2
        t = e - np.abs(rot) @ h
        if float(t.max() - t.min()) < FIT_TOL and t.min() > -FIT_TOL:
            return local, h, float(t.max()) + float(t.max() - t.min()) + SLACK
        return local, np.zeros(3), float(np.linalg.norm(e) + e.min()) + SLACK

    def _sweep(self, confs: np.ndarray, held: Held | None) -> SweptBoxes:
        bounds = self._arm_bounds()
        blo, bhi, frames = bounds.boxes(confs)
        if held is not None:
            local, h, pad = self._held_bound(held)
            g = matrix(held.grasp.pos, held.grasp.quat)
            f = frames[:, self._links.index(GRASP_TARGET_LINK)] @ g  # the block's frames
            centre = f[:, :3, :3] @ local + f[:, :3, 3]
            half = np.abs(f[:, :3, :3]) @ h + pad
            blo = np.concatenate([blo, (centre - half)[:, None]], axis=1)
            bhi = np.concatenate([bhi, (centre + half)[:, None]], axis=1)
        lo = np.full(blo.shape, np.nan)

        def read(idx: np.ndarray) -> np.ndarray:
            return self._read_boxes(confs[idx], held)

        n = len(confs)
        return SweptBoxes(confs, held, blo, bhi, lo, lo.copy(), np.zeros(n, bool), read)

    def _read_boxes(self, confs: np.ndarray, held: Held | None) -> np.ndarray:
        """(n, boxes, 2, 3): pybullet's box of each link (+ the held block) at each conf."""
        w = self.world
        c = w.client
        robot = w.robot
        links = self._links
        hb = w.blocks[held.block].body if held is not None else None
        boxes: list[tuple[tuple[float, ...], ...]] = []
        for values in confs[:, :, None].tolist():
            self._set_conf(values)
            boxes.extend(pb.getAABB(robot, link, physicsClientId=c) for link in links)
            if held is not None:  # hb is its body
                self._place_held(held)
                boxes.append(pb.getAABB(hb, -1, physicsClientId=c))
        k = len(links) + (1 if held is not None else 0)
        return np.array(boxes, dtype=float).reshape(len(confs), k, 2, 3)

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
        lo, hi = olo - m, ohi + m
        boxes, k = swept.boxes, swept.width
        # a link's box lies inside its bound, and the bounds inside their union at each conf:
        # only where the union and then the bound overlap the object can the box
        ulo, uhi = boxes.union(k)
        near = np.nonzero(np.all(ulo <= hi, axis=1) & np.all(uhi >= lo, axis=1))[0]
        if not len(near):
            return True
        near = near[
            np.any(
                np.all(boxes.bound_lo[near, :k] <= hi, axis=2)
                & np.all(boxes.bound_hi[near, :k] >= lo, axis=2),
                axis=1,
            )
        ]
        boxes.need(near)
        overlap = np.zeros(len(swept.confs), dtype=bool)
        overlap[near] = np.any(
            np.all(boxes.lo[near, :k] <= hi, axis=2) & np.all(boxes.hi[near, :k] >= lo, axis=2),
            axis=1,
        )
        if not overlap.any():
            return True
        confs = swept.confs
        n = len(confs)
        done: set[int] = set()
        body = self.world.blocks[obj].body
        self.world.set_pose(obj, pose)
        # placing the held block moves nothing else: the object's pose is set once
        again = swept.held is not None and swept.held.block == obj

        def hit(q: np.ndarray) -> bool:
            self.checks += 1
            self._set_conf(q[:, None].tolist())
            if again:
                self.world.set_pose(obj, pose)
            return self._object_hit(body, swept.held, arm_margin, held_margin)

        for i in map(int, np.nonzero(overlap)[0]):
            if hit(confs[i]):
                return False
            for j in (i - 1, i):
                if 0 <= j < n - 1 and j not in done:
                    done.add(j)
                    if hit((confs[j] + confs[j + 1]) / 2):
                        return False
        return True
