"""Stream samplers of the rearrangement domain (paper, Section "Experimental Results": top grasps,
IK with a pre-grasp, table and block placements, per-object collision tests).

One ``RearrangementStreams`` per built problem owns a ``World`` (its own pybullet client), a
``CollisionChecker`` and one seeded random generator per stream, so that a build seed fixes every
sample (deterministic given the planner's order of evaluations).  The samplers follow the stream
declarations of ``stream.pddl``:

* sample-grasp(b) -> g: top-down grasps, four yaws k * 90 degrees (a shuffled cycle);
* inverse-kinematics(b, p, g) -> (pre, q): IK from the nominal posture (then random restarts),
  joint limits, FK-verified; the pre-grasp backs off 0.07 m along the approach axis, shrinking by
  0.01 m until IK succeeds; both confs and the approach line are free of the fixed obstacles and
  of the target block itself;
* sample-table-place(b, t) -> p and sample-block-place(b, l, lp) -> p;
* plan-pick-motion / plan-place-motion -> t: the whole motion of one action (transit or transfer,
  approach, retreat), planned by ``motion.plan_motion`` against the fixed obstacles;
* test-cfree-kin(b, p, g, pre, q, o, po), test-cfree-traj(t, o, po), test-cfree-pose(b, p, o, po):
  per-object tests (approach / retreat at the grasp, transit / transfer, placement), cached by
  value.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pybullet as pb

from lazytamp.domains.rearrangement.collision import (
    ARM_MARGIN,
    CONTACT_TOL,
    FIXED_RESOLUTION,
    HELD_MARGIN,
    OBJECT_RESOLUTION,
    CollisionChecker,
    Held,
    SweptPath,
    interpolate,
)
from lazytamp.domains.rearrangement.constants import GRASP_BACKOFF, GRASP_BACKOFF_STEP, REACH_LIMIT
from lazytamp.domains.rearrangement.kinematics import ik_attempt, solve_ik
from lazytamp.domains.rearrangement.motion import plan_motion
from lazytamp.domains.rearrangement.scene import Pose, World
from lazytamp.planner.samplers import StreamMap, from_gen_fn, from_test
from lazytamp.planner.values import ValueHook

GRASP_DEPTH = 0.015  # grasp target this far below the block's top face (palm stays clear)
GRASP_MARGIN = 0.002  # clearance of the open hand from the block being grasped
PLACE_EPS = 5e-4  # a placed block's bottom this far above its support
POSE_MARGIN = 0.002  # clearance between two placed blocks


@dataclass(frozen=True)
class Grasp:
    """A top grasp: ``pose`` is the block's pose in the grasp-target frame; yaw index k."""

    pose: Pose
    k: int

    def to_json(self) -> dict[str, Any]:
        return {"pose": self.pose.to_list(), "k": self.k}


@dataclass(frozen=True)
class Conf:
    q: tuple[float, ...]

    @property
    def array(self) -> np.ndarray:
        return np.array(self.q)

    def to_json(self) -> list[float]:
        return list(self.q)


@dataclass(eq=False)
class Segment:
    kind: Literal["transit", "approach", "retreat", "transfer"]
    holding: str | None
    gripper: Literal["open", "closed"]
    path: list[np.ndarray]
    held: Held | None = None
    _swept: SweptPath | None = field(default=None, repr=False)

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "holding": self.holding,
            "gripper": self.gripper,
            "path": [[float(x) for x in q] for q in self.path],
        }


@dataclass(eq=False)
class Trajectory:
    """The joint trajectory of one action: its segments in order (each joins the next exactly)."""

    segments: list[Segment]

    def to_json(self) -> list[dict[str, Any]]:
        return [s.to_json() for s in self.segments]


def _segment(data: tuple[Any, ...]) -> Segment:
    kind, holding, gripper, path, held = data
    return Segment(kind, holding, gripper, list(path), held)


VALUE_HOOKS: tuple[ValueHook, ...] = (
    ValueHook("pose", Pose, lambda p: (p.pos, p.quat), lambda d: Pose(*d)),
    ValueHook("grasp", Grasp, lambda g: (g.pose, g.k), lambda d: Grasp(*d)),
    ValueHook("conf", Conf, lambda c: c.q, Conf),
    ValueHook("held", Held, lambda h: (h.block, h.grasp), lambda d: Held(*d)),
    ValueHook(
        "segment",
        Segment,
        lambda s: (s.kind, s.holding, s.gripper, list(s.path), s.held),
        _segment,
    ),
    ValueHook("trajectory", Trajectory, lambda t: list(t.segments), Trajectory),
)
"""How the stream values are written as JSON (``lazytamp.planner.values``; Φ's samples): a
segment's swept volumes are a cache, recomputed when a replayed trajectory is tested."""


def top_grasp(size: tuple[float, float, float], k: int) -> Grasp:
    """The block's pose in the grasp-target frame for a top grasp with yaw k * 90 degrees: the
    target is ``GRASP_DEPTH`` below the top face, its z axis pointing down."""
    ee_in_block = Pose(
        (0.0, 0.0, size[2] / 2 - GRASP_DEPTH),
        tuple(
            pb.multiplyTransforms(
                (0, 0, 0),
                pb.getQuaternionFromEuler([0, 0, k * math.pi / 2]),
                (0, 0, 0),
                (1.0, 0.0, 0.0, 0.0),
            )[1]
        ),
    )
    return Grasp(ee_in_block.inverse(), k)


def hand_pose(block_pose: Pose, grasp: Grasp) -> Pose:
    """World pose of the grasp target when holding a block at ``block_pose`` with ``grasp``."""
    return block_pose.multiply(grasp.pose.inverse())


class RearrangementStreams:
    """The samplers of one problem (one pybullet world), seeded by ``seed``."""

    def __init__(self, world: World, seed: int = 0) -> None:
        self.world = world
        self.checker = CollisionChecker(world)
        self.seed = seed
        names = (
            "grasp",
            "ik",
            "table",
            "block",
            "pick",
            "place",
        )
        self.rng = {n: np.random.default_rng([seed, i]) for i, n in enumerate(names)}
        self._traj_cache: dict[tuple[Any, ...], bool] = {}
        self._pose_cache: dict[tuple[Any, ...], bool] = {}
        self._kin_cache: dict[tuple[Any, ...], bool] = {}
        self._kin_sweeps: dict[tuple[Any, ...], tuple[SweptPath, SweptPath]] = {}
        self.counts: dict[str, int] = {
            "ik": 0,
            "motion": 0,
            "rrt": 0,
            "traj_tests": 0,
            "kin_tests": 0,
            "pose_tests": 0,
        }

    # ------------------------------------------------------------------ streams
    def sample_grasp(self, b: str) -> Iterator[tuple[Grasp]]:
        rng = self.rng["grasp"]
        size = self.world.blocks[b].size
        while True:
            for k in rng.permutation(4):
                yield (top_grasp(size, int(k)),)

    def _approach_ok(self, b: str, p: Pose, g: Grasp, pre: np.ndarray, q: np.ndarray) -> bool:
        cc = self.checker
        held = Held(b, g.pose)
        line = interpolate(pre, q, FIXED_RESOLUTION)
        for c in line:
            if any(cc.fixed_collisions(c, held)):  # the empty hand, then with b held
                return False
            if cc.object_collision(c, b, p, arm_margin=GRASP_MARGIN):
                return False
        return True

    def inverse_kinematics(self, b: str, p: Pose, g: Grasp) -> Iterator[tuple[Conf, Conf] | None]:
        rng = self.rng["ik"]
        w = self.world
        cc = self.checker
        target = hand_pose(p, g)
        rot = np.array(pb.getMatrixFromQuaternion(target.quat)).reshape(3, 3)
        approach = rot[:, 2]  # the grasp target's z axis points along the approach
        attempt = 0
        while True:
            self.counts["ik"] += 1
            if attempt == 0:
                q = solve_ik(w, target, rng, restarts=2)
            else:
                q = solve_ik(w, target, rng, seed_conf=rng.uniform(w.lower, w.upper), restarts=1)
            attempt += 1
            if (
                q is None
                or cc.fixed_collision(q)
                or cc.object_collision(q, b, p, arm_margin=GRASP_MARGIN)
            ):
                yield None
                continue
            found = None
            d = GRASP_BACKOFF
            while d > 1e-6:
                pre_pose = Pose(tuple(np.array(target.pos) - d * approach), target.quat)
                pre = ik_attempt(w, pre_pose, q)
                if pre is not None and self._approach_ok(b, p, g, pre, q):
                    found = pre
                    break
                d -= GRASP_BACKOFF_STEP
            if found is None:
                yield None
                continue
            yield (Conf(tuple(float(x) for x in found)), Conf(tuple(float(x) for x in q)))

    def sample_table_place(self, b: str, t: str) -> Iterator[tuple[Pose] | None]:
        rng = self.rng["table"]
        info = self.world.table_info[t]
        size = self.world.blocks[b].size
        inset = math.hypot(size[0], size[1]) / 2
        hx, hy = info["size"][0] / 2 - inset, info["size"][1] / 2 - inset
        cx, cy = info["center"]
        c, s = math.cos(info["yaw"]), math.sin(info["yaw"])
        z = info["top_z"] + size[2] / 2 + PLACE_EPS
        while True:
            for _ in range(50):
                lx, ly = rng.uniform(-hx, hx), rng.uniform(-hy, hy)
                x, y = cx + c * lx - s * ly, cy + s * lx + c * ly
                if math.hypot(x, y) <= REACH_LIMIT:
                    break
            else:
                yield None
                continue
            yield (Pose.from_xyz_yaw(x, y, z, rng.uniform(0, 2 * math.pi)),)

    def sample_block_place(self, b: str, lower: str, lp: Pose) -> Iterator[tuple[Pose]]:
        rng = self.rng["block"]
        if b == lower:
            return
        size = self.world.blocks[b].size
        lsize = self.world.blocks[lower].size
        z = lp.pos[2] + lsize[2] / 2 + size[2] / 2 + PLACE_EPS
        while True:
            yield (Pose.from_xyz_yaw(lp.pos[0], lp.pos[1], z, rng.uniform(0, 2 * math.pi)),)

    def _motion(
        self, kind: str, q0: Conf, b: str, p: Pose, g: Grasp, pre: Conf, q: Conf
    ) -> Iterator[tuple[Trajectory] | None]:
        rng = self.rng[kind]
        cc = self.checker
        held = Held(b, g.pose)
        attempt = 0

        def count_rrt() -> None:
            self.counts["rrt"] += 1

        while True:
            self.counts["motion"] += 1
            path = plan_motion(
                cc,
                q0.array,
                pre.array,
                None if kind == "pick" else held,
                rng,
                attempt=attempt,
                on_rrt=count_rrt,
            )
            attempt += 1
            if path is None:
                yield None
                continue
            if kind == "pick":
                first = Segment("transit", None, "open", path)
                # the empty hand must also keep clear of the block it is about to pick
                swept = cc.sweep(path, None, OBJECT_RESOLUTION)
                if not cc.swept_object_free(swept, b, p):
                    yield None
                    continue
                first._swept = swept
                segs = [
                    first,
                    Segment("approach", None, "open", [pre.array, q.array]),
                    Segment("retreat", b, "closed", [q.array, pre.array], held),
                ]
            else:
                segs = [
                    Segment("transfer", b, "closed", path, held),
                    Segment("approach", b, "closed", [pre.array, q.array], held),
                    Segment("retreat", None, "open", [q.array, pre.array]),
                ]
            yield (Trajectory(segs),)

    def plan_pick_motion(
        self, q0: Conf, b: str, p: Pose, g: Grasp, pre: Conf, q: Conf
    ) -> Iterator[tuple[Trajectory] | None]:
        return self._motion("pick", q0, b, p, g, pre, q)

    def plan_place_motion(
        self, q0: Conf, b: str, p: Pose, g: Grasp, pre: Conf, q: Conf
    ) -> Iterator[tuple[Trajectory] | None]:
        return self._motion("place", q0, b, p, g, pre, q)

    def test_cfree_traj(self, t: Trajectory, o: str, po: Pose) -> bool:
        """The transit / transfer segment of ``t`` keeps clear of ``o`` at ``po`` (the approach and
        retreat are ``test_cfree_kin``'s)."""
        key = (t, o, po)
        hit = self._traj_cache.get(key)
        if hit is not None:
            return hit
        self.counts["traj_tests"] += 1
        cc = self.checker
        ok = True
        for seg in t.segments:
            if seg.holding == o or seg.kind in ("approach", "retreat"):
                continue
            if seg._swept is None:
                seg._swept = cc.sweep(seg.path, seg.held, OBJECT_RESOLUTION)
            if not cc.swept_object_free(seg._swept, o, po, ARM_MARGIN, HELD_MARGIN):
                ok = False
                break
        self._traj_cache[key] = ok
        return ok

    def test_cfree_kin(
        self, b: str, p: Pose, g: Grasp, pre: Conf, q: Conf, o: str, po: Pose
    ) -> bool:
        """The straight approach / retreat between ``pre`` and ``q``, with the empty hand and with
        ``b`` held, keeps clear of ``o`` at ``po`` (the held block may touch, not penetrate, its
        support while it is lowered or lifted)."""
        if o == b:
            return True
        key = (b, g, pre, q, o, po)
        hit = self._kin_cache.get(key)
        if hit is not None:
            return hit
        self.counts["kin_tests"] += 1
        cc = self.checker
        skey = (b, g, pre, q)
        sweeps = self._kin_sweeps.get(skey)
        if sweeps is None:
            sweeps = cc.sweep_pair([pre.array, q.array], Held(b, g.pose), OBJECT_RESOLUTION)
            self._kin_sweeps[skey] = sweeps
        empty, held = sweeps
        ok = cc.swept_object_free(empty, o, po, ARM_MARGIN, HELD_MARGIN) and cc.swept_object_free(
            held, o, po, ARM_MARGIN, -CONTACT_TOL
        )
        self._kin_cache[key] = ok
        return ok

    def test_cfree_pose(self, b: str, p: Pose, o: str, po: Pose) -> bool:
        if b == o:
            return True
        key = (b, p, o, po)
        hit = self._pose_cache.get(key)
        if hit is not None:
            return hit
        self.counts["pose_tests"] += 1
        w = self.world
        w.set_pose(b, p)
        w.set_pose(o, po)
        ok = not pb.getClosestPoints(
            w.blocks[b].body, w.blocks[o].body, POSE_MARGIN, physicsClientId=w.client
        )
        self._pose_cache[key] = ok
        return ok

    def stream_map(self) -> StreamMap:
        return {
            "sample-grasp": from_gen_fn(self.sample_grasp),
            "inverse-kinematics": from_gen_fn(self.inverse_kinematics),
            "sample-table-place": from_gen_fn(self.sample_table_place),
            "sample-block-place": from_gen_fn(self.sample_block_place),
            "plan-pick-motion": from_gen_fn(self.plan_pick_motion),
            "plan-place-motion": from_gen_fn(self.plan_place_motion),
            "test-cfree-traj": from_test(self.test_cfree_traj),
            "test-cfree-kin": from_test(self.test_cfree_kin),
            "test-cfree-pose": from_test(self.test_cfree_pose),
        }
