"""Lazily built parts of skeleton-search nodes give what the straightforward path gives.

Paper, Section "Lazy Stream Instantiation in Skeleton Search": a generated child's ``a.streams``
are built only when read (``SkeletonNode.action``); the search reads their CG keys
(``stream_keys``) and the objects they produce (``new_objects``) without building them.  On the
golden problems, every child's lazily built instances, keys, objects and certified facts equal
the ones derived from the CG directly (``ComputationGraph.make_instance`` over the parent's CG),
and the priorities' φ reads the same keys.
"""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.cg import ComputationGraph
from lazytamp.planner.lazy.feasibility import (
    InMemoryFeasibility,
    action_stream_keys,
    phi,
    phi_of_keys,
)
from lazytamp.planner.lazy.lifted import holds, substitute
from lazytamp.planner.lazy.priority import LazyAStarPriority
from lazytamp.planner.lazy.skeleton import SkeletonNode, SkeletonSpace
from lazytamp.planner.search import best_first_search
from tests.planner.lazy.test_skeleton_golden import _problems


def _layers(space: SkeletonSpace, depth: int) -> list[SkeletonNode]:
    nodes, layer = [space.root()], [space.root()]
    for _ in range(depth):
        layer = [c for n in layer[:12] for c in space.children(n)]
        nodes += layer
    return nodes


@pytest.mark.parametrize("name", sorted(_problems()))
def test_lazy_children_equal_the_instances_derived_from_the_cg(name: str) -> None:
    problem = _problems()[name]
    schemas = {s.name: s for s in problem.streams.streams}
    space = SkeletonSpace(problem)
    checked = 0
    for node in _layers(space, 3)[1:]:
        lazy = node._action is None  # not built by the search
        keys, objects, certified = node.stream_keys, node.new_objects, node.new_certified
        assert node._action is None or not lazy, "reading keys must not build the instances"
        action = node.action
        assert action is not None and node.parent is not None
        cg: ComputationGraph = node.parent.cg
        expected = []
        for inst in action.streams:
            ref = cg.make_instance(inst.stream, inst.inputs, inst.outputs)
            assert ref == inst
            expected.append(ref)
            cg = cg.extend([ref])
        assert keys == tuple(i.key for i in expected)
        assert objects == tuple(o for i in expected for o in i.outputs)
        certs = []
        for inst in expected:
            s = schemas[inst.stream]
            b = dict(zip(s.inputs + s.outputs, inst.inputs + inst.outputs, strict=True))
            certs += [(c.predicate, substitute(c.args, b)) for c in s.certified]
        assert certified == tuple(certs)
        assert space._universe_of(node) == space._universe_of(node.parent) + objects
        assert node.action is action  # built once, then kept
        checked += lazy and bool(keys)
    assert checked > 10


def test_priorities_read_the_same_keys_as_the_built_instances() -> None:
    space = SkeletonSpace(_problems()["stacking-4"])
    table = InMemoryFeasibility()
    nodes = _layers(space, 2)[1:]
    for i, n in enumerate(nodes):  # some failures on some keys
        for k in n.stream_keys[:: i % 3 + 1]:
            table.record(k, success=i % 2 == 0)
    priority = LazyAStarPriority(space, table)
    costs = [priority.cost(n) for n in nodes]
    assert any(n._action is None for n in nodes), "the costs were read without the instances"
    for n, c in zip(nodes, costs, strict=True):
        keys = action_stream_keys(n)
        assert keys == tuple(inst.key for inst in n.action.streams)
        assert phi_of_keys(keys, table) == phi(n.action, table)
        assert c == 1.0 / phi(n.action, table)
    assert len({c for c in costs}) > 1


@pytest.mark.parametrize("name", sorted(_problems()))
def test_sibling_signatures_from_heads_equal_the_full_ones(name: str) -> None:
    """The sibling test compares instance keys only when the head (action, parameter keys,
    duplicate marks) matches: the heads and lazily computed keys equal the CG's, and no two
    children of an expansion share a full signature (what the eager test dropped)."""
    space = SkeletonSpace(_problems()[name])
    for node in _layers(space, 3):
        if not node.expanded:
            continue
        sigs = set()
        for c in space.children(node):
            action, sp = c.action, c._spec
            assert action is not None and sp is not None
            keys = tuple(inst.key for inst in action.streams)
            assert sp.recipe.ikeys(sp.okeys) == keys
            binding = {p: a for p, a in zip(action.parameters, action.args, strict=True)}
            # the head from the parent's view: stream-only parameters are the new objects
            parent_binding = {p: a for p, a in binding.items() if a not in set(c.new_objects)}
            base, out_keys = sp.recipe.head(sp.okeys, parent_binding, space.object_keys)
            assert base == (action.name, tuple(space.key_of(a) for a in action.args))
            assert out_keys == tuple(space.key_of(o) for o in c.new_objects)
            marks = tuple(space.duplicate_ids.get(a, "") for a in action.args)
            sig = (base, tuple(sorted(keys)), marks)
            assert sig not in sigs
            sigs.add(sig)


@pytest.mark.parametrize("name", sorted(_problems()))
def test_the_goal_test_equals_the_full_fact_base_s(name: str) -> None:
    # a state lacking one of the goal's ground fluent atoms is told without its fact base
    # being built; every answer is that of the goal formula on the node's whole fact base
    problem = _problems()[name]
    space = SkeletonSpace(problem)
    tested: list[SkeletonNode] = []
    unbuilt: list[SkeletonNode] = []  # goal tests answered without the node's fact base

    def f(node: SkeletonNode) -> float:
        return node.depth + space.heuristic(node)

    class Tested:
        def __getattr__(self, attr: str) -> object:
            return getattr(space, attr)

        def is_goal(self, node: SkeletonNode) -> bool:
            tested.append(node)
            goal = space.is_goal(node)
            if node._kb is None:
                unbuilt.append(node)
            return goal

    result = best_first_search(Tested(), f)  # type: ignore[arg-type]
    assert result.status == "solved" and result.node is not None
    for node in tested:
        assert node._goal == holds(space.goal, {}, space._kb(node), space._universe_of(node))
    assert result.node._goal is True
    # the golden problems whose goals name fluent facts (not derived or quantified ones)
    assert bool(unbuilt) == (name in ("pickplace-3", "stacking-4"))
