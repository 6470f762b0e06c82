"""Playback of a solved plan in the 3-D view: the joint trajectories of LAZY's refined skeleton
(paper, Algorithm 1's output: every stream of the skeleton bound, motions included) at real
speed, with play / pause, a time slider and steps to the next / previous action.

``Timeline`` turns the domain's ``PlanMotion`` (the plugin's ``plan_motion`` hook) into time:
each edge between two waypoints lasts ``max |dq| / speed`` (the fastest joint moves at
``speed`` rad/s, linear in joint space), and a change of the gripper is a pause of
``GRIPPER_SECONDS`` in which the fingers move.  A held body follows the hand (the plugin's
``held_pose``: forward kinematics and the grasp) and stays where the hand lets it go.
``Playback`` drives a target with the methods of the scene's handles (``set_robot_joints``,
``set_pose``) from a GUI panel; it runs its own thread while playing (GUI callbacks run on a
thread pool: state is guarded by a lock).  ``plan_playback`` builds one for a domain's solved
plan (``PlaybackUnavailable`` saying why not: no playback hook, a malformed or motionless plan).  Poses are the Drawing's: z-up, metres, quaternions
``(x, y, z, w)``; a robot's joints are its arm joints followed by its fingers.
"""

from __future__ import annotations

import bisect
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from lazytamp.domains.hooks import Drawing, Quat, Vec3
from lazytamp.domains.registry import CheckedDocument, DomainPlugin, PlanError, UnsupportedHook
from lazytamp.domains.view import PlanMotion

GRIPPER_SECONDS = 0.3  # a gripper opening or closing
FPS = 30.0  # frames a second while playing

HeldPose = Callable[[str, Sequence[float], Any], tuple[Vec3, Quat]]  # robot, joints, grasp


class PlaybackTarget(Protocol):
    """What playback moves: the scene's robot joints and body poses."""

    def set_robot_joints(self, name: str, joints: Sequence[float]) -> None: ...

    def set_pose(self, name: str, position: Vec3, orientation: Quat) -> None: ...


@dataclass(frozen=True)
class Edge:
    """From ``t0`` to ``t1`` the robot moves linearly from ``q0`` to ``q1`` (arm) and from
    ``f0`` to ``f1`` (fingers), holding ``held`` with ``grasp``, in action ``action``."""

    t0: float
    t1: float
    q0: tuple[float, ...]
    q1: tuple[float, ...]
    f0: tuple[float, ...]
    f1: tuple[float, ...]
    robot: str
    held: str | None
    grasp: Any
    action: int


@dataclass(frozen=True)
class Frame:
    """The scene at time ``t``: the robot's joints (arm, then fingers) and the pose of every
    body the plan has moved so far (held or let go)."""

    t: float
    action: int
    robot: str
    arm: tuple[float, ...]
    fingers: tuple[float, ...]
    held: str | None
    poses: dict[str, tuple[Vec3, Quat]]

    @property
    def joints(self) -> tuple[float, ...]:
        return self.arm + self.fingers


def _lerp(a: Sequence[float], b: Sequence[float], s: float) -> tuple[float, ...]:
    return tuple(x + (y - x) * s for x, y in zip(a, b, strict=True))


class Timeline:
    """A plan's motion in time (see the module's docstring)."""

    def __init__(self, motion: PlanMotion, held_pose: HeldPose) -> None:
        self.labels = [label for label, _ in motion.actions]
        self.edges: list[Edge] = []
        self.action_starts: list[float] = []
        self._held_pose = held_pose
        self._releases: list[tuple[float, str, tuple[Vec3, Quat]]] = []
        self._build(motion)
        self._t0s = [e.t0 for e in self.edges]
        self.duration = self.edges[-1].t1 if self.edges else 0.0

    def _build(self, motion: PlanMotion) -> None:
        t = 0.0
        fingers: tuple[float, ...] | None = None
        last: Edge | None = None
        for index, (_, segments) in enumerate(motion.actions):
            self.action_starts.append(t)
            for seg in segments:
                if not seg.path:
                    continue
                if fingers is not None and seg.fingers != fingers and last is not None:
                    q = seg.path[0]
                    last = self._add(
                        Edge(
                            t,
                            t + GRIPPER_SECONDS,
                            q,
                            q,
                            fingers,
                            seg.fingers,
                            seg.robot,
                            last.held,
                            last.grasp,
                            index,
                        )
                    )
                    t = last.t1
                fingers = seg.fingers
                for a, b in zip(seg.path, seg.path[1:], strict=False):
                    dt = max((abs(y - x) for x, y in zip(a, b, strict=True)), default=0.0)
                    dt /= motion.speed
                    if dt <= 0:
                        continue
                    last = self._add(
                        Edge(
                            t, t + dt, a, b, fingers, fingers, seg.robot, seg.held, seg.grasp, index
                        )
                    )
                    t = last.t1
        if last is not None and last.held is not None:
            self._release(last)

    def _add(self, edge: Edge) -> Edge:
        prev = self.edges[-1] if self.edges else None
        if prev is not None and prev.held is not None and prev.held != edge.held:
            self._release(prev)
        self.edges.append(edge)
        return edge

    def _release(self, edge: Edge) -> None:
        """``edge.held`` stays where ``edge`` leaves it."""
        assert edge.held is not None
        pose = self._held_pose(edge.robot, edge.q1, edge.grasp)
        self._releases.append((edge.t1, edge.held, pose))

    @property
    def moved(self) -> list[str]:
        """Every body the plan moves."""
        return list(dict.fromkeys(b for _, b, _ in self._releases))

    def frame(self, t: float) -> Frame:
        """The scene at time ``t`` (clamped to the plan)."""
        if not self.edges:
            raise ValueError("an empty plan has no frames")
        t = min(max(t, 0.0), self.duration)
        i = max(0, bisect.bisect_right(self._t0s, t) - 1)
        e = self.edges[i]
        s = (t - e.t0) / (e.t1 - e.t0) if e.t1 > e.t0 else 1.0
        s = min(max(s, 0.0), 1.0)
        arm, fingers = _lerp(e.q0, e.q1, s), _lerp(e.f0, e.f1, s)
        poses = {b: pose for t1, b, pose in self._releases if t1 <= t and t1 <= e.t0}
        if e.held is not None:
            poses[e.held] = self._held_pose(e.robot, arm, e.grasp)
        return Frame(t, e.action, e.robot, arm, fingers, e.held, poses)

    def action_at(self, t: float) -> int:
        return max(0, bisect.bisect_right(self.action_starts, t) - 1)


class Playback:
    """Plays a ``Timeline`` on ``target`` with a GUI panel (play / pause, time slider, steps)."""

    def __init__(
        self,
        gui_api: Any,
        target: PlaybackTarget,
        drawing: Drawing,
        timeline: Timeline,
        *,
        order: float | None = None,
    ) -> None:
        self.target = target
        self.timeline = timeline
        self._initial = {
            b.name: (b.position, b.orientation) for b in drawing.bodies if b.name in timeline.moved
        }
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.t = 0.0
        self.playing = False
        self.frame: Frame | None = None
        self._setting_slider = False
        self.folder = gui_api.add_folder("Playback", order=order)  # order: its place in the panel
        with self.folder:
            self.play_button = gui_api.add_button("Play")
            self.slider = gui_api.add_slider(
                "time (s)",
                min=0.0,
                max=max(math.ceil(timeline.duration * 100) / 100, 0.01),  # a whole step
                step=0.01,
                initial_value=0.0,
            )
            self.prev_button = gui_api.add_button("Previous action")
            self.next_button = gui_api.add_button("Next action")
            self.label = gui_api.add_markdown("")
        self.play_button.on_click(lambda _: self.toggle())
        self.prev_button.on_click(lambda _: self.step(-1))
        self.next_button.on_click(lambda _: self.step(1))
        self.slider.on_update(lambda event: self._slider_moved(event.client_id))
        self.seek(0.0)

    def _slider_moved(self, client_id: int | None) -> None:
        value = float(self.slider.value)
        if client_id is None or self._setting_slider or abs(value - round(self.t, 2)) < 0.006:
            return  # our own update (viser calls back on assignment, with no client)
        self.pause()
        self.seek(value)

    def seek(self, t: float) -> Frame:
        """Show the plan at time ``t``."""
        with self._lock:
            frame = self.timeline.frame(t)
            self.t, self.frame = frame.t, frame
            self.target.set_robot_joints(frame.robot, frame.joints)
            for name, (pos, quat) in self._initial.items():
                pos, quat = frame.poses.get(name, (pos, quat))
                self.target.set_pose(name, pos, quat)
            self._setting_slider = True
            try:
                self.slider.value = round(frame.t, 2)
            finally:
                self._setting_slider = False
            label = self.timeline.labels[frame.action] if self.timeline.labels else ""
            self.label.content = f"action {frame.action + 1}/{len(self.timeline.labels)}: {label}"
            return frame

    def step(self, direction: int) -> Frame:
        """Jump to the start of the next (``direction`` > 0) or previous action."""
        self.pause()
        starts = self.timeline.action_starts
        with self._lock:
            i = self.timeline.action_at(self.t)
            if direction > 0:
                t = starts[i + 1] if i + 1 < len(starts) else self.timeline.duration
            elif self.t - starts[i] > 1e-3 or i == 0:
                t = starts[i]
            else:
                t = starts[i - 1]
            return self.seek(t)

    def toggle(self) -> None:
        if self.playing:
            self.pause()
        else:
            self.play()

    def play(self) -> None:
        """Play from the current time at real speed (from the start when at the end)."""
        with self._lock:
            if self.playing:
                return
            if self.t >= self.timeline.duration:
                self.seek(0.0)
            self.playing = True
            self.play_button.label = "Pause"
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, daemon=True, name="playback")
            self._thread.start()

    def pause(self) -> None:
        self._stop.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join()
        with self._lock:
            self._thread = None
            self.playing = False
            self.play_button.label = "Play"

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(1.0 / FPS):
            now = time.monotonic()
            with self._lock:
                self.seek(self.t + (now - last))
                at_end = self.t >= self.timeline.duration
            last = now
            if at_end:
                with self._lock:
                    self.playing = False
                    self.play_button.label = "Play"
                return

    def remove(self) -> None:
        self.pause()
        self.folder.remove()


class PlaybackUnavailable(ValueError):
    """Why a plan cannot play back: its domain has no playback hooks, or the plan is malformed
    or has no motion."""


def plan_playback(
    gui_api: Any,
    target: PlaybackTarget,
    drawing: Drawing,
    plugin: DomainPlugin[Any],
    checked: CheckedDocument[Any],
    plan: Any,
    *,
    order: float | None = None,
) -> Playback:
    """The playback of ``plan`` (the plan document of ``checked``'s problem) on ``target``,
    with its panel in ``gui_api`` (at ``order`` among the panel's items: viser's smallest
    first); ``PlaybackUnavailable`` when there is none to offer."""
    try:
        motion = plugin.plan_motion(checked, plan)
    except (UnsupportedHook, PlanError) as exc:
        raise PlaybackUnavailable(str(exc)) from exc
    timeline = Timeline(motion, lambda robot, q, grasp: plugin.held_pose(checked, robot, q, grasp))
    if not timeline.edges:
        raise PlaybackUnavailable("the plan has no motion")
    return Playback(gui_api, target, drawing, timeline, order=order)
