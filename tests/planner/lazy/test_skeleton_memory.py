"""The search tree's memory savings keep its content: certified facts rebuilt on demand equal
the stream declarations' certified atoms over each instance, equal CG keys are one string, and the
state key (a sorted tuple, not a frozenset) holds the distinct key facts."""

from __future__ import annotations

from lazytamp.planner.lazy.lifted import substitute
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from tests.planner.pickplace_problem import make_problem


def _tree(space: SkeletonSpace, depth: int) -> list:
    nodes, layer = [space.root()], [space.root()]
    for _ in range(depth):
        layer = [c for n in layer for c in space.children(n)]
        nodes += layer
    return nodes


def test_new_certified_is_the_certified_atoms_of_the_action_streams() -> None:
    problem = make_problem(3, locked=())
    schemas = {s.name: s for s in problem.streams.streams}
    space = SkeletonSpace(problem)
    nodes = _tree(space, 2)
    checked = 0
    for n in nodes[1:]:
        expected = []
        for inst in n.action.streams:
            s = schemas[inst.stream]
            b = dict(zip(s.inputs + s.outputs, inst.inputs + inst.outputs, strict=True))
            expected += [(c.predicate, substitute(c.args, b)) for c in s.certified]
        assert n.new_certified == tuple(expected), n
        checked += bool(expected)
    assert checked > 10


def test_equal_cg_keys_in_different_nodes_are_one_string() -> None:
    space = SkeletonSpace(make_problem(3, locked=()))
    by_key: dict[str, list[int]] = {}
    for n in _tree(space, 2)[1:]:
        for inst in n.action.streams:
            by_key.setdefault(inst.key, []).append(id(inst.key))
    shared = [ids for ids in by_key.values() if len(ids) > 1]
    assert shared, "some instance key recurs across nodes"
    assert all(len(set(ids)) == 1 for ids in shared)
    values = list(space.object_keys.values())
    assert len({id(v) for v in values}) == len(set(values))


def test_state_key_is_the_sorted_distinct_key_facts() -> None:
    space = SkeletonSpace(make_problem(3, locked=()))
    for n in _tree(space, 2):
        key = space.state_key(n)
        expected = {space._fact_keys[f] for f in n.facts}
        assert key == tuple(sorted(expected)) and len(set(key)) == len(key)


def test_generated_nodes_drop_their_facts_and_rebuild_the_same() -> None:
    space = SkeletonSpace(make_problem(3, locked=()))
    kids = space.children(space.root())
    before = [c.facts for c in kids]
    for c in kids:
        space.state_key(c)
        space.heuristic(c)
    assert all(c._facts is None for c in kids)  # dropped once key and h are known
    assert [c.facts for c in kids] == before  # rebuilt from the parent and the delta
    assert space.root().facts is not None  # the root (and expanded nodes) keep theirs
