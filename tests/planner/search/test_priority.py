"""Generic priorities (lazytamp.planner.search.priority): A*, greedy, weighted."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from lazytamp.planner.search.priority import PRIORITIES, make_priority


def node(g: float, h: float):
    return SimpleNamespace(g=g, h=h)


H = lambda n: n.h  # noqa: E731


def test_astar_is_g_plus_h_with_ties_on_h():
    f = make_priority("astar", H)
    assert f(node(2, 3))[0] == 5
    assert f(node(4, 1)) < f(node(1, 4))  # same f: smaller h first
    assert f(node(1, 1)) < f(node(0, 3))


def test_greedy_is_h_with_ties_on_g():
    f = make_priority("gbfs", H)
    assert f(node(10, 1)) < f(node(0, 2))
    assert f(node(1, 2)) < f(node(3, 2))
    assert PRIORITIES.get("greedy") is PRIORITIES.get("gbfs")


def test_weighted_astar():
    f = make_priority("wastar", H, weight=3.0)
    assert f(node(2, 3))[0] == 2 + 9
    assert f(node(0, 2)) < f(node(5, 1))  # 6 < 8, though plain A* would tie at 6
    assert make_priority("weighted", H, weight=1.0)(node(2, 3))[0] == 5


def test_infinite_h_prunes():
    for name in ("astar", "gbfs", "wastar"):
        assert make_priority(name, H)(node(1, math.inf)) == math.inf


def test_unknown_priority():
    with pytest.raises(ValueError, match="unknown priority 'dfs'"):
        make_priority("dfs", H)
