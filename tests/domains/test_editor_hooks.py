"""The hooks a problem editor and a problem list read: ``describe``, ``summarize``,
``new_scene`` and ``place`` (domains/registry.py, each domain's plugin)."""

from __future__ import annotations

import json

import pytest

from lazytamp.domains.rearrangement.document import DocumentError, parse_scene
from lazytamp.domains.registry import (
    CheckedDocument,
    DomainPlugin,
    GoalParameter,
    GoalPredicate,
    ProblemDocument,
    UnsupportedHook,
    domain_names,
    get_domain,
)


@pytest.mark.parametrize("name", domain_names())
def test_describe_is_json_and_summaries_follow_the_goal(name: str) -> None:
    plugin = get_domain(name)
    described = json.loads(json.dumps(plugin.describe()))
    assert described["name"] == name and described["scene_schema"]["properties"]
    doc = plugin.generate(plugin.families[0], "train", 1, 0)[0]
    summary = plugin.summarize(plugin.check(doc))
    assert summary.objects and all(v >= 0 for v in summary.objects.values())
    assert summary.goal_text.count(",") == len(doc.goal) - 1
    for fact in doc.goal:
        assert fact[1] in summary.goal_text


def test_the_generic_summary_words_facts_by_their_predicate() -> None:
    class Plain(DomainPlugin[dict]):
        name = "plain"
        goal_predicates = (GoalPredicate("at", (GoalParameter("a", ("x",)),), "{0} is there"),)

        def check(self, doc: ProblemDocument) -> CheckedDocument[dict]:
            return CheckedDocument(doc, doc.scene)

        build = solution_to_json = None  # type: ignore[assignment]  # never called here

    plugin = Plain()
    doc = ProblemDocument(domain="plain", scene={}, goal=[["at", "k"], ["near", "k", "j"]])
    summary = plugin.summarize(plugin.check(doc))
    assert summary.objects == {} and summary.goal_text == "k is there, near(k, j)"
    assert plugin.new_scene() == {} and plugin.describe()["placement"] is None
    with pytest.raises(UnsupportedHook, match="has no placement"):
        plugin.place({}, "k", "j")


def test_rearrangement_places_side_by_side_and_stacks() -> None:
    plugin = get_domain("rearrangement")
    scene = plugin.new_scene()
    scene["blocks"] = [
        {"name": n, "kind": k, "pose": [0, 0, 0, 0]}
        for n, k in (("b1", "block"), ("b2", "block"), ("x1", "blocker"))
    ]
    for name, support in (("b1", "purple"), ("b2", "purple"), ("x1", "b2")):
        scene = plugin.place(scene, name, support)
    parsed = parse_scene(scene)  # no block in mid-air, none interpenetrates another
    assert [b.pose[:2] for b in parsed.blocks][1] == [b.pose[:2] for b in parsed.blocks][2]
    assert parsed.blocks[0].pose[:2] != parsed.blocks[1].pose[:2]
    with pytest.raises(DocumentError, match=r"scene\.blocks\[0\]\.table: .*already carries"):
        plugin.place(scene, "b1", "b2")
