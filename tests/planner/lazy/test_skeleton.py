"""The LAZY search space (planner.skeleton): memoisation, goal test, state keys, determinism."""

from __future__ import annotations

from lazytamp.planner.lazy.skeleton import GroundAction, SkeletonSpace
from lazytamp.planner.pddl.model import And, Not
from lazytamp.planner.search import beam_search, best_first_search
from tests.planner.pickplace_problem import atom, make_problem


def _astar(space: SkeletonSpace):
    return lambda n: (n.depth + space.heuristic(n), n.node_id)


def _path(space, texts):
    node = space.root()
    for t in texts:
        node = next(c for c in space.children(node) if str(c.action).startswith(t))
    return node


def test_second_search_expands_no_node_twice():
    expanded: list[int] = []
    space = SkeletonSpace(
        make_problem(3, locked=(), goal=And((atom("on", "b1", "blue"), atom("on", "b2", "blue")))),
        on_expand=lambda node, kids: expanded.append(node.node_id),
    )
    first = best_first_search(space, _astar(space))
    assert first.status == "solved"
    n1, g1 = space.expansions, space.generated
    assert n1 == len(expanded) == len(set(expanded)) > 0
    second = best_first_search(space, _astar(space))
    assert second.node is first.node  # the same tree, the same goal node
    assert space.expansions == n1 and space.generated == g1  # nothing recomputed
    assert len(expanded) == n1
    third = beam_search(space, _astar(space), 2)
    assert third.status == "solved"
    assert len(expanded) == len(set(expanded)) == space.expansions
    root = space.root()
    assert space.children(root) is space.children(root)


def test_skeleton_and_ground_action():
    space = SkeletonSpace(make_problem(2))
    result = best_first_search(space, _astar(space))
    assert result.status == "solved"
    skel = result.node.skeleton()
    assert [str(a) for a in skel] == ["(pick b1 p1 #o0 #o1)", "(place b1 #o2 #o0 #o3 blue)"]
    assert all(isinstance(a, GroundAction) for a in skel)
    assert skel[1].binding() == {"?b": "b1", "?p": "#o2", "?g": "#o0", "?q": "#o3", "?r": "blue"}
    assert result.node.depth == 2 and result.node.parent.action is skel[0]
    # The goal node's CG is the union of a.streams along the skeleton, in order.
    assert result.node.cg.instances == skel[0].streams + skel[1].streams


def test_node_ids_and_names_are_deterministic():
    def run() -> list[tuple[int, str, tuple[str, ...]]]:
        space = SkeletonSpace(make_problem(3))
        best_first_search(space, _astar(space))
        out = []
        stack = [space.root()]
        while stack:
            n = stack.pop()
            out.append(
                (
                    n.node_id,
                    str(n.action),
                    tuple(s.key for s in n.action.streams) if n.action else (),
                )
            )
            if n.expanded:
                stack.extend(space.children(n))
        return sorted(out)

    a, b = run(), run()
    assert a == b
    ids = [x[0] for x in a]
    assert ids == list(range(len(ids)))  # 0 for the root, then creation order without gaps


def test_goal_test_with_derived_predicates_and_negation():
    goal = And((atom("on", "b1", "red"), Not(atom("locked", "b2"))))
    space = SkeletonSpace(make_problem(2, goal=goal), heuristic="zero")
    root = space.root()
    assert not space.is_goal(root)  # On(b1, red) holds (derived), but b2 is locked
    unlock = _path(space, ["(unlock b2)"])
    assert space.is_goal(unlock)
    pick = _path(space, ["(unlock b2)", "(pick b1"])
    assert not space.is_goal(pick)  # b1 in hand: On(b1, red) no longer derived
    back = next(c for c in space.children(pick) if c.action.args[-1] == "red")
    assert space.is_goal(back)  # placed at a sampled pose on red: Supported comes from the CG


def test_state_key_replaces_optimistic_objects_by_cg_keys():
    space = SkeletonSpace(make_problem(2), heuristic="zero")
    a = _path(space, ["(unlock b2)", "(sweep blue)", "(pick b1"])
    b = _path(space, ["(sweep blue)", "(unlock b2)", "(pick b1"])
    assert a is not b and a.facts != b.facts  # different optimistic grasps ...
    assert space.state_key(a) == space.state_key(b)  # ... with the same CG key
    # the key is the sorted tuple of the distinct key facts (SkeletonSpace.state_key)
    assert space.state_key(a) == tuple(
        sorted(
            {
                ("holding", ("b1", "sample-grasp(b1)[0]")),
                ("atpose", ("b2", "p2")),
                ("swept", ("blue",)),
            }
        )
    )
    c = _path(space, ["(unlock b2)", "(pick b2"])
    assert space.state_key(c) != space.state_key(a)
    # Placing b1 on blue or red: different keys (the sampled pose's CG differs).
    p = _path(space, ["(pick b1"])
    keys = {space.state_key(k) for k in space.children(p) if k.action.name == "place"}
    assert len(keys) == 2


def test_children_that_differ_only_by_fresh_names_are_generated_once():
    space = SkeletonSpace(make_problem(2), heuristic="zero")
    pick = _path(space, ["(pick b1"])
    places = [c for c in space.children(pick) if c.action.name == "place"]
    assert sorted(c.action.args[-1] for c in places) == ["blue", "red"]


BAD_DOMAIN = """(define (domain bad)
  (:requirements :strips :negative-preconditions)
  (:predicates (Block ?b) (Grasp ?b ?g) (Holding ?b ?g) (HandEmpty))
  (:action pick
    :parameters (?b ?g)
    :precondition (and (Block ?b) (HandEmpty)
                       (not (Grasp ?b ?g)))
    :effect (and (Holding ?b ?g) (not (HandEmpty)))))
"""
BAD_STREAMS = """(define (stream bad)
  (:stream sample-grasp :inputs (?b) :domain (Block ?b) :outputs (?g) :certified (Grasp ?b ?g)))
"""


def test_unsupported_use_of_a_certified_predicate_is_a_located_error():
    import pytest

    from lazytamp.planner.pddl.model import PDDLError
    from lazytamp.planner.pddl.parser import parse_domain, parse_streams
    from lazytamp.planner.structs import PDDLStreamProblem

    domain = parse_domain(BAD_DOMAIN, "bad.pddl")
    streams = parse_streams(BAD_STREAMS, "bad-stream.pddl", domain)
    problem = PDDLStreamProblem(
        domain,
        streams,
        {},
        frozenset({atom("block", "b1"), atom("handempty")}),
        atom("holding", "b1", "g"),
    )
    with pytest.raises(
        PDDLError,
        match=r"action pick: \(not \(grasp \.\.\.\)\) is a negated test only when a test "
        r"certifies grasp: stream sample-grasp has outputs",
    ) as err:
        SkeletonSpace(problem)
    assert str(err.value).startswith("bad.pddl:7:")


_DETERMINISM_SCRIPT = """
import sys
sys.path.insert(0, {here!r})
from tests.planner.pickplace_problem import atom, make_problem
from lazytamp.planner.pddl.model import And
from lazytamp.planner.search import best_first_search
from lazytamp.planner.lazy.skeleton import SkeletonSpace
goal = And((atom("on", "b1", "blue"), atom("on", "b3", "red"), atom("welded", "b1")))
space = SkeletonSpace(make_problem(4, weldable=("b1",), goal=goal, extra_regions=("green",)))
res = best_first_search(space, lambda n: (n.depth + space.heuristic(n), n.node_id))
print([str(a) for a in res.node.skeleton()])
print([s.key for a in res.node.skeleton() for s in a.streams])
print(space.expansions, space.generated, space._next_object)
"""


def test_same_result_under_different_hash_seeds():
    """Node ids, optimistic names and the skeleton do not depend on str hashing."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parents[3])
    outs = []
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        proc = subprocess.run(
            [sys.executable, "-c", _DETERMINISM_SCRIPT.format(here=here)],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr
        outs.append(proc.stdout)
    assert outs[0] == outs[1]
    assert "(weld b1" in outs[0]


def test_spaces_of_different_domains_share_no_compiled_children():
    """Actions without streams in two domains with the same action name but different
    parameters: each space builds its own children (compiled recipes are per space)."""
    from lazytamp.planner.pddl import parse_domain
    from lazytamp.planner.pddl.model import StreamFile
    from lazytamp.planner.structs import PDDLStreamProblem

    def space(params: str, pre: str, init: set) -> SkeletonSpace:
        domain = parse_domain(
            f"(define (domain d) (:predicates (p ?x) (q ?x ?y) (done ?x))"
            f" (:action go :parameters ({params}) :precondition {pre} :effect (done ?a)))"
        )
        problem = PDDLStreamProblem(
            domain, StreamFile("none", ()), {}, frozenset(init), atom("done", "z")
        )
        return SkeletonSpace(problem, heuristic="zero")

    one = space("?a", "(p ?a)", {atom("p", "a1")})
    two = space("?b ?a", "(q ?b ?a)", {atom("q", "b1", "a2"), atom("q", "b2", "a2")})
    assert [str(c.action) for c in one.children(one.root())] == ["(go a1)"]
    # (the children differ in ?b only: a recipe of the first domain would merge them)
    assert [str(c.action) for c in two.children(two.root())] == ["(go b1 a2)", "(go b2 a2)"]
