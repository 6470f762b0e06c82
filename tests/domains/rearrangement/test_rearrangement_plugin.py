"""The rearrangement DomainPlugin: documents in, PDDLStream problems out, plans as documents."""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import os

import pybullet as pb
import pytest

from lazytamp.domains.hooks import NODE_FEATURES
from lazytamp.domains.rearrangement.document import DocumentError
from lazytamp.domains.rearrangement.plan_format import load_plan
from lazytamp.domains.rearrangement.plugin import PLUGIN, pddl
from lazytamp.domains.rearrangement.scene import Pose
from lazytamp.domains.rearrangement.streams import Conf
from lazytamp.domains.registry import ProblemDocument, get_domain
from lazytamp.domains.solve import solve_document
from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.structs import BoundAction, LazyConfig, LazyResult

CUBE_Z = 0.325 + 0.0225


def doc(goal: list[list[str]] | None = None) -> ProblemDocument:
    return ProblemDocument(
        domain="rearrangement",
        name="two",
        scene={
            "blocks": [
                {"name": "b1", "pose": [0.55, 0.0, CUBE_Z, 0.0]},
                {"name": "b2", "pose": [0.55, 0.0, CUBE_Z + 0.045, 0.5]},
                {"name": "x1", "kind": "blocker", "pose": [0.0, 0.55, 0.375, 0.0]},
            ]
        },
        goal=goal or [["on", "b2", "green"]],
    )


def test_registered() -> None:
    assert get_domain("rearrangement") is PLUGIN
    assert set(PLUGIN.families) == {"random", "clutter", "stacking", "sorting", "distractors"}


def test_pddl_files_parse() -> None:
    domain, streams = pddl()
    assert {a.name for a in domain.actions} == {"pick", "place", "stack", "unstack"}
    assert {s.name for s in streams.streams} >= {
        "sample-grasp",
        "inverse-kinematics",
        "sample-table-place",
        "sample-block-place",
        "plan-pick-motion",
        "plan-place-motion",
        "test-cfree-traj",
        "test-cfree-pose",
    }
    assert not (domain.fluent_predicates & streams.certified_predicates)


def test_build_initial_state() -> None:
    problem = PLUGIN.build(PLUGIN.check(doc()), seed=0)
    init = problem.init
    assert Atom("on", ("b1", "red")) in init
    assert Atom("on", ("b2", "b1")) in init
    assert Atom("clear", ("b2",)) in init and Atom("clear", ("b1",)) not in init
    assert Atom("atpose", ("b1", "p_b1")) in init and Atom("handempty", ()) in init
    assert Atom("atconf", ("q_init",)) in init
    assert isinstance(problem.value("p_b2"), Pose)
    assert problem.value("p_b2").yaw == pytest.approx(0.5)
    assert isinstance(problem.value("q_init"), Conf)
    assert set(problem.stream_map) == {s.name for s in problem.streams.streams}
    # refinement defers exactly the streams that plan a trajectory (motion planning)
    planners = {
        s.name for s in problem.streams.streams if any(a.predicate == "traj" for a in s.certified)
    }
    assert problem.deferred == planners == {"plan-pick-motion", "plan-place-motion"}


def test_bad_document_names_the_field() -> None:
    bad = doc()
    bad.scene["blocks"][0]["pose"] = [0.55, 0.0, 0.9, 0.0]
    with pytest.raises(DocumentError, match=r"scene\.blocks\[0\]\.pose"):
        PLUGIN.check(bad)
    with pytest.raises(DocumentError, match=r"goal\[0\]"):
        PLUGIN.check(doc([["on", "b9", "red"]]))


def test_solution_to_json_is_a_plan_document() -> None:
    d = PLUGIN.check(doc())
    problem, s = PLUGIN.build_streams(d, seed=0)
    p = problem.value("p_b2")
    g = next(s.sample_grasp("b2"))[0]
    gen = s.inverse_kinematics("b2", p, g)
    out = next(x for x in (next(gen) for _ in range(10)) if x is not None)
    mgen = s.plan_pick_motion(problem.value("q_init"), "b2", p, g, *out)
    (traj,) = next(x for x in (next(mgen) for _ in range(10)) if x is not None)
    step = BoundAction(
        "unstack",
        ("b2", "p_b2", "b1", "#o1", "q_init", "#o2", "#o3", "#o4"),
        {
            "?b": "b2",
            "?p": p,
            "?s": "b1",
            "?g": g,
            "?q0": problem.value("q_init"),
            "?pre": out[0],
            "?q": out[1],
            "?t": traj,
        },
    )
    plan = PLUGIN.solution_to_json(d, LazyResult("solved", [step]))
    parsed = load_plan(plan)
    a = parsed.actions[0]
    assert a.name == "unstack" and a.args == ("b2", "b1")
    assert [seg.kind for seg in a.segments] == ["transit", "approach", "retreat"]
    assert a.segments[2].holding == "b2" and a.segments[2].gripper == "closed"
    assert list(a.pose) == pytest.approx(p.to_list())


def test_drawing_describes_the_scene_as_plain_data() -> None:
    checked = PLUGIN.check(doc([["on", "b2", "green"], ["on", "x1", "b1"]]))
    drawing = PLUGIN.draw(checked)
    json.dumps(dataclasses.asdict(drawing))
    robot = drawing.body("panda")
    assert robot.shape == "urdf" and robot.path is not None and os.path.exists(robot.path)
    assert robot.joints == tuple(checked.scene.arm.conf)
    assert [b.name for b in drawing.bodies if b.kind == "table"] == checked.scene.table_names
    green = drawing.body("green")
    assert green.position == pytest.approx((0.0, 0.6, 0.325 - 0.0125))
    assert green.size == pytest.approx((0.40, 0.75, 0.025))
    assert green.orientation == pytest.approx(
        (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))
    )
    b2 = drawing.body("b2")
    assert b2.position == pytest.approx((0.55, 0.0, CUBE_Z + 0.045)) and b2.kind == "block"
    assert b2.orientation == pytest.approx((0.0, 0.0, math.sin(0.25), math.cos(0.25)))
    assert drawing.body("x1").size == pytest.approx((0.045, 0.045, 0.10))
    on_table, on_block = drawing.goals
    assert (on_table.body, on_table.target) == ("b2", "green")
    assert on_table.position == pytest.approx((0.0, 0.6, 0.325))
    assert on_block.position == pytest.approx((0.55, 0.0, CUBE_Z + 0.0225))


def test_encoding_of_the_initial_state_and_of_a_later_one() -> None:
    checked = PLUGIN.check(doc([["on", "b1", "b2"]]))
    enc = PLUGIN.encode(checked)
    assert enc.names == ("red", "blue", "green", "purple", "b1", "b2", "x1")
    assert enc.nodes.shape == (7, len(NODE_FEATURES))
    b1, b2, red = enc.index("b1"), enc.index("b2"), enc.index("red")
    assert list(enc.nodes[b2, :3]) == pytest.approx([0.55, 0.0, CUBE_Z + 0.045])
    assert list(enc.nodes[b2, 3:6]) == pytest.approx([0.045, 0.045, 0.045])
    assert list(enc.nodes[red, 6:]) == [0.0, 1.0, 0.0] and list(enc.nodes[b1, 6:]) == [
        0.0,
        0.0,
        1.0,
    ]
    feats = {
        (enc.names[i], enc.names[j]): enc.edge_features[k] for k, (i, j) in enumerate(enc.edges)
    }
    assert set(feats) == {
        ("b1", "red"),
        ("red", "b1"),
        ("b2", "b1"),
        ("b1", "b2"),
        ("x1", "green"),
        ("green", "x1"),
    }
    # b2 on b1; goal: b1 on b2; near (one above the other); x1 is 0.78 m from both
    assert list(feats[("b2", "b1")][:5]) == [1.0, 0.0, 0.0, 1.0, 1.0]
    assert list(feats[("b1", "b2")][:5]) == [0.0, 1.0, 1.0, 0.0, 1.0]
    assert list(feats[("b1", "b2")][5:]) == pytest.approx([0.0, 0.0, 0.045])
    # after unstacking b2: held, its position unknown, b1 related to b2 by the goal only
    problem = PLUGIN.build(checked)
    state = {a for a in problem.init if not (a.args and a.args[0] == "b2")}
    state.add(Atom("holding", ("b2", "#g0")))
    later = PLUGIN.encode(checked, state)
    assert later.nodes[b2, NODE_FEATURES.index("held")] == 1.0
    assert list(later.nodes[b2, :3]) == [0.0, 0.0, 0.0]
    feats = {
        (later.names[i], later.names[j]): later.edge_features[k]
        for k, (i, j) in enumerate(later.edges)
    }
    # b2's position is unknown: no longer near b1
    assert list(feats[("b1", "b2")]) == [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_a_blocker_beside_a_block_is_near_it_and_one_farther_away_is_not() -> None:
    scene = {
        "blocks": [
            {"name": "b1", "pose": [0.55, 0.0, CUBE_Z, 0.0]},
            {"name": "x1", "kind": "blocker", "pose": [0.55, 0.10, 0.375, 0.0]},
            {"name": "x2", "kind": "blocker", "pose": [0.55, -0.16, 0.375, 0.0]},
            {"name": "x3", "kind": "blocker", "pose": [0.55, 0.22, 0.375, 0.0]},
        ]
    }
    checked = PLUGIN.check(
        ProblemDocument(
            domain="rearrangement", name="near", scene=scene, goal=[["on", "b1", "blue"]]
        )
    )
    enc = PLUGIN.encode(checked)
    near = enc.edge_feature_names.index("is_near")
    pairs = {
        (enc.names[i], enc.names[j]): enc.edge_features[k] for k, (i, j) in enumerate(enc.edges)
    }
    assert pairs[("b1", "x1")][near] == 1.0 and pairs[("x1", "b1")][near] == 1.0
    assert list(pairs[("b1", "x1")][-3:]) == pytest.approx([0.0, 0.10, 0.375 - CUBE_Z])
    assert ("b1", "x2") not in pairs and ("x1", "x2") not in pairs  # 0.16 m and 0.26 m apart
    assert pairs[("b1", "red")][near] == 0.0  # a table is never near
    # x3 is 0.12 m from x1 and 0.22 m from b1: neither blocker is a goal object
    assert ("x1", "x3") not in pairs and ("b1", "x3") not in pairs


def test_a_solve_checks_the_document_once(monkeypatch: pytest.MonkeyPatch) -> None:
    from lazytamp.domains.rearrangement import plugin as plugin_module

    calls: list[str] = []
    real = plugin_module.check_problem

    def counting(d: ProblemDocument):  # noqa: ANN202
        calls.append(d.name)
        return real(d)

    monkeypatch.setattr(plugin_module, "check_problem", counting)
    result, solution = solve_document(
        doc().model_dump(mode="json"), LazyConfig(max_skeletons=1), seed=0, time_limit=5.0
    )
    assert calls == ["two"]
    if solution is not None:
        checked = PLUGIN.check(doc())
        assert PLUGIN.validate(checked, solution).valid


def test_the_problem_keeps_its_world_alive() -> None:
    problem = PLUGIN.build(PLUGIN.check(doc()), seed=0)
    gc.collect()
    p = problem.value("p_b2")
    grasps = problem.stream_map["sample-grasp"]
    assert grasps.fn.__self__.world.client >= 0  # the samplers' owner, its pybullet world
    assert pb.isConnected(grasps.fn.__self__.world.client)
    assert isinstance(p, Pose)
