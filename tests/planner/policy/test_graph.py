"""The (state, goal) graph: is-near edges between blocks within the domain's radius, one of
them a goal object."""

from __future__ import annotations

import pytest

from lazytamp.planner.policy.graph import EDGE_FEATURES, GraphObject, encode_graph, near_pairs

CUBE = (0.045, 0.045, 0.045)


def _objects() -> list[GraphObject]:
    return [
        GraphObject("t", "table", (0.5, 0.0, 0.3), (0.4, 0.75, 0.025)),
        GraphObject("a", "block", (0.5, 0.0, 0.32), CUBE),
        GraphObject("b", "block", (0.5, 0.09, 0.32), CUBE),  # 0.09 from a
        GraphObject("c", "block", (0.5, -0.2, 0.32), CUBE),  # 0.2 from a, 0.29 from b
        GraphObject("h", "block", None, CUBE, held=True),  # position unknown
    ]


def test_near_pairs_are_blocks_with_known_positions_within_the_radius_both_ways():
    objects = _objects()
    assert near_pairs(objects, 0.1) == {("a", "b"), ("b", "a")}
    assert near_pairs(objects, 0.25) == {("a", "b"), ("b", "a"), ("a", "c"), ("c", "a")}
    assert near_pairs(objects, None) == set()
    assert all("t" not in p and "h" not in p for p in near_pairs(objects, 10.0))


def test_near_pairs_need_one_anchor():
    objects = _objects()
    assert near_pairs(objects, 0.25, {"b"}) == {("a", "b"), ("b", "a")}
    assert near_pairs(objects, 0.25, {"c"}) == {("a", "c"), ("c", "a")}
    assert near_pairs(objects, 0.25, set()) == set()
    assert near_pairs(objects, 0.25, None) == near_pairs(objects, 0.25)


def test_a_near_pair_is_an_edge_with_its_flag_and_offset_and_no_radius_keeps_the_old_edges():
    objects = _objects()
    above = {("a", "t"), ("b", "t"), ("c", "t")}
    goal = {("a", "c")}  # a goal object within 0.1 of b
    plain = encode_graph(objects, above, goal)
    near = encode_graph(objects, above, goal, 0.1)
    names = near.names
    edges = {(names[i], names[j]): near.edge_features[k] for k, (i, j) in enumerate(near.edges)}
    assert len(near.edges) == len(plain.edges) + 2
    flag = EDGE_FEATURES.index("is_near")
    assert edges[("a", "b")][flag] == 1.0 and edges[("b", "a")][flag] == 1.0
    assert list(edges[("a", "b")][flag + 1 :]) == pytest.approx([0.0, 0.09, 0.0])
    assert edges[("a", "t")][flag] == 0.0 and edges[("a", "c")][flag] == 0.0
    assert not plain.edge_features[:, flag].any()


def test_blocks_the_goal_does_not_mention_get_no_near_edge():
    """Distractors: two blocks side by side, neither in the goal, are not related."""
    objects = _objects()
    above = {("a", "t"), ("b", "t"), ("c", "t")}
    loose = encode_graph(objects, above, set(), 0.1)
    assert not loose.edge_features[:, EDGE_FEATURES.index("is_near")].any()
    assert len(loose.edges) == len(encode_graph(objects, above, set()).edges)
    # a goal that stacks c on the table makes c, not a or b, an anchor: c is 0.2 from a
    anchored = encode_graph(objects, above, {("c", "t")}, 0.25)
    names = anchored.names
    flagged = {
        (names[i], names[j])
        for k, (i, j) in enumerate(anchored.edges)
        if anchored.edge_features[k, EDGE_FEATURES.index("is_near")]
    }
    assert flagged == {("a", "c"), ("c", "a")}
