"""The 2-D pick-and-place domain: documents, generator, LAZY on growing problems, plan replay."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from lazytamp.domains.pickplace2d.scene import check_plan, validate_scene
from lazytamp.domains.registry import ProblemDocument, get_domain
from lazytamp.domains.solve import DocumentError, load, solve_document
from lazytamp.planner.lazy.algorithm import ExpansionRelay, lazy, lazy_on_space
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.structs import LazyConfig

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = get_domain("pickplace2d")


def _obstructed() -> ProblemDocument:
    return ProblemDocument.model_validate(
        json.loads((ROOT / "examples" / "pickplace2d.json").read_text())
    )


def test_generated_problems_of_growing_size_are_solved_and_replay_clean():
    docs = PLUGIN.generate("growing", "test", 12, seed=3)
    sizes = [len(d.scene["blocks"]) for d in docs]
    assert sizes == sorted(sizes) and sizes[0] == 1 and sizes[-1] >= 4
    for doc in docs:
        res = lazy(PLUGIN.build(PLUGIN.check(doc), seed=0), LazyConfig(), time_limit=10.0, seed=0)
        assert res.status == "solved", (doc.name, res.message)
        violations = PLUGIN.violations(PLUGIN.check(doc), res)
        assert violations == [], (doc.name, violations)


def test_obstructing_block_is_moved_first_and_the_checker_catches_tampering():
    doc = _obstructed()
    goal_block = doc.goal[0][1]
    res = lazy(PLUGIN.build(PLUGIN.check(doc), seed=0), LazyConfig(), time_limit=10.0, seed=0)
    assert res.solved and res.stats.skeletons >= 2  # the obvious skeleton failed refinement
    obstructor = doc.scene["blocks"][-1]["name"]  # taller, closer than a finger to the goal block
    picks = [a.values["?b"] for a in res.plan if a.name == "pick"]
    assert picks.index(obstructor) < picks.index(goal_block)
    # the obvious skeleton alone cannot be refined
    one = lazy(
        PLUGIN.build(PLUGIN.check(doc), seed=0), LazyConfig(max_skeletons=1), time_limit=10.0
    )
    assert one.status == "max_skeletons" and "pick" in one.message
    # replaying a tampered plan: the goal block picked first collides with its obstructor
    scene = validate_scene(doc.scene)
    plan = [(a.name, dict(a.values)) for a in res.plan]
    assert check_plan(scene, doc.goal, plan) == []
    bad = copy.deepcopy(plan)
    last_place = max(i for i, (n, v) in enumerate(plan) if n == "place" and v["?b"] == goal_block)
    bad[last_place][1]["?p"] = scene.region(doc.goal[0][2]).hi + 1.0
    assert any("not inside region" in v for v in check_plan(scene, doc.goal, bad))
    assert any("does not end in region" in v for v in check_plan(scene, doc.goal, plan[:2]))


def test_real_search_tree_persists_across_iterations():
    doc = _obstructed()
    problem = PLUGIN.build(PLUGIN.check(doc), seed=0)
    relay = ExpansionRelay()
    seen: list[int] = []
    relay.callback = None
    space = SkeletonSpace(problem, on_expand=lambda n, c: (seen.append(n.node_id), relay(n, c)))
    events = []
    res = lazy_on_space(
        space, problem, LazyConfig(), time_limit=10.0, on_event=events.append, relay=relay
    )
    assert res.solved and res.stats.skeletons >= 2
    assert len(seen) == len(set(seen)) == space.expansions == res.stats.expansions
    assert [e.node_id for e in events if e.kind == "node_expanded"] == seen


def test_same_seed_same_plan_and_events_on_the_domain():
    doc = _obstructed()

    def run():
        events = []
        res, sol = solve_document(
            doc.model_dump(), LazyConfig(), seed=5, time_limit=10.0, on_event=events.append
        )
        return res, sol, [{k: v for k, v in e.to_dict().items() if k != "t"} for e in events]

    r1, s1, e1 = run()
    r2, s2, e2 = run()
    assert r1.solved and s1 == s2 and e1 == e2
    kinds = [e["kind"] for e in e1]
    assert kinds[0] == "node_expanded" and kinds[-1] == "solved"
    i = kinds.index("skeleton_found")
    assert kinds[i + 1 : i + 3] == ["refinement_started", "stream_evaluated"]
    assert "refinement_failed" in kinds and "feasibility_updated" in kinds
    json.dumps(e1)  # plain, serialisable data
    assert s1["violations"] == [] and s1["plan"][0]["action"] == "pick"


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (
            lambda d: d["scene"]["blocks"][1].update(x=d["scene"]["blocks"][0]["x"]),
            "scene.blocks.1.x",
        ),
        (lambda d: d["scene"]["blocks"][0].update(width=-1), "scene.blocks.0.width"),
        (lambda d: d["scene"]["regions"][0].update(lo=9.0), "scene.regions.0"),
        (lambda d: d["scene"].update(travel_height=0.1), "scene.travel_height"),
        (lambda d: d["goal"].append(["on", "b9", "red"]), "goal.1: unknown block"),
        (lambda d: d["goal"].append(["in", "b1"]), "goal.1: expected"),
        (lambda d: d.update(domain="nowhere"), "domain: unknown domain"),
        (lambda d: d.update(extra=1), "extra"),
        (lambda d: d["scene"].update(colour="red"), "scene.colour"),
    ],
)
def test_bad_documents_name_the_field(mutate, field):
    data = _obstructed().model_dump()
    mutate(data)
    with pytest.raises(DocumentError) as exc:
        load(data)
    assert field in str(exc.value)


def test_generator_is_seeded_and_refuses_unknown_family():
    a = PLUGIN.generate("growing", "train", 5, seed=1)
    b = PLUGIN.generate("growing", "train", 5, seed=1)
    c = PLUGIN.generate("growing", "train", 5, seed=2)
    assert [d.model_dump() for d in a] == [d.model_dump() for d in b]
    assert [d.model_dump() for d in a] != [d.model_dump() for d in c]
    with pytest.raises(ValueError, match="unknown family"):
        PLUGIN.generate("stacking", "train", 1, seed=0)
