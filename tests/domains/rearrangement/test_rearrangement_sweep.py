"""The fast paths of the collision checks give the straightforward paths' answers: the numpy
kinematics and box bounds of ``armbounds``, the lazily read swept boxes, the shared arm boxes
of ``sweep_pair``, and the batched fixed-obstacle queries."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from lazytamp.domains.rearrangement.collision import (
    ARM_MARGIN,
    HELD_MARGIN,
    SWEEP_SLACK,
    CollisionChecker,
    Held,
    SweptPath,
    densify,
    interpolate,
)
from lazytamp.domains.rearrangement.kinematics import solve_ik
from lazytamp.domains.rearrangement.scene import START_CONF, Pose, World
from lazytamp.domains.rearrangement.streams import hand_pose, top_grasp

B1 = Pose.from_xyz_yaw(0.55, 0.05, 0.3475, 0.3)


@pytest.fixture(scope="module")
def world() -> World:
    return World(
        {
            "blocks": [
                {"name": "b1", "kind": "block", "pose": [0.55, 0.05, 0.3475, 0.3]},
                {"name": "b2", "kind": "block", "pose": [0.5, -0.15, 0.3475, 0.0]},
                {"name": "k1", "kind": "blocker", "pose": [0.0, 0.55, 0.375, 0.0]},
            ]
        }
    )


@pytest.fixture(scope="module")
def checker(world: World) -> CollisionChecker:
    return CollisionChecker(world)


@pytest.fixture(scope="module")
def held(world: World) -> Held:
    return Held("b1", top_grasp(world.blocks["b1"].size, 1).pose)


def _grasp_conf(world: World, held: Held, dz: float = 0.0) -> np.ndarray:
    g = top_grasp(world.blocks["b1"].size, 1)
    target = Pose((B1.pos[0], B1.pos[1], B1.pos[2] + dz), B1.quat)
    q = solve_ik(world, hand_pose(target, g), np.random.default_rng(0))
    assert q is not None
    return q


def test_kinematics_match_pybullet(world: World, checker: CollisionChecker) -> None:
    bounds = checker._arm_bounds()
    qs = np.random.default_rng(5).uniform(world.lower, world.upper, (100, 7))
    frames = bounds.frames(qs)
    worst = 0.0
    for n, q in enumerate(qs):
        world.set_conf(q)
        for i, link in enumerate(bounds.links):
            if link < 0:
                continue
            ls = pb.getLinkState(world.robot, link, computeForwardKinematics=1)
            worst = max(worst, float(np.abs(np.array(ls[4]) - frames[n, i, :3, 3]).max()))
    assert worst < 1e-5


def test_link_and_held_boxes_lie_inside_their_bounds(
    world: World, checker: CollisionChecker, held: Held
) -> None:
    rng = np.random.default_rng(7)
    for _ in range(5):
        path = list(rng.uniform(world.lower, world.upper, (3, 7)))
        swept = checker.sweep(path, held, 0.05)
        bound_lo, bound_hi = swept.boxes.bound_lo, swept.boxes.bound_hi
        lo, hi = swept.lo, swept.hi  # every box read from pybullet
        assert lo.shape == bound_lo.shape == (len(swept.confs), 14, 3)
        assert np.all(bound_lo <= lo) and np.all(hi <= bound_hi)
        # and the bounds are tight: within 1 mm of the boxes (the fitted model holds)
        assert float(np.max(lo[:, 1:] - bound_lo[:, 1:])) < 1e-3


def _eager_swept_object_free(
    checker: CollisionChecker, swept: SweptPath, obj: str, pose: Pose
) -> bool:
    """The straightforward test: every box read, exact checks where a box comes near the
    object and at the midpoints next to those confs."""
    confs = swept.confs
    boxes = checker._read_boxes(confs, swept.held)[:, : swept.width]
    olo, ohi = checker.object_aabb(obj, pose)
    m = max(ARM_MARGIN, HELD_MARGIN) + SWEEP_SLACK
    overlap = np.any(
        np.all(boxes[:, :, 0] <= ohi + m, axis=2) & np.all(boxes[:, :, 1] >= olo - m, axis=2),
        axis=1,
    )
    checks: list[np.ndarray] = []
    for i in np.nonzero(overlap)[0]:
        checks.append(confs[i])
        checks += [(confs[j] + confs[j + 1]) / 2 for j in (i - 1, i) if 0 <= j < len(confs) - 1]
    return not any(checker.object_collision(q, obj, pose, swept.held) for q in checks)


def test_lazy_swept_test_agrees_with_reading_every_box(
    world: World, checker: CollisionChecker, held: Held
) -> None:
    q_grasp = _grasp_conf(world, held)
    rng = np.random.default_rng(11)
    start = np.array(START_CONF)
    verdicts = []
    for h in (None, held):
        for end in (q_grasp, rng.uniform(world.lower, world.upper) * 0.6):
            swept = checker.sweep([start, end], h, 0.02)
            far = Pose.from_xyz_yaw(-0.6, -0.6, 0.35, 0.0)  # behind the arm
            assert checker.swept_object_free(swept, "b2", far)
            assert _eager_swept_object_free(checker, swept, "b2", far)
            assert not swept.boxes.known.any()  # no box near it: none read
            world.set_conf(end)
            tip = np.array(world.ee_pose().pos)
            # object poses around the path's end, some in the way and some clear of it
            for _ in range(12):
                pos = tip + rng.uniform(-0.25, 0.25, 3)
                pose = Pose.from_xyz_yaw(*pos, rng.uniform(0, 6.28))
                lazy = checker.swept_object_free(swept, "b2", pose)
                assert lazy == _eager_swept_object_free(checker, swept, "b2", pose)
                verdicts.append(lazy)
    assert True in verdicts and False in verdicts


def test_sweep_pair_shares_the_arm_boxes(
    world: World, checker: CollisionChecker, held: Held
) -> None:
    line = [np.array(START_CONF), _grasp_conf(world, held, 0.07)]
    empty, with_block = checker.sweep_pair(line, held, 0.02)
    alone_empty = checker.sweep(line, None, 0.02)
    alone_held = checker.sweep(line, held, 0.02)
    assert empty.held is None and with_block.held == held
    np.testing.assert_array_equal(empty.lo, alone_empty.lo)
    np.testing.assert_array_equal(empty.hi, alone_empty.hi)
    np.testing.assert_array_equal(with_block.lo, alone_held.lo)
    np.testing.assert_array_equal(with_block.hi, alone_held.hi)


def test_batched_fixed_checks_agree_with_one_at_a_time(
    world: World, checker: CollisionChecker, held: Held
) -> None:
    # lowering the held block into the table: free, then only the held block collides
    line = interpolate(_grasp_conf(world, held, 0.02), _grasp_conf(world, held, -0.02), 0.002)
    rng = np.random.default_rng(2)
    confs = np.concatenate([line, rng.uniform(world.lower, world.upper, (40, 7))])
    single = [(checker.fixed_collision(q), checker.fixed_collision(q, held)) for q in confs]
    before = checker.checks
    batched = [checker.fixed_collisions(q, held) for q in confs]
    assert batched == single
    # counted as the checks of ``fixed_collision(q) or fixed_collision(q, held)``
    assert checker.checks - before == sum(1 if arm else 2 for arm, _ in single)
    assert {(False, False), (False, True), (True, True)} <= set(single)
    for h in (None, held):
        for a in range(0, len(confs) - 5, 5):
            part = confs[a : a + 5]
            expected = not any(checker.fixed_collision(q, h) for q in part)
            assert checker.confs_fixed_free(part, h) == expected
    path = [confs[0], confs[len(line) - 1]]
    assert checker.path_fixed_free(path, held, 0.002) == (
        not any(checker.fixed_collision(q, held) for q in densify(path, 0.002))
    )


def test_bounds_follow_the_fingers(world: World, checker: CollisionChecker) -> None:
    """The fingers count as fixed links in the bounds: when they move, the bounds are read
    again and still hold the finger boxes."""
    before = checker._arm_bounds()
    try:
        for j in (9, 10):
            pb.resetJointState(world.robot, j, 0.0, physicsClientId=world.client)
        after = checker._arm_bounds()
        assert after is not before
        qs = np.random.default_rng(4).uniform(world.lower, world.upper, (4, 7))
        swept = checker.sweep(list(qs), None, 0.1)
        assert np.all(swept.boxes.bound_lo <= swept.lo) and np.all(swept.hi <= swept.boxes.bound_hi)
    finally:
        for j in (9, 10):
            pb.resetJointState(world.robot, j, 0.04, physicsClientId=world.client)
    assert checker._arm_bounds() is not before  # read once more at the open fingers
