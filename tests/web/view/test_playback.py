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


# ---------------------------------------------------------------- read back from the viser scene


def handle_joints(robot: Any) -> dict[str, float]:
    """Each revolute / prismatic joint's value as the viser scene holds it: recovered from the
    pose of the joint's frame node (the joint's origin times its motion), not from the URDF's
    kinematic state.  Reads ``ViserUrdf``'s frame handles (it offers no public list)."""
    from viser import transforms as tf

    out = {}
    for joint, frame in zip(robot._joint_map_values, robot._joint_frames, strict=True):
        if joint.type not in ("revolute", "continuous", "prismatic"):
            continue  # fixed joints
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin)
        axis = np.asarray(joint.axis, dtype=float)
        axis /= np.linalg.norm(axis)
        if joint.type in ("revolute", "continuous"):
            rq = origin[:3, :3].T @ tf.SO3(np.asarray(frame.wxyz, dtype=float)).as_matrix()
            sin = 0.5 * axis @ [rq[2, 1] - rq[1, 2], rq[0, 2] - rq[2, 0], rq[1, 0] - rq[0, 1]]
            cos = (np.trace(rq) - 1) / 2
            out[joint.name] = float(np.arctan2(sin, cos))
        elif joint.type == "prismatic":
            d = origin[:3, :3].T @ (np.asarray(frame.position, dtype=float) - origin[:3, 3])
            out[joint.name] = float(axis @ d)
    return out


def scene_arm(handles: Any, robot: str = "panda") -> tuple[list[float], float]:
    """The robot's arm joints (in its actuated order) and its first finger, from the scene."""
    urdf = handles.robots[robot]
    values = handle_joints(urdf)
    names = urdf.get_actuated_joint_names()
    return [values[n] for n in names[:7]], values[names[7]]


@pytest.fixture(scope="module")
def drawn(server: Any, solved: Any) -> Any:
    from lazytamp.web.view.scene import build_scene

    checked, _ = solved
    handles = build_scene(server, PLUGIN.draw(checked), root="/playback_test")
    yield handles
    handles.remove()


def test_the_scene_shows_the_interpolated_conf_and_the_held_block(
    server: Any, solved: Any, drawn: Any
) -> None:
    from lazytamp.web.view.playback import plan_playback

    checked, solution = solved
    times, confs = _knots(solution, PLUGIN.plan_motion(checked, solution).speed)
    drawing = PLUGIN.draw(checked)
    playback = plan_playback(server.gui, drawn, drawing, PLUGIN, checked, solution)
    block = solution["actions"][0]["args"][0]
    grasp = Pose.from_list(solution["actions"][0]["grasp"])
    try:
        moved_block = False
        rng = np.random.default_rng(1)
        for t in [0.0, *rng.uniform(0, times[-1], 25), times[-1]]:
            frame = playback.seek(float(t))
            expected = [float(np.interp(t, times, confs[:, j])) for j in range(7)]
            arm, finger = scene_arm(drawn)
            assert arm == pytest.approx(expected, abs=1e-6), t
            assert finger == pytest.approx(frame.fingers[0], abs=1e-6)
            if frame.held == block:  # the block hangs from the hand at the grasp
                pos, _ = PLUGIN.held_pose(checked, "panda", expected, grasp)
                assert tuple(drawn.nodes[block].position) == pytest.approx(pos, abs=1e-6)
                assert finger < FINGER_OPEN
                moved_block = True
        assert moved_block
        start = drawing.body(block).position
        playback.seek(0.0)
        assert tuple(drawn.nodes[block].position) == pytest.approx(start, abs=1e-9)
    finally:
        playback.remove()


def test_steps_land_on_action_boundaries_in_the_scene(server: Any, solved: Any, drawn: Any) -> None:
    from lazytamp.web.view.playback import plan_playback

    checked, solution = solved
    playback = plan_playback(server.gui, drawn, PLUGIN.draw(checked), PLUGIN, checked, solution)
    firsts = [a["segments"][0]["path"][0] for a in solution["actions"]]
    lasts = [a["segments"][-1]["path"][-1] for a in solution["actions"]]
    try:
        for i in range(1, len(firsts)):
            playback.step(1)
            assert scene_arm(drawn)[0] == pytest.approx(firsts[i], abs=1e-6), i
        playback.step(1)  # past the last action: the plan's end
        assert scene_arm(drawn)[0] == pytest.approx(lasts[-1], abs=1e-6)
        for i in reversed(range(len(firsts))):
            playback.step(-1)
            assert scene_arm(drawn)[0] == pytest.approx(firsts[i], abs=1e-6), i
        assert playback.t == 0.0
    finally:
        playback.remove()


def test_a_plan_without_motion_or_playback_hooks_is_refused(server: Any, solved: Any) -> None:
    from lazytamp.domains.pickplace2d.plugin import PLUGIN as PLUGIN2D
    from lazytamp.web.view.playback import PlaybackUnavailable, plan_playback

    checked, solution = solved
    with pytest.raises(PlaybackUnavailable, match="x"):  # names the bad field
        plan_playback(server.gui, Recorder(), PLUGIN.draw(checked), PLUGIN, checked, {"x": 1})
    doc = PLUGIN2D.generate("growing", "test", 1, 0)[0]
    checked2d = PLUGIN2D.check(doc)
    with pytest.raises(PlaybackUnavailable, match="playback"):
        plan_playback(server.gui, Recorder(), PLUGIN2D.draw(checked2d), PLUGIN2D, checked2d, {})


# ---------------------------------------------------------------- the view server offers it


class _Client:
    """A stand-in for one viser client that draws into the view server's shared scene."""

    def __init__(self, server: Any, client_id: int) -> None:
        self.server, self.client_id = server, client_id

    @property
    def scene(self) -> Any:
        return self.server.scene

    @property
    def gui(self) -> Any:
        return self.server.gui


def _folders(server: Any, label: str) -> int:
    """How many GUI folders labelled ``label`` the server's panel holds."""
    containers = server.gui._container_handle_from_uuid.values()
    return sum(getattr(h, "label", None) == label for h in containers)


def _wait(predicate: Any, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return bool(predicate())


def test_a_run_tab_offers_playback_once_the_run_is_solved(tmp_path: Any, solved: Any) -> None:
    from lazytamp.db import queries
    from lazytamp.db.connection import Database
    from lazytamp.web.view.server import DatabaseSource, ViewServer

    checked, solution = solved
    db = Database(tmp_path / "view.db")
    with db.write() as conn:
        pid = queries.insert_problem(conn, checked.document.model_dump(mode="json"))
        _, (solved_run, failed_run) = queries.create_batch(conn, [(pid, "{}", 0)] * 2, 60.0)
        queries.claim_next_run(conn)
    view = ViewServer(DatabaseSource(db))
    try:
        tab = view._view_of(_Client(view.server, 101))  # type: ignore[arg-type]  # a stand-in
        view.show(tab, "run", solved_run)  # running: no playback yet
        time.sleep(0.3)
        assert tab.playback is None and tab.next_poll is not None
        from lazytamp.web.view.ghost import UrdfGhostArm

        assert isinstance(tab.ghost_arm, UrdfGhostArm)  # the live view's translucent Panda
        with db.write() as conn:
            queries.finish_run(conn, solved_run, status="solved", message="ok", plan=solution)
        assert _wait(lambda: tab.playback is not None), tab.note_text()
        assert tab.next_poll is None  # it stops looking
        assert tab.ghost_arm.shown is None  # the live view's ghost arm makes way
        frame = tab.playback.seek(tab.playback.timeline.duration / 2)
        assert scene_arm(tab.handles)[0] == pytest.approx(frame.arm, abs=1e-6)
        # opened on a finished run: at once; a failed run offers none
        other = view._view_of(_Client(view.server, 102))  # type: ignore[arg-type]  # a stand-in
        view.show(other, "run", solved_run)
        assert _wait(lambda: other.playback is not None)
        with db.write() as conn:
            queries.claim_next_run(conn)
            queries.finish_run(conn, failed_run, status="failed", message="no")
        folders = _folders(view.server, "Live run")
        view.show(other, "run", failed_run)
        assert other.playback is None  # the old one went with the old scene
        assert _folders(view.server, "Live run") == folders  # and so did its live view
        assert _folders(view.server, "Playback") == 1  # the first tab's
        assert _wait(lambda: other.next_poll is None) and other.playback is None
    finally:
        view.stop()
        db.close()


def test_a_problem_shown_with_a_plan_offers_playback(solved: Any) -> None:
    from lazytamp.server.commands.view import PROBLEM_ID, FileSource
    from lazytamp.web.view.server import ViewServer

    checked, solution = solved
    document = checked.document.model_dump(mode="json")
    view = ViewServer(FileSource(document), plans={PROBLEM_ID: solution})
    try:
        tab = view._view_of(_Client(view.server, 103))  # type: ignore[arg-type]  # a stand-in
        view.show(tab, "problem", PROBLEM_ID)
        assert tab.playback is not None
        assert len(tab.playback.timeline.labels) == len(solution["actions"])
        tab.playback.step(1)
        first = solution["actions"][1]["segments"][0]["path"][0]
        assert scene_arm(tab.handles)[0] == pytest.approx(first, abs=1e-6)
    finally:
        view.stop()
