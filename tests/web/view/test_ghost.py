"""The live view's ghost arm (web/view/ghost.py): a translucent copy of the Panda that a
replayed run's newest IK conf poses (read back from the viser scene), made once and reused
(shown, hidden, shown again with no new nodes), and the live view still keeps within 1 s of a
10,000-events-per-second stream with it.  A real viser server, no browser."""

from __future__ import annotations

import time
from typing import Any

import pytest

from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.web.view.ghost import GHOST_ARM_OPACITY, UrdfGhostArm
from lazytamp.web.view.live import GHOST_ARM_INTERVAL, LiveView
from tests.web.view.conftest import Recorded
from tests.web.view.test_live import _replay, feed_and_flush
from tests.web.view.test_playback import handle_joints


def _nodes(server: Any, root: str) -> set[str]:
    return {n for n in server.scene._handle_from_node_name if n.startswith(root + "/")}


def _arm_joints(arm: UrdfGhostArm) -> list[float]:
    urdf = arm.robots["panda"]
    values = handle_joints(urdf)
    return [values[n] for n in urdf.get_actuated_joint_names()[:7]]


def _settle(view: LiveView) -> None:
    """One flush after the ghost arm's interval: it then shows the newest conf."""
    time.sleep(GHOST_ARM_INTERVAL + 0.05)
    view.flush()


def test_the_newest_ik_conf_poses_a_translucent_panda(server: Any, clutter_run: Recorded) -> None:
    checked, rows = clutter_run.checked, clutter_run.rows
    drawing = PLUGIN.draw(checked)
    arm = UrdfGhostArm(server, drawing, root="/ghost_test")
    view = LiveView(server.scene, server.gui, drawing, PLUGIN, checked, ghost_arm=arm)
    try:
        _replay(view, rows)
        _settle(view)
        start = max(i for i, r in enumerate(rows) if r["kind"] == "refinement_started")
        iks = [
            r["outputs"][1]
            for r in rows[start:]
            if r["kind"] == "stream_evaluated" and r["stream"] == "inverse-kinematics"
            if r["outputs"]
        ]
        assert arm.shown == "panda" and arm.frames["panda"].visible
        assert _arm_joints(arm) == pytest.approx(iks[-1], abs=1e-6)
        meshes = arm.robots["panda"]._meshes  # ViserUrdf offers no public list
        assert len(meshes) > 10 and all(m.opacity == GHOST_ARM_OPACITY for m in meshes)
        made = _nodes(server, "/ghost_test")
        view.feed([{"kind": "refinement_started", "t": rows[-1]["t"] + 1, "skeleton_id": 9}])
        view.flush()
        assert arm.shown is None and not arm.frames["panda"].visible
        _replay(view, rows[start:])  # shown again: the same copy, no new nodes
        _settle(view)
        assert arm.frames["panda"].visible and _nodes(server, "/ghost_test") == made
        assert _arm_joints(arm) == pytest.approx(iks[-1], abs=1e-6)
    finally:
        view.remove()
        arm.remove()
    assert _nodes(server, "/ghost_test") == set()


@pytest.mark.slow
@pytest.mark.timeout(60)
def test_with_the_ghost_arm_the_live_view_keeps_up(server: Any, clutter_run: Recorded) -> None:
    checked, rows = clutter_run.checked, clutter_run.rows
    drawing = PLUGIN.draw(checked)
    arm = UrdfGhostArm(server, drawing, root="/ghost_throttle")
    view = LiveView(server.scene, server.gui, drawing, PLUGIN, checked, ghost_arm=arm)
    rate, seconds = 10_000, 3.0
    shows = 0
    show = arm.show

    def counted(robot: str, joints: Any) -> None:
        nonlocal shows
        shows += 1
        show(robot, joints)

    arm.show = counted  # type: ignore[method-assign]  # counts the joint updates
    try:
        run = feed_and_flush(view, rows, rate, seconds)
        assert run.fed >= 0.9 * rate * seconds
        assert run.lags and max(run.lags) < 1.0, f"max lag {max(run.lags):.3f} s"
        assert 0 < shows <= run.flushes  # one joint update per flush at most
        assert len(arm.robots) == 1
    finally:
        view.remove()
        arm.remove()
