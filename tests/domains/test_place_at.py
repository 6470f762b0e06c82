"""``DomainPlugin.place_at``: an object dragged to a point stands on the support under it
(domains/registry.py; the rearrangement domain's ``placing.place_block_at``)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from lazytamp.domains.rearrangement.document import DocumentError, parse_scene
from lazytamp.domains.registry import (
    CheckedDocument,
    DomainPlugin,
    ProblemDocument,
    UnsupportedHook,
    get_domain,
)


def two_blocks() -> tuple[Any, dict[str, Any]]:
    """The rearrangement domain and a scene with blocks b1, b2 on the purple table and a
    blocker x1 on the green one."""
    plugin = get_domain("rearrangement")
    scene = plugin.new_scene()
    scene["blocks"] = [
        {"name": n, "kind": k, "pose": [0, 0, 0, 0]}
        for n, k in (("b1", "block"), ("b2", "block"), ("x1", "blocker"))
    ]
    for name, support in (("b1", "purple"), ("b2", "purple"), ("x1", "green")):
        scene = plugin.place(scene, name, support)
    return plugin, scene


def table(scene: dict[str, Any], name: str) -> Any:
    found = parse_scene(scene).table(name)
    assert found is not None
    return found


def test_a_dragged_block_lands_on_the_table_under_it_keeping_its_yaw() -> None:
    plugin, scene = two_blocks()
    green = table(scene, "green")
    cx, cy = green.center_xy
    moved = plugin.place_at(scene, "b1", cx + 0.08, cy - 0.05, 0.4)
    b1 = parse_scene(moved).block("b1")
    assert b1 is not None
    assert b1.pose[:2] == (cx + 0.08, cy - 0.05)
    assert b1.bottom == pytest.approx(green.top_z)
    assert b1.pose[3] == pytest.approx(0.4)
    assert plugin.supports(moved)["b1"] == "green"
    # the other objects are as they were, and the scene given is not changed
    assert moved["blocks"][1:] == scene["blocks"][1:]
    assert scene["blocks"][0]["pose"] != moved["blocks"][0]["pose"]


def test_yaw_is_wrapped_and_a_drop_on_a_block_stacks_it() -> None:
    plugin, scene = two_blocks()
    b2 = parse_scene(scene).block("b2")
    assert b2 is not None
    moved = plugin.place_at(scene, "b1", b2.pose[0], b2.pose[1], 2 * math.pi + 0.1)
    b1 = parse_scene(moved).block("b1")
    assert b1 is not None and b1.bottom == pytest.approx(b2.top)
    assert b1.pose[3] == pytest.approx(0.1)
    assert plugin.supports(moved)["b1"] == "b2"


def test_an_overlap_is_refused_naming_both_objects() -> None:
    plugin, scene = two_blocks()
    b2 = parse_scene(scene).block("b2")
    assert b2 is not None
    # beside b2's centre (not over its top face) but inside its footprint's reach
    x = b2.pose[0] + b2.dims[0] * 0.75
    with pytest.raises(DocumentError, match=r"scene\.blocks\[0\]\.pose: 'b1' .*overlap 'b2'"):
        plugin.place_at(scene, "b1", x, b2.pose[1], 0.0)


def test_a_drop_off_every_table_is_refused() -> None:
    plugin, scene = two_blocks()
    with pytest.raises(DocumentError, match=r"scene\.blocks\[0\]\.pose: .*no table or block"):
        plugin.place_at(scene, "b1", 5.0, 5.0, 0.0)
    with pytest.raises(DocumentError, match="cannot stand"):
        plugin.place_at(scene, "b1", math.nan, 0.0, 0.0)
    with pytest.raises(DocumentError, match="no block named 'zz'"):
        plugin.place_at(scene, "zz", 0.0, 0.0, 0.0)


def test_a_block_that_carries_another_is_refused() -> None:
    plugin, scene = two_blocks()
    scene = plugin.place(scene, "b1", "b2")
    cx, cy = table(scene, "green").center_xy
    with pytest.raises(DocumentError, match="'b1' rests on 'b2': move 'b1' first"):
        plugin.place_at(scene, "b2", cx, cy + 0.1, 0.0)


def test_a_domain_without_the_hook_says_so() -> None:
    class Plain(DomainPlugin[dict]):
        name = "plain"

        def check(self, doc: ProblemDocument) -> CheckedDocument[dict]:
            return CheckedDocument(doc, doc.scene)

        build = solution_to_json = None  # type: ignore[assignment]  # never called here

    with pytest.raises(UnsupportedHook, match="has no placement at a point"):
        Plain().place_at({}, "k", 0.0, 0.0, 0.0)


def test_a_2d_block_moves_along_its_line_into_a_region() -> None:
    plugin = get_domain("pickplace2d")
    doc = plugin.generate("growing", "test", 2, 3)[1]  # two blocks
    scene = doc.scene
    supports = plugin.supports(scene)
    assert set(supports) == {b["name"] for b in scene["blocks"]} and None not in supports.values()
    name = scene["blocks"][0]["name"]
    target = next(r for r in scene["regions"] if r["name"] != supports[name])
    middle = (target["lo"] + target["hi"]) / 2
    moved = plugin.place_at(scene, name, middle, 0.3, 1.0)  # no y, no turn on a line
    assert moved["blocks"][0]["x"] == middle and plugin.supports(moved)[name] == target["name"]
    assert moved["blocks"][1:] == scene["blocks"][1:]
    with pytest.raises(ValueError, match=r"scene\.blocks\.0\.x: .*lies in no region"):
        plugin.place_at(scene, name, -50.0, 0.0, 0.0)
    other = scene["blocks"][1]
    with pytest.raises(ValueError, match=r"scene\.blocks\.\d\.x: .*overlaps"):
        plugin.place_at(scene, name, other["x"], 0.0, 0.0)
    with pytest.raises(ValueError, match="no block named 'zz'"):
        plugin.place_at(scene, "zz", middle, 0.0, 0.0)
    assert plugin.supports({"blocks": 3}) == {}
