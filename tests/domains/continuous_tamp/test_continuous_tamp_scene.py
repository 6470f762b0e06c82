"""The continuous_tamp scene document and its problems: refusals naming the field, the named
problems, seeded variations."""

from __future__ import annotations

import copy

import pytest

from lazytamp.domains.continuous_tamp.scene import FAMILIES, generate, problem, world_of
from lazytamp.domains.registry import ProblemDocument, get_domain

PLUGIN = get_domain("continuous_tamp")


def _doc(**changes: object) -> dict:
    data = problem("mirror").model_dump(mode="json")
    data.update(copy.deepcopy(changes))
    return data


@pytest.mark.parametrize(
    ("scene_change", "goal", "message"),
    [
        ({"regions": []}, None, r"scene\.regions: List should have at least 1"),
        ({"blocks": [{"name": "a", "x": "left"}]}, None, r"scene\.blocks\.0\.x"),
        ({"blocks": [{"name": "a", "x": 0.0, "width": -1}]}, None, r"scene\.blocks\.0\.width"),
        (
            {"blocks": [{"name": "a", "x": 0.0}, {"name": "b", "x": 1.5}]},
            [["in", "a", "red"]],
            r"scene\.blocks\.1\.x: b at 1\.5 overlaps a",
        ),
        ({"stove": "oven"}, None, r"scene\.stove: 'oven' is not a region"),
        ({"regions": [{"name": "red", "lo": 3.0, "hi": 1.0}]}, None, r"lo \(3\.0\) must be below"),
        ({"robots": [{"name": "a", "x": 0, "z": 5}]}, None, r"scene\.robots\.0\.name: 'a' also"),
        ({"poses": [{"name": "p", "block": "z", "x": 0}]}, None, r"scene\.poses\.0\.block"),
    ],
)
def test_bad_scenes_are_refused_naming_the_field(scene_change, goal, message):
    data = _doc()
    data["scene"].update(scene_change)
    if goal is not None:
        data["goal"] = goal
    with pytest.raises(ValueError, match=message):
        PLUGIN.check(ProblemDocument.model_validate(data))


@pytest.mark.parametrize(
    ("goal", "message"),
    [
        ([], r"goal: at least one"),
        ([["in", "zz", "red"]], r"goal\.0: .* does not name a block"),
        ([["in", "a", "blue"]], r"goal\.0: expected \['in'"),
        ([["atpose", "a", "nowhere"]], r"goal\.0: expected \['atpose'"),
        ([["cooked", "a"]], r"goal\.0: expected \['cooked', BLOCK\] and a stove"),
        ([["in", "a", "red"], ["on", "a", "red"]], r"goal\.1: unknown goal predicate 'on'"),
    ],
)
def test_bad_goals_are_refused_naming_the_fact(goal, message):
    with pytest.raises(ValueError, match=message):
        PLUGIN.check(ProblemDocument.model_validate(_doc(goal=goal)))


def test_extra_initial_facts_are_refused():
    with pytest.raises(ValueError, match=r"init\.0: continuous_tamp takes no extra"):
        PLUGIN.check(ProblemDocument.model_validate(_doc(init=[["cooked", "a"]])))


def test_named_problems_are_the_examples_worlds():
    assert FAMILIES == ("tight", "blocked", "blocked_cost", "dual", "cook", "mirror")
    dual = world_of(PLUGIN.check(problem("dual")))
    assert dual.regions["red"] == (-10.0, -8.5) and dual.blocks == {"a": 0.0, "b": -3.0}
    assert dual.goal == (
        "and",
        ("or", ("In", "a", "red"), ("In", "a", "green")),
        ("or", ("In", "b", "red"), ("In", "b", "green")),
    )
    mirror = world_of(PLUGIN.check(problem("mirror")))
    assert mirror.goal == ("AtPose", "a", (2.0, 0.0)) and set(mirror.robots) == {"r0", "r1"}
    assert mirror.poses == (("a", (2.0, 0.0)),)
    # cook's blocks come from the seed, the same for the same seed
    assert problem("cook", 3).scene == problem("cook", 3).scene != problem("cook", 4).scene
    with pytest.raises(ValueError, match="unknown family 'nope' for continuous_tamp"):
        problem("nope")


def test_generate_varies_block_positions_reproducibly():
    docs = PLUGIN.generate("tight", "test", 3, seed=5)
    assert [d.name for d in docs] == [f"continuous_tamp-tight-test-5-{i}" for i in range(3)]
    assert docs == generate("tight", "test", 3, seed=5)
    xs = [tuple(b["x"] for b in d.scene["blocks"]) for d in docs]
    assert len(set(xs)) == 3
    for x, base in zip(xs[0], (0.0, -3.0), strict=True):
        assert abs(x - base) <= 0.25
    assert generate("tight", "train", 1, seed=5)[0].scene != docs[0].scene
    for d in docs:
        PLUGIN.check(d)
    with pytest.raises(ValueError, match="count must be at least 1"):
        generate("tight", "test", 0, seed=0)
