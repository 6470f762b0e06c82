"""Problem and plan documents: valid scenes parse, every bad field gives a message naming it."""

from __future__ import annotations

import copy
import math

import pytest

from lazytamp.domains.rearrangement.constants import START_CONF, TABLE_TOP_Z
from lazytamp.domains.rearrangement.document import (
    DocumentError,
    base_table,
    load_problem,
    on_facts,
    parse_scene,
    supports,
)
from lazytamp.domains.rearrangement.plan_format import PlanFormatError, load_plan

Z1 = TABLE_TOP_Z + 0.0225  # a block on a table top
Z2 = TABLE_TOP_Z + 0.045 + 0.0225  # a block on a block


def _doc(**scene) -> dict:
    base = {
        "blocks": [
            {"name": "b1", "pose": [0.6, 0.0, Z1, 0.0]},
            {"name": "b2", "pose": [0.6, 0.0, Z2, 0.4]},
            {"name": "x1", "kind": "blocker", "pose": [0.0, 0.55, TABLE_TOP_Z + 0.05, 1.0]},
        ]
    }
    base.update(scene)
    return {"domain": "rearrangement", "name": "t", "scene": base, "goal": [["on", "b2", "blue"]]}


def test_valid_document_and_support_helpers():
    doc, scene = load_problem(_doc())
    assert [t.name for t in scene.tables] == ["red", "blue", "green", "purple"]
    green = scene.table("green")
    assert green.center == (0.0, 0.6) and math.isclose(green.yaw, math.pi / 2)
    assert scene.block("x1").size == (0.045, 0.045, 0.10)
    assert scene.block("b1").size == (0.045, 0.045, 0.045)
    assert tuple(scene.arm.conf) == START_CONF
    assert supports(scene) == {"b1": "red", "b2": "b1", "x1": "green"}
    assert base_table(scene, "b2") == "red"
    assert ["on", "b2", "b1"] in on_facts(scene)


def _error(data: dict) -> str:
    with pytest.raises(DocumentError) as exc:
        load_problem(data)
    return str(exc.value)


def _mutate(path: str, value) -> dict:
    data = _doc()
    node = data["scene"]
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if k.isdigit() else node.setdefault(k, {})
    last = keys[-1]
    node[int(last) if last.isdigit() else last] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "field", "words"),
    [
        ("blocks.2.kind", "brick", "scene.blocks[2].kind", "'block' or 'blocker'"),
        ("blocks.0.pose", [0.6, 0.0, Z1], "scene.blocks[0].pose", "4"),
        ("blocks.0.pose", [0.6, "far", Z1, 0.0], "scene.blocks[0].pose[1]", "number"),
        ("blocks.1.colour", "red", "scene.blocks[1].colour", "Extra inputs"),
        ("blocks.1.home", "orange", "scene.blocks[1].home", "red"),
        ("blocks.0.size", [0.045, -0.01, 0.045], "scene.blocks[0].size", "positive"),
        ("blocks.0.name", "red", "scene.blocks[0].name", "like a table"),
        ("arm.conf", [0, 0, 0, 0.5, 0, 0, 0], "scene.arm.conf", "joint 3"),
        ("arm.conf", [0, 0, 0], "scene.arm.conf", "7"),
        ("tables", [{"name": "yellow"}], "scene.tables[0].name", "red"),
    ],
)
def test_bad_fields_are_named(path, value, field, words):
    msg = _error(_mutate(path, value))
    assert msg.startswith(field + ":"), msg
    assert words in msg, msg


def test_geometry_errors_name_the_block():
    msg = _error(_mutate("blocks.2.pose", [0.0, 0.55, 0.6, 0.0]))
    assert msg.startswith("scene.blocks[2].pose: a block must rest on a table or a block"), msg
    msg = _error(_mutate("blocks.2.pose", [0.62, 0.01, Z1 + 0.0275, 0.0]))  # blocker into b1
    assert msg.startswith("scene.blocks[2].pose:") and "interpenetrates block 'b1'" in msg, msg
    msg = _error(_mutate("blocks.0.pose", [0.6, 0.0, TABLE_TOP_Z, 0.0]))  # sunk into red
    assert msg.startswith("scene.blocks[0].pose:") and "table 'red'" in msg, msg
    msg = _error(_mutate("blocks.2.name", "b1"))
    assert msg.startswith("scene.blocks[2].name:") and "twice" in msg, msg
    # off the edge of the table (centre beyond it): not supported
    msg = _error(_mutate("blocks.0.pose", [0.85, 0.0, Z1, 0.0]))
    assert msg.startswith("scene.blocks[0].pose: a block must rest"), msg


def test_goal_and_init_errors():
    data = _doc()
    data["goal"] = [["on", "b9", "red"]]
    assert _error(data).startswith("goal[0]: 'b9' is not a block")
    data["goal"] = [["on", "b1"]]
    assert _error(data).startswith("goal[0]: 'on' takes 2 arguments")
    data["goal"] = [["holding", "b1"]]
    assert _error(data).startswith("goal[0]: unknown predicate 'holding'")
    data["goal"] = [["on", "b1", "red"], ["on", "b1", "blue"]]
    assert _error(data).startswith("goal[1]: 'b1' cannot be on two supports")
    data["goal"] = [["on", "b1", "red"]]
    data["init"] = [["on", "b1", "blue"]]
    assert _error(data).startswith("init[0]:") and "contradicts" in _error(data)
    data = _doc()
    del data["goal"]
    assert _error(data).startswith("goal: Field required")
    data = _doc()
    data["domain"] = "pickplace2d"
    assert _error(data).startswith("domain:")


def test_plan_document_errors_name_the_field():
    good = {
        "problem": "t",
        "actions": [
            {
                "name": "pick",
                "args": ["b1", "red"],
                "pose": [0.6, 0, Z1, 0, 0, 0, 1],
                "grasp": [0, 0, 0, 1, 0, 0, 0],
                "segments": [{"kind": "transit", "path": [list(START_CONF)]}],
            }
        ],
    }
    plan = load_plan(good)
    assert plan.actions[0].segments[0].gripper == "open"
    cases = [
        (("name",), "fly", "actions[0].name"),
        (("pose",), [0.6, 0, Z1, 0, 0, 0, 2], "actions[0].pose"),
        (("segments", 0, "path"), [[0.0] * 6], "actions[0].segments[0].path"),
        (("segments", 0, "kind"), "jump", "actions[0].segments[0].kind"),
        (("segments", 0, "path"), [], "actions[0].segments[0].path"),
        (("bogus",), 1, "actions[0].bogus"),
    ]
    for keys, value, field in cases:
        bad = copy.deepcopy(good)
        node = bad["actions"][0]
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
        with pytest.raises(PlanFormatError) as exc:
            load_plan(bad)
        assert str(exc.value).startswith(field + ":"), (field, str(exc.value))


def test_parse_scene_defaults_blockers_and_custom_table():
    scene = parse_scene(
        {
            "tables": [{"name": "red", "center": [0.55, 0.05], "top_z": 0.3}],
            "blocks": [{"name": "a", "kind": "blocker", "pose": [0.55, 0.05, 0.35, 0.0]}],
        }
    )
    assert scene.table_names == ["red"] and supports(scene) == {"a": "red"}
