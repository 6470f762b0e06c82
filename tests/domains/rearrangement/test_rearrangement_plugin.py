"""The rearrangement DomainPlugin: documents in, PDDLStream problems out, plans as documents."""

from __future__ import annotations

import pytest
from lazytamp.domains.rearrangement.document import DocumentError
from lazytamp.domains.rearrangement.plan_format import load_plan
from lazytamp.domains.rearrangement.plugin import PLUGIN, pddl
from lazytamp.domains.rearrangement.scene import Pose
from lazytamp.domains.rearrangement.streams import Conf
from lazytamp.domains.registry import ProblemDocument, get_domain
from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.structs import BoundAction, LazyResult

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
