"""LAZY priorities: A* with c = 1/φ and LevinTS with π̄ ∝ π φ (paper, "Incorporating Feedback")."""

from __future__ import annotations

import math
import typing

import pytest

from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.priority import (
    LAZY_PRIORITIES,
    LazyAStarPriority,
    LevinTSPriority,
    make_lazy_priority,
)
from lazytamp.planner.policy import POLICIES, UniformPolicy, get_policy
from lazytamp.planner.registry import Registry
from lazytamp.planner.structs import LazyConfig
from tests.planner.lazy_fake_space import FakeSpace

# root s0 -> a (stream narrow) -> g ; root -> b (stream wide) -> m -> c -> g ; root -> d -> g
GRAPH = {
    "s0": [
        ("a", ("x",), [("narrow", ("x",), 1)], "g1"),
        ("b", ("x",), [("wide", ("x",), 1)], "m"),
        ("d", ("x",), [], "g3"),
    ],
    "m": [("c", ("x",), [("wide2", ("x",), 0)], "g2")],
}


class SkewedPolicy:
    def probabilities(self, node, children):
        w = [float(i + 1) for i in range(len(children))]
        z = sum(w)
        return [x / z for x in w]


def _space():
    s = FakeSpace(GRAPH, "s0", {"g1", "g2", "g3"}, h={"s0": 1.0, "m": 1.0, "g1": 0.0})
    root = s.root()
    a, b, d = s.children(root)
    (c,) = s.children(b)
    return s, root, a, b, c, d


def test_astar_unit_costs_then_feedback_costs():
    s, root, a, b, c, d = _space()
    t = InMemoryFeasibility()
    f = LazyAStarPriority(s, t)
    assert f(root) == 1.0
    assert f(a) == 1.0 and f(b) == 2.0 and f(c) == 2.0
    for _ in range(9):
        t.record("narrow(x)", False)  # φ(a) = 1/10 -> c(a) = 10
    t.record("wide(x)", True)
    t.record("wide(x)", False)  # φ(b) = 2/3 -> c(b) = 1.5
    assert f(a) == 1.0  # cached until told that Φ changed
    f.invalidate()
    assert f(a) == pytest.approx(10.0)
    assert f.g(b) == pytest.approx(1.5) and f(b) == pytest.approx(2.5)
    assert f.g(c) == pytest.approx(2.5)  # c's own stream never evaluated: unit cost
    # told exactly which keys changed, only the costs that read them are recomputed
    t.record("narrow(x)", True)  # φ(a) = 2/11
    f.invalidate(["wide(x)"])
    assert f(a) == pytest.approx(10.0)  # "narrow(x)" not named: a's cost still cached
    f.invalidate(["narrow(x)"])
    assert f(a) == pytest.approx(11 / 2)
    assert f.g(c) == pytest.approx(2.5)
    nofb = LazyAStarPriority(s, t, feedback=False)
    assert nofb(a) == 1.0 and nofb.g(c) == 2.0
    s.h["g1"] = math.inf
    assert LazyAStarPriority(s, t)(a) == math.inf


def test_levints_renormalises_pi_times_phi_over_children():
    s, root, a, b, c, d = _space()
    t = InMemoryFeasibility({"narrow(x)": (3, 0), "wide(x)": (1, 1)})
    f = LevinTSPriority(s, t, SkewedPolicy())
    cond = f.conditional(root)
    # π = (1/6, 2/6, 3/6), φ = (1/4, 1, 1)
    w = [1 / 6 * 1 / 4, 2 / 6, 3 / 6]
    z = sum(w)
    assert list(cond.values()) == pytest.approx([x / z for x in w])
    assert math.fsum(cond.values()) == pytest.approx(1.0)
    # log f = log d0 - Σ log π̄ ; c's parent m has one child: π̄ = 1
    assert f(root) == -math.inf
    assert f(a) == pytest.approx(math.log(1) - math.log(w[0] / z))
    assert f(c) == pytest.approx(math.log(2) - math.log(w[1] / z))
    # without feedback π̄ = π
    g = LevinTSPriority(s, t, SkewedPolicy(), feedback=False)
    assert list(g.conditional(root).values()) == pytest.approx([1 / 6, 2 / 6, 3 / 6])


def test_levints_cache_recomputed_after_feedback():
    s, root, a, b, c, d = _space()
    t = InMemoryFeasibility()
    f = LevinTSPriority(s, t, UniformPolicy())
    assert f(a) == pytest.approx(math.log(3))
    t.record("narrow(x)", False)  # φ(a) = 1/2
    assert f(a) == pytest.approx(math.log(3))  # cached
    f.invalidate()
    z = 0.5 / 3 + 2 / 3
    assert f(a) == pytest.approx(-math.log((0.5 / 3) / z))
    assert f(d) == pytest.approx(-math.log((1 / 3) / z))
    assert math.fsum(f.conditional(root).values()) == pytest.approx(1.0)


def test_make_lazy_priority_by_name():
    s, *_ = _space()
    t = InMemoryFeasibility()
    assert isinstance(make_lazy_priority("astar", s, t), LazyAStarPriority)
    assert isinstance(make_lazy_priority("levints", s, t), LevinTSPriority)
    with pytest.raises(ValueError, match="unknown LAZY priority"):
        make_lazy_priority("dijkstra", s, t)


def test_lazy_priorities_and_policies_are_registries():
    assert isinstance(LAZY_PRIORITIES, Registry) and isinstance(POLICIES, Registry)
    # every priority LazyConfig accepts is registered, and nothing else
    allowed = typing.get_args(typing.get_type_hints(LazyConfig)["priority"])
    assert LAZY_PRIORITIES.names() == list(allowed) == ["astar", "levints"]
    assert POLICIES.names() == ["uniform", "gat"]
    assert isinstance(get_policy(None), UniformPolicy)
    assert isinstance(get_policy("uniform"), UniformPolicy)
    with pytest.raises(ValueError, match="unknown policy 'learned'; choose one of uniform, gat"):
        get_policy("learned")
