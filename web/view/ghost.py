"""The live view's ghost arm: a translucent copy of a drawing's robot at the newest sampled
configuration (an IK solution for a grasp: the paper's "Skeleton Refinement" samples it while
it grounds a pick or a place).

``UrdfGhostArm`` implements the live view's ``GhostArm`` (``lazytamp.web.view.live``): the first
``show`` of a robot draws one translucent copy of its URDF (``viser.extras.ViserUrdf`` with a
colour and opacity for every mesh) standing where the drawing puts the robot; later calls only
set its joints and make it visible, ``hide`` hides it.  So a run that samples thousands of
confs costs one model upload per tab and one joint update per live-view flush at most.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

from lazytamp.domains.hooks import Body, Drawing
from lazytamp.web.view.scene import _URDF_LOCK, full_configuration, load_urdf, to_wxyz

GHOST_ARM_COLOR = (0.45, 0.65, 1.0)
GHOST_ARM_OPACITY = 0.35
ROOT = "/live/ghost_arm"


class UrdfGhostArm:
    """Translucent copies of ``drawing``'s URDF robots in ``target``'s scene (a viser server or
    client), each made once and reused."""

    def __init__(self, target: Any, drawing: Drawing, root: str = ROOT) -> None:
        self.target = target
        self.root = root
        self._bodies: dict[str, Body] = {
            b.name: b for b in drawing.bodies if b.shape == "urdf" and b.path is not None
        }
        self.frames: dict[str, Any] = {}  # robot -> the node its copy hangs from
        self.robots: dict[str, Any] = {}  # robot -> its ViserUrdf
        self.shown: str | None = None  # the robot whose copy is visible
        self.joints: tuple[float, ...] = ()  # what it shows
        self._making = threading.Lock()  # held while copies are made (``prepare``)

    def prepare(self) -> None:
        """Make every robot's copy now (hidden): uploading a translucent URDF to a tab takes
        about a second, which ``show`` on the live view's timer thread must not wait for.  The
        server calls this on a thread of its own when a tab starts following a run."""
        with self._making:
            for robot in self._bodies:
                if robot not in self.robots and self._make(robot) is not None:
                    self.frames[robot].visible = False

    def show(self, robot: str, joints: Sequence[float]) -> None:
        """Show ``robot``'s copy at ``joints`` (its arm's; the rest at their upper limit); a
        robot the drawing has no URDF for is ignored, and so is a call while ``prepare`` is
        still making the copies (a later call shows the newest conf)."""
        urdf = self.robots.get(robot)
        if urdf is None:
            if not self._making.acquire(blocking=False):
                return
            try:
                urdf = self.robots.get(robot) or self._make(robot)
            finally:
                self._making.release()
        if urdf is None:
            return
        if self.shown is not None and self.shown != robot:
            self.frames[self.shown].visible = False
        with _URDF_LOCK:
            urdf.update_cfg(full_configuration(urdf, joints))
        self.frames[robot].visible = True
        self.shown, self.joints = robot, tuple(float(q) for q in joints)

    def hide(self) -> None:
        if self.shown is not None:
            self.frames[self.shown].visible = False
            self.shown = None

    def remove(self) -> None:
        with self._making:  # a copy being made by ``prepare`` is removed too
            self._remove()

    def _remove(self) -> None:
        for frame in self.frames.values():
            frame.remove()
        self.frames.clear()
        self.robots.clear()
        self.shown = None

    def _make(self, robot: str) -> Any:
        from viser.extras import ViserUrdf

        body = self._bodies.get(robot)
        if body is None or body.path is None:
            return None
        path = f"{self.root}/{robot}"
        self.frames[robot] = self.target.scene.add_frame(
            path, show_axes=False, position=body.position, wxyz=to_wxyz(body.orientation)
        )
        urdf = load_urdf(body.path)
        with _URDF_LOCK:
            self.robots[robot] = ViserUrdf(
                self.target,
                urdf_or_path=urdf,
                root_node_name=path,
                mesh_color_override=(*GHOST_ARM_COLOR, GHOST_ARM_OPACITY),
            )
        return self.robots[robot]
