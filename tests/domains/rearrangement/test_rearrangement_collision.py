"""Collision checks: fixed obstacles, one object at a pose, the held block; >= 10,000 checks/s."""

from __future__ import annotations

import time

import numpy as np
import pytest

from lazytamp.domains.rearrangement.collision import CollisionChecker, Held, densify
from lazytamp.domains.rearrangement.kinematics import solve_ik
from lazytamp.domains.rearrangement.scene import NOMINAL_CONF, START_CONF, Pose, World
from lazytamp.domains.rearrangement.streams import hand_pose, top_grasp

B1 = Pose.from_xyz_yaw(0.55, 0.05, 0.3475, 0.0)


@pytest.fixture(scope="module")
def world() -> World:
    return World(
        {
            "blocks": [
                {"name": "b1", "kind": "block", "pose": [0.55, 0.05, 0.3475, 0.0]},
                {"name": "k1", "kind": "blocker", "pose": [0.0, 0.55, 0.375, 0.0]},
            ]
        }
    )


@pytest.fixture(scope="module")
def checker(world: World) -> CollisionChecker:
    return CollisionChecker(world)


def test_fixed_obstacles(checker: CollisionChecker) -> None:
    assert not checker.fixed_collision(START_CONF)
    assert checker.fixed_collision(NOMINAL_CONF)  # hand inside the red table


def test_arm_vs_one_object(world: World, checker: CollisionChecker) -> None:
    g = top_grasp(world.blocks["b1"].size, 0)
    q = solve_ik(world, hand_pose(B1, g), np.random.default_rng(0))
    assert q is not None
    assert not checker.object_collision(q, "b1", B1, arm_margin=0.002)  # fingers around it
    # the same block 3 cm higher: the palm is inside it
    assert checker.object_collision(q, "b1", Pose((B1.pos[0], B1.pos[1], B1.pos[2] + 0.03)))
    assert not checker.object_collision(q, "k1", world.get_pose("k1"))


def test_held_block(world: World, checker: CollisionChecker) -> None:
    g = top_grasp(world.blocks["b1"].size, 1)
    q = solve_ik(world, hand_pose(B1, g), np.random.default_rng(0))
    assert q is not None
    held = Held("b1", g.pose)
    assert not checker.fixed_collision(q, held)  # resting on the table: touching only
    low = hand_pose(Pose((B1.pos[0], B1.pos[1], B1.pos[2] - 0.01)), g)
    q_low = solve_ik(world, low, np.random.default_rng(0), seed_conf=q)
    assert q_low is not None
    assert not checker.fixed_collision(q_low)  # the empty hand is still clear of the table
    assert checker.fixed_collision(q_low, held)  # but the held block is 1 cm into it
    # held block vs another object placed where the held block is
    here = world.ee_pose().multiply(g.pose)
    assert checker.object_collision(
        q_low, "k1", Pose((here.pos[0], here.pos[1] + 0.03, 0.37)), held, arm_margin=0.0
    )


def test_swept_prefilter_agrees_with_exact(world: World, checker: CollisionChecker) -> None:
    rng = np.random.default_rng(3)
    path = [np.array(START_CONF), rng.uniform(world.lower, world.upper) * 0.5]
    swept = checker.sweep(path, None, 0.02)
    for pose in (world.get_pose("k1"), Pose((0.3, 0.0, 0.5)), Pose((0.1, 0.1, 0.9))):
        exact = all(not checker.object_collision(q, "k1", pose) for q in densify(path, 0.02))
        assert checker.swept_object_free(swept, "k1", pose) == exact


def test_full_arm_checks_per_second(world: World, checker: CollisionChecker) -> None:
    qs = np.random.default_rng(0).uniform(world.lower, world.upper, (3000, 7))
    best = 0.0
    # CPU time, the best of 7 rounds: the machine's other processes do not count, and on a
    # shared host one round's rate varies by up to 1.8x (10,000 to 18,500 checks/s measured)
    for _ in range(7):
        t = time.process_time()
        for q in qs:
            checker.fixed_collision(q)
        best = max(best, len(qs) / max(time.process_time() - t, 1e-9))
    print(f"full-arm checks per CPU second: {best:.0f}")
    assert best >= 10_000
