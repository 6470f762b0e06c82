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
from lazytamp.planner.lazy.lifted import substitute
from lazytamp.planner.lazy.priority import LazyAStarPriority
from lazytamp.planner.lazy.skeleton import SkeletonNode, SkeletonSpace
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
