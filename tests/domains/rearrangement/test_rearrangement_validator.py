"""Replay validator: a valid pick-and-place plan built here (pybullet IK + straight joint lines) is
accepted; corrupted copies are rejected with the right violation."""

from __future__ import annotations

import copy
import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pybullet as pb
import pybullet_data
import pytest

from lazytamp.domains.rearrangement.constants import (
    GRASP_TARGET_LINK,
    JOINT_LOWER,
    JOINT_UPPER,
    NOMINAL_CONF,
    PANDA_URDF,
    START_CONF,
)
from lazytamp.domains.rearrangement.document import Block, RearrangementScene, make_document
from lazytamp.domains.rearrangement.plan_format import PlanDocument
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.domains.rearrangement.validator import validate
from lazytamp.server.cli import main

DOWN = (1.0, 0.0, 0.0, 0.0)  # grasp-target z axis pointing down (rotation of pi about x)
GRASP = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # block centre at the grasp target, hand pointing down


class _IK:
    """The test's own IK: plain pybullet IK reset-and-solve from the nominal posture."""

    def __init__(self) -> None:
        self.cid = pb.connect(pb.DIRECT)
        self.robot = pb.loadURDF(
            os.path.join(pybullet_data.getDataPath(), PANDA_URDF),
            useFixedBase=True,
            physicsClientId=self.cid,
        )

    def solve(self, pos: tuple[float, float, float], quat: tuple[float, ...]) -> list[float]:
        c = self.cid
        for j, v in enumerate(NOMINAL_CONF):
            pb.resetJointState(self.robot, j, v, physicsClientId=c)
        for _ in range(5):
            q = pb.calculateInverseKinematics(
                self.robot,
                GRASP_TARGET_LINK,
                pos,
                quat,
                maxNumIterations=200,
                residualThreshold=1e-6,
                physicsClientId=c,
            )[:7]
            for j, v in enumerate(q):
                pb.resetJointState(self.robot, j, v, physicsClientId=c)
        got = pb.getLinkState(
            self.robot, GRASP_TARGET_LINK, computeForwardKinematics=True, physicsClientId=c
        )[4]
        assert math.dist(got, pos) < 1e-4, "test IK did not converge"
        assert all(lo <= v <= hi for v, lo, hi in zip(q, JOINT_LOWER, JOINT_UPPER, strict=True))
        return list(q)

    def close(self) -> None:
        pb.disconnect(self.cid)


def _line(a: list[float], b: list[float], n: int = 8) -> list[list[float]]:
    a_, b_ = np.asarray(a), np.asarray(b)
    return [list(a_ + (b_ - a_) * k / n) for k in range(n + 1)]


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _hand(
    pos: tuple[float, float, float], yaw: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The grasp-target pose holding a block at ``pos`` / ``yaw`` with ``GRASP``."""
    _, q = pb.multiplyTransforms((0, 0, 0), _yaw_quat(yaw), (0, 0, 0), DOWN)
    return pos, q


IN_TABLE: list[float] = []
PLACE_LOW: list[float] = []
START = (0.5, 0.15, 0.325 + 0.0225)
GOAL = (0.0, 0.5, 0.325 + 0.0225)


def _problem(x1: tuple[float, float] = (0.55, -0.2)):
    scene = RearrangementScene(
        blocks=[
            Block(name="b1", pose=(*START, 0.3)),
            Block(name="x1", kind="blocker", pose=(*x1, 0.325 + 0.05, 0.0)),
        ]
    )
    return make_document(scene, [["on", "b1", "green"]], name="pp")


@pytest.fixture(scope="module")
def valid_plan() -> dict:
    ik = _IK()
    try:
        up = 0.07
        high = 0.20
        g_pos, g_q = _hand(START, 0.3)
        q_grasp = ik.solve(g_pos, g_q)
        q_pre = ik.solve((START[0], START[1], START[2] + up), g_q)
        q_high = ik.solve((START[0], START[1], START[2] + high), g_q)
        p_pos, p_q = _hand(GOAL, 1.0)
        q_place = ik.solve(p_pos, p_q)
        q_ppre = ik.solve((GOAL[0], GOAL[1], GOAL[2] + up), p_q)
        q_phigh = ik.solve((GOAL[0], GOAL[1], GOAL[2] + high), p_q)
        # a conf whose fingers are 3 cm inside the red table (for the corruption test)
        IN_TABLE[:] = ik.solve((0.45, -0.1, 0.325 - 0.03), DOWN)
        # the place's grasp conf 2 cm lower: the held block would be pushed into the green table
        PLACE_LOW[:] = ik.solve((GOAL[0], GOAL[1], GOAL[2] - 0.02), p_q)
    finally:
        ik.close()
    start = list(START_CONF)
    pick = {
        "name": "pick",
        "args": ["b1", "red"],
        "pose": [*START, *_yaw_quat(0.3)],
        "grasp": GRASP,
        "segments": [
            {
                "kind": "transit",
                "holding": None,
                "gripper": "open",
                "path": _line(start, q_high)[:-1] + _line(q_high, q_pre),
            },
            {"kind": "approach", "holding": None, "gripper": "open", "path": _line(q_pre, q_grasp)},
            {
                "kind": "retreat",
                "holding": "b1",
                "gripper": "closed",
                "path": _line(q_grasp, q_pre),
            },
        ],
        "bindings": {},
    }
    place = {
        "name": "place",
        "args": ["b1", "green"],
        "pose": [*GOAL, *_yaw_quat(1.0)],
        "grasp": GRASP,
        "segments": [
            {
                "kind": "transfer",
                "holding": "b1",
                "gripper": "closed",
                "path": _line(q_pre, q_high)[:-1]
                + _line(q_high, q_phigh, 20)[:-1]
                + _line(q_phigh, q_ppre),
            },
            {
                "kind": "approach",
                "holding": "b1",
                "gripper": "closed",
                "path": _line(q_ppre, q_place),
            },
            {"kind": "retreat", "holding": None, "gripper": "open", "path": _line(q_place, q_ppre)},
        ],
        "bindings": {},
    }
    return {"domain": "rearrangement", "problem": "pp", "actions": [pick, place], "stats": {}}


def _check(plan: dict, **problem):
    return validate(PLUGIN.check(_problem(**problem)), PlanDocument.model_validate(plan))


def test_valid_plan_is_accepted(valid_plan):
    res = _check(valid_plan)
    assert res.valid, res.violation
    assert res.violation is None
    assert res.checks > 100  # fine interpolation, not only the waypoints


def test_waypoint_in_table_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    seg = plan["actions"][0]["segments"][0]["path"]  # the pick's transit
    k = len(seg) // 2
    seg[k] = list(IN_TABLE)
    res = _check(plan)
    assert not res.valid
    assert res.action == 0
    assert res.violation.startswith("action 0 (pick b1 red), segment 0 (transit), ")
    assert "collides with table red" in res.violation, res.violation
    assert "arm link panda_" in res.violation


def test_joint_past_limit_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    seg = plan["actions"][0]["segments"][0]["path"]
    seg[3] = list(seg[3])
    seg[3][3] = 0.2  # joint 4's upper limit is 0
    res = _check(plan)
    assert not res.valid
    assert res.action == 0
    assert "waypoint 3: joint 3 = 0.2000 is outside its limits" in res.violation


def test_release_in_mid_air_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    place = plan["actions"][1]
    # release at the pre-place conf, 7 cm up: drop the approach and retreat from there
    transfer = place["segments"][0]
    q_pre = transfer["path"][-1]
    place["segments"] = [
        transfer,
        {"kind": "retreat", "holding": None, "gripper": "open", "path": [q_pre]},
    ]
    place["pose"] = [GOAL[0], GOAL[1], GOAL[2] + 0.07, *place["pose"][3:]]
    res = _check(plan)
    assert not res.valid
    assert res.action == 1
    assert "released in mid-air" in res.violation, res.violation


def test_goal_not_reached_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    plan["actions"] = plan["actions"][:1]  # pick only: b1 ends in the hand
    res = _check(plan)
    assert not res.valid
    assert res.action is None
    assert "goal ['on', 'b1', 'green'] not satisfied" in res.violation


def test_discontinuous_segments_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    seg = plan["actions"][0]["segments"][1]["path"]
    seg[0] = [v + 0.05 for v in seg[0]]
    res = _check(plan)
    assert not res.valid and "segments must join" in res.violation


def test_inconsistent_grasp_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    plan["actions"][0]["grasp"] = [0.0, 0.0, 0.03, 1.0, 0.0, 0.0, 0.0]
    res = _check(plan)
    assert not res.valid and "grasp inconsistent" in res.violation


def test_cli_exit_codes(valid_plan, tmp_path, capsys):
    prob = tmp_path / "p.json"
    prob.write_text(_problem().model_dump_json())
    good = tmp_path / "good.json"
    good.write_text(json.dumps(valid_plan))
    bad = copy.deepcopy(valid_plan)
    bad["actions"] = bad["actions"][:1]
    badf = tmp_path / "bad.json"
    badf.write_text(json.dumps(bad))
    malformed = tmp_path / "m.json"
    malformed.write_text('{"actions": [{"name": "fly"}]}')

    def run(*args: str) -> SimpleNamespace:
        code = main(["validate", *args])
        out = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out.out, stderr=out.err)

    r = run(str(prob), str(good))
    assert r.returncode == 0, r.stdout + r.stderr
    # the output of `lazytamp solve --json` carries the plan as its "solution"
    wrapped = tmp_path / "solved.json"
    wrapped.write_text(json.dumps({"status": "solved", "stats": {}, "solution": valid_plan}))
    assert run(str(prob), str(wrapped)).returncode == 0
    wrapped.write_text(json.dumps({"status": "deadline", "solution": None}))
    r = run(str(prob), str(wrapped))
    assert r.returncode == 2 and "holds no plan" in r.stderr, r.stderr
    r = run(str(prob), str(badf))
    assert r.returncode == 1 and "not satisfied" in r.stdout + r.stderr
    r = run(str(prob), str(malformed))
    assert r.returncode == 2 and "actions[0].name" in r.stderr, r.stderr
    r = run(str(prob), str(tmp_path / "missing.json"))
    assert r.returncode == 2 and "missing.json" in r.stderr
    (tmp_path / "broken.json").write_text('{"domain": ')
    r = run(str(tmp_path / "broken.json"), str(good))
    assert r.returncode == 2 and "broken.json:1:" in r.stderr, r.stderr


def test_held_block_pushed_into_support_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    place = plan["actions"][1]
    q_ppre = place["segments"][1]["path"][0]
    place["segments"][1]["path"] = _line(q_ppre, PLACE_LOW)
    place["segments"][2]["path"] = _line(PLACE_LOW, q_ppre)
    res = _check(plan)
    assert not res.valid and res.action == 1
    assert "segment 1 (approach)" in res.violation
    assert "held block b1 collides with table green" in res.violation, res.violation


def test_blocked_grasp_rejected(valid_plan):
    # a blocker (10 cm tall) right next to b1, on the fingers' axis: the open fingers come down
    # into it (already before the pre-grasp conf, 7 cm above b1)
    axis = (math.sin(0.3), -math.cos(0.3))
    x1 = (START[0] + 0.065 * axis[0], START[1] + 0.065 * axis[1])
    res = _check(valid_plan, x1=x1)
    assert not res.valid and res.action == 0
    assert res.violation.startswith("action 0 (pick b1 red), segment 0 (transit)")
    assert "finger collides with block x1" in res.violation, res.violation
    # the same blocker off the fingers' axis does not obstruct this grasp
    x1 = (START[0] - 0.07 * axis[1], START[1] + 0.07 * axis[0])
    assert _check(valid_plan, x1=x1).valid


def test_pick_from_wrong_support_rejected(valid_plan):
    plan = copy.deepcopy(valid_plan)
    plan["actions"][0]["args"] = ["b1", "blue"]
    res = _check(plan)
    assert not res.valid and "b1 rests on red, not on blue" in res.violation
