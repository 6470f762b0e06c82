"""Motion: lifted paths and RRT-Connect with shortcutting, collision-free at 0.01 rad."""

from __future__ import annotations

import numpy as np
import pytest

from lazytamp.domains.rearrangement.collision import CollisionChecker, Held, densify
from lazytamp.domains.rearrangement.kinematics import solve_ik
from lazytamp.domains.rearrangement.motion import lifted_path, plan_motion, rrt_connect, shortcut
from lazytamp.domains.rearrangement.scene import START_CONF, Pose, World
from lazytamp.domains.rearrangement.streams import hand_pose, top_grasp


@pytest.fixture(scope="module")
def checker() -> CollisionChecker:
    return CollisionChecker(World(None))


def grasp_conf(cc: CollisionChecker, x: float, y: float) -> np.ndarray:
    g = top_grasp((0.045, 0.045, 0.045), 0)
    q = solve_ik(cc.world, hand_pose(Pose((x, y, 0.3475)), g), np.random.default_rng(0))
    assert q is not None and not cc.fixed_collision(q)
    return q


def assert_free(cc: CollisionChecker, path: list[np.ndarray], held: Held | None = None) -> None:
    for q in densify(path, 0.01):
        assert cc.world.within_limits(q)
        assert not cc.fixed_collision(q, held)


def test_rrt_connect_red_to_blue_table(checker: CollisionChecker) -> None:
    rng = np.random.default_rng(0)
    q1, q2 = grasp_conf(checker, 0.55, 0.1), grasp_conf(checker, -0.55, -0.1)
    path = rrt_connect(checker, q1, q2, None, rng)
    assert path is not None
    assert np.allclose(path[0], q1) and np.allclose(path[-1], q2)
    short = shortcut(checker, path, None, rng)
    assert len(short) <= len(path)
    assert_free(checker, short)


def test_rrt_fails_into_collision(checker: CollisionChecker) -> None:
    q_bad = np.array([0.0, 0.55, 0.0, -1.45, 0.0, 1.58, 0.0])  # inside the red table
    assert rrt_connect(checker, np.array(START_CONF), q_bad, None, np.random.default_rng(0)) is None


def test_lifted_and_planned_paths_are_free(checker: CollisionChecker) -> None:
    q1, q2 = grasp_conf(checker, 0.5, 0.0), grasp_conf(checker, 0.0, 0.5)
    lifted = lifted_path(checker, q1, q2, None)
    assert lifted is not None and len(lifted) >= 3
    assert_free(checker, lifted)
    checker.world.set_conf(lifted[1])
    assert checker.world.ee_pose().pos[2] > 0.5  # it went up first
    held = Held("x", top_grasp((0.045, 0.045, 0.045), 0).pose)
    checker.world.add_block("x", "block", (0.045, 0.045, 0.045), Pose((0, 0, -5)))
    for attempt in (0, 1, 2):
        path = plan_motion(checker, q1, q2, held, np.random.default_rng(attempt), attempt=attempt)
        assert path is not None
        assert np.allclose(path[0], q1) and np.allclose(path[-1], q2)
        assert_free(checker, path, held)
