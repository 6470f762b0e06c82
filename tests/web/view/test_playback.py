"""Playback of a solved run's plan (web/view/playback.py): at time t the arm is at the plan's
interpolated conf (within 1e-6), the held block moves with the hand and ends where the plan puts
it, the gripper opens and closes, the steps and the slider move the time, play advances it.
A real viser server for the GUI, no browser."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from lazytamp.domains.hooks import Quat, Vec3
from lazytamp.domains.rearrangement.constants import FINGER_OPEN
from lazytamp.domains.rearrangement.kinematics import fk
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.domains.rearrangement.scene import Pose, World
from lazytamp.web.view.playback import GRIPPER_SECONDS, Playback, Timeline
from tests.web.view.conftest import Recorded


class Recorder:
    """A playback target that remembers the last joints and poses it was given."""

    def __init__(self) -> None:
        self.joints: dict[str, tuple[float, ...]] = {}
        self.poses: dict[str, tuple[Vec3, Quat]] = {}

    def set_robot_joints(self, name: str, joints: Sequence[float]) -> None:
        self.joints[name] = tuple(joints)

    def set_pose(self, name: str, position: Vec3, orientation: Quat) -> None:
        self.poses[name] = (position, orientation)


@pytest.fixture(scope="module")
def solved(clutter_run: Recorded) -> tuple[Any, dict[str, Any]]:
    return clutter_run.checked, clutter_run.solution


def _knots(solution: dict[str, Any], speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and arm confs of the plan's waypoints, from the plan JSON: an edge lasts
    max |dq| / speed, a gripper change GRIPPER_SECONDS."""
    times, confs = [0.0], [solution["actions"][0]["segments"][0]["path"][0]]
    gripper = None
    for action in solution["actions"]:
        for seg in action["segments"]:
            if gripper is not None and seg["gripper"] != gripper:
                times.append(times[-1] + GRIPPER_SECONDS)
                confs.append(confs[-1])
            gripper = seg["gripper"]
            for q in seg["path"][1:]:
                dt = float(np.max(np.abs(np.subtract(q, confs[-1])))) / speed
                if dt > 0:
                    times.append(times[-1] + dt)
                    confs.append(q)
    return np.array(times), np.array(confs)


def _timeline(checked: Any, solution: dict[str, Any]) -> Timeline:
    motion = PLUGIN.plan_motion(checked, solution)
    return Timeline(motion, lambda robot, q, g: PLUGIN.held_pose(checked, robot, q, g))


def test_playback_at_t_sets_the_arm_to_the_interpolated_conf(server: Any, solved: Any) -> None:
    checked, solution = solved
    timeline = _timeline(checked, solution)
    times, confs = _knots(solution, PLUGIN.plan_motion(checked, solution).speed)
    assert timeline.duration == pytest.approx(times[-1], abs=1e-9)
    target = Recorder()
    playback = Playback(server.gui, target, PLUGIN.draw(checked), timeline)
    try:
        rng = np.random.default_rng(0)
        for t in [0.0, *rng.uniform(0, times[-1], 40), *times[1:-1], times[-1]]:
            playback.seek(float(t))
            expected = [np.interp(t, times, confs[:, j]) for j in range(7)]
            assert target.joints["panda"][:7] == pytest.approx(expected, abs=1e-6), t
            assert len(target.joints["panda"]) == 8  # and the fingers
    finally:
        playback.remove()


def test_the_held_block_moves_with_the_hand_and_stays_where_placed(
    server: Any, solved: Any
) -> None:
    checked, solution = solved
    timeline = _timeline(checked, solution)
    target = Recorder()
    drawing = PLUGIN.draw(checked)
    playback = Playback(server.gui, target, drawing, timeline)
    world = World()
    try:
        first = solution["actions"][0]["args"][0]
        start = drawing.body(first)
        playback.seek(0.0)
        assert target.poses[first][0] == pytest.approx(start.position)
        assert target.joints["panda"][7] == pytest.approx(FINGER_OPEN)
        held = [e for e in timeline.edges if e.held == first and e.q0 != e.q1]
        mid = (held[0].t0 + held[0].t1) / 2
        frame = playback.seek(mid)
        hand = fk(world, frame.arm)
        grasp = Pose.from_list(solution["actions"][0]["grasp"])
        block = hand.multiply(grasp)
        assert target.poses[first][0] == pytest.approx(block.pos, abs=1e-6)
        assert target.joints["panda"][7] < FINGER_OPEN  # closed on the block
        playback.seek(timeline.duration)
        placed = [a for a in solution["actions"] if a["args"][0] == first][-1]["pose"]
        assert target.poses[first][0] == pytest.approx(placed[:3], abs=2e-3)
        assert target.joints["panda"][7] == pytest.approx(FINGER_OPEN)
    finally:
        world.close()
        playback.remove()


def test_steps_slider_and_play_move_the_time(server: Any, solved: Any) -> None:
    checked, solution = solved
    timeline = _timeline(checked, solution)
    playback = Playback(server.gui, Recorder(), PLUGIN.draw(checked), timeline)
    try:
        starts = timeline.action_starts
        assert len(starts) == len(solution["actions"])
        for i in range(1, len(starts)):
            assert playback.step(1).t == pytest.approx(starts[i])
            assert playback.label.content.startswith(f"action {i + 1}/")
        assert playback.step(1).t == pytest.approx(timeline.duration)
        assert playback.step(-1).t == pytest.approx(starts[-1])
        assert playback.step(-1).t == pytest.approx(starts[-2])
        playback.seek(0.0)
        playback.play()
        time.sleep(0.5)
        playback.pause()
        assert 0.2 < playback.t < 1.5
        assert playback.slider.value == pytest.approx(playback.t, abs=0.01)
    finally:
        playback.remove()
