"""Streams on known configurations: reachable block, unreachable block, blocked grasp, placements,
per-object tests."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from lazytamp.domains.rearrangement.collision import densify
from lazytamp.domains.rearrangement.kinematics import fk
from lazytamp.domains.rearrangement.scene import START_CONF, Pose, World
from lazytamp.domains.rearrangement.streams import (
    Conf,
    RearrangementStreams,
    hand_pose,
    top_grasp,
)

CUBE_Z = 0.325 + 0.0225
BLOCKER_Z = 0.325 + 0.05
K1 = Pose.from_xyz_yaw(0.0, 0.55, BLOCKER_Z, 0.0)


def scene(blocks: list[tuple[str, str, float, float]], tables: list[dict] | None = None) -> dict:
    out = []
    for name, kind, x, y in blocks:
        out.append(
            {
                "name": name,
                "kind": kind,
                "pose": [x, y, CUBE_Z if kind == "block" else BLOCKER_Z, 0.0],
            }
        )
    return {"blocks": out, **({"tables": tables} if tables else {})}


def first(gen, n: int = 8):  # noqa: ANN001, ANN201
    for _ in range(n):
        out = next(gen)
        if out is not None:
            return out
    return None


@pytest.fixture(scope="module")
def open_scene() -> RearrangementStreams:
    return RearrangementStreams(
        World(scene([("b1", "block", 0.55, 0.0), ("k1", "blocker", 0.0, 0.55)])), seed=0
    )


def test_grasps_are_four_top_yaws(open_scene: RearrangementStreams) -> None:
    gen = open_scene.sample_grasp("b1")
    ks = sorted(next(gen)[0].k for _ in range(4))
    assert ks == [0, 1, 2, 3]
    g = top_grasp((0.045, 0.045, 0.045), 0)
    # the grasp target's z axis points down onto the block's top face
    hp = hand_pose(Pose((0.5, 0.0, CUBE_Z)), g)
    assert hp.pos[2] == pytest.approx(CUBE_Z + 0.0225 - 0.015, abs=1e-6)
    assert hp.distance(Pose(hp.pos, (1.0, 0.0, 0.0, 0.0)))[1] < 1e-6


def test_ik_on_reachable_block_verified_by_fk(open_scene: RearrangementStreams) -> None:
    s = open_scene
    p = s.world.get_pose("b1")
    g = next(s.sample_grasp("b1"))[0]
    out = first(s.inverse_kinematics("b1", p, g))
    assert out is not None
    pre, q = out
    dp, da = fk(s.world, q.q).distance(hand_pose(p, g))
    assert dp < 1e-3 and da < 1e-2
    pre_pose = fk(s.world, pre.q)
    # pre-grasp backs off along the approach axis (straight up for a top grasp)
    assert 0.0099 <= pre_pose.pos[2] - hand_pose(p, g).pos[2] <= 0.0701
    assert math.dist(pre_pose.pos[:2], hand_pose(p, g).pos[:2]) < 1e-3


def test_ik_on_unreachable_block_fails() -> None:
    far = [{"name": "red", "center": [1.3, 0.0]}]
    s = RearrangementStreams(World(scene([("b1", "block", 1.3, 0.0)], far)), seed=0)
    p = s.world.get_pose("b1")
    for k in range(4):
        gen = s.inverse_kinematics("b1", p, top_grasp((0.045,) * 3, k))
        assert all(next(gen) is None for _ in range(3))


def test_blocked_grasp_fails_the_per_object_test() -> None:
    # b1 boxed in by four blockers 1 mm beyond the spacing of the fingers: every top grasp's
    # fingers hit a blocker, so each pick trajectory fails the test against some blocker
    d = 0.058
    blocks = [("b1", "block", 0.55, 0.0)] + [
        (f"k{i}", "blocker", 0.55 + dx, dy)
        for i, (dx, dy) in enumerate([(d, 0), (-d, 0), (0, d), (0, -d)])
    ]
    s = RearrangementStreams(World(scene(blocks)), seed=0)
    p = s.world.get_pose("b1")
    poses = [s.world.get_pose(f"k{i}") for i in range(4)]
    q0 = Conf(tuple(START_CONF))
    for k in range(4):
        g = top_grasp((0.045,) * 3, k)
        out = first(s.inverse_kinematics("b1", p, g))
        assert out is not None  # the arm alone reaches it
        # the grasp itself is blocked: the approach / retreat test fails against some blocker
        kin_free = [s.test_cfree_kin("b1", p, g, *out, f"k{i}", poses[i]) for i in range(4)]
        assert not all(kin_free)
    # and without the blockers the same kind of pick passes every test
    s2 = RearrangementStreams(
        World(scene([("b1", "block", 0.55, 0.0), ("k0", "blocker", 0.0, 0.55)])), 0
    )
    g = top_grasp((0.045,) * 3, 0)
    out = first(s2.inverse_kinematics("b1", p, g))
    traj = first(s2.plan_pick_motion(q0, "b1", p, g, *out))
    assert s2.test_cfree_kin("b1", p, g, *out, "k0", K1)
    assert s2.test_cfree_traj(traj[0], "k0", K1)
    # a blocker right next to the block, in line with the fingers, blocks that grasp
    s2.world.set_conf(out[1].q)
    gt = s2.world.ee_pose()
    rot = np.array(pb.getMatrixFromQuaternion(gt.quat)).reshape(3, 3)
    beside = np.array(p.pos) + 0.058 * rot[:, 1]  # the fingers open along the target's y axis
    near = Pose.from_xyz_yaw(beside[0], beside[1], BLOCKER_Z, 0.0)
    assert not s2.test_cfree_kin("b1", p, g, *out, "k0", near)


def test_pick_trajectory_segments(open_scene: RearrangementStreams) -> None:
    s = open_scene
    p = s.world.get_pose("b1")
    g = next(s.sample_grasp("b1"))[0]
    pre, q = first(s.inverse_kinematics("b1", p, g))
    (traj,) = first(s.plan_pick_motion(Conf(tuple(START_CONF)), "b1", p, g, pre, q))
    kinds = [seg.kind for seg in traj.segments]
    assert kinds == ["transit", "approach", "retreat"]
    assert np.allclose(traj.segments[0].path[0], START_CONF)
    for a, b in zip(traj.segments, traj.segments[1:], strict=False):
        assert np.allclose(a.path[-1], b.path[0])
    assert traj.segments[2].holding == "b1"
    for qq in densify(traj.segments[0].path, 0.01):
        assert not s.checker.fixed_collision(qq)
    # a blocker put right on the transit path makes the per-object test fail
    mid = traj.segments[0].path[len(traj.segments[0].path) // 2]
    s.world.set_conf(mid)
    on_path = Pose(s.world.ee_pose().pos)
    assert not s.test_cfree_traj(traj, "k1", on_path)
    assert s.test_cfree_traj(traj, "k1", K1)  # where it stands in the scene


def test_placements(open_scene: RearrangementStreams) -> None:
    s = open_scene
    gen = s.sample_table_place("b1", "green")
    for _ in range(20):
        (p,) = next(gen)
        assert -0.375 <= p.pos[0] <= 0.375 and 0.4 <= p.pos[1] <= 0.8
        assert math.hypot(p.pos[0], p.pos[1]) <= 0.7
        assert p.pos[2] == pytest.approx(0.325 + 0.0225, abs=1e-3)
    lp = Pose.from_xyz_yaw(0.5, 0.1, CUBE_Z, 0.3)
    (p,) = next(s.sample_block_place("b1", "k1", lp))
    assert p.pos[:2] == pytest.approx(lp.pos[:2])
    assert p.pos[2] == pytest.approx(CUBE_Z + 0.0225 + 0.05, abs=1e-3)
    assert list(s.sample_block_place("b1", "b1", lp)) == []


def test_cfree_pose(open_scene: RearrangementStreams) -> None:
    s = open_scene
    a = Pose.from_xyz_yaw(0.5, 0.0, CUBE_Z, 0.0)
    assert not s.test_cfree_pose("b1", a, "k1", Pose.from_xyz_yaw(0.52, 0.0, BLOCKER_Z, 0.3))
    assert s.test_cfree_pose("b1", a, "k1", Pose.from_xyz_yaw(0.6, 0.0, BLOCKER_Z, 0.0))


def test_samplers_are_deterministic_per_seed() -> None:
    def run(seed: int) -> list[tuple[float, ...]]:
        s = RearrangementStreams(World(scene([("b1", "block", 0.55, 0.0)])), seed=seed)
        p = s.world.get_pose("b1")
        g = next(s.sample_grasp("b1"))[0]
        place = next(s.sample_table_place("b1", "blue"))[0]
        pre, q = first(s.inverse_kinematics("b1", p, g))
        return [(float(g.k),), place.pos, pre.q, q.q]

    assert run(3) == run(3)
    assert run(3) != run(4)
