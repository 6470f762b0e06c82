"""Regression guard for LAZY's successor function (planner.skeleton, planner.streams).

Paper, Section "Lazy Stream Instantiation in Skeleton Search".  The expansion hot path is
tuned for speed; its behaviour must not move.  ``data/skeleton_golden.json`` records, for a few
problems, the exact children (node ids, ground actions with their optimistic names, a.streams
with their CG keys, certified-fact-free fluent states, state keys, h_add values, goal tests) of
the first expansions in node-id order, and a SHA-256 digest of the same record over a longer
A* run.  It was written by the implementation *before* the speed-ups (commit 4bb176f), so any
change of order, naming, CG keys or pruning fails here.

Regenerate only for an intended behaviour change:
    .venv/bin/python tests/planner/test_skeleton_golden.py --write
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from lazytamp.planner.lazy.skeleton import SkeletonNode, SkeletonSpace
from lazytamp.planner.pddl.model import And, Atom, StreamSchema
from lazytamp.planner.pddl.parser import load_domain, load_streams
from lazytamp.planner.search import best_first_search
from lazytamp.planner.structs import PDDLStreamProblem
from tests.planner.pickplace_problem import atom, make_problem

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "data" / "skeleton_golden.json"
SNAPSHOT = HERE / "data" / "rearrangement_snapshot"  # frozen copy of the 7-DoF domain's PDDL


def _a(pred: str, *args: str) -> Atom:
    return Atom(pred, tuple(args))


def stacking_problem(n: int, goal_blocks: int) -> PDDLStreamProblem:
    """Blocks on two tables, to be moved onto a third (the bench's rearrangement problem)."""
    domain = load_domain(SNAPSHOT / "domain.pddl")
    streams = load_streams(SNAPSHOT / "stream.pddl", domain)
    tables = ("red", "blue", "green", "purple")
    init = {_a("handempty"), _a("conf", "q0"), _a("atconf", "q0")}
    init |= {_a("table", t) for t in tables}
    for i in range(1, n + 1):
        b, p, t = f"b{i}", f"p{i}", tables[i % 2]
        init |= {_a("block", b), _a("pose", b, p), _a("atpose", b, p), _a("clear", b)}
        init |= {_a("supported", b, p, t), _a("on", b, t)}
    goal = And(tuple(_a("on", f"b{i}", "green") for i in range(1, goal_blocks + 1)))
    return PDDLStreamProblem(domain, streams, {}, frozenset(init), goal, name=f"stack-{n}")


def alternatives_problem() -> PDDLStreamProblem:
    """Pickplace with a second placement stream whose input ?o no goal mentions: two achievers
    for Supported (several stream plans per action) and inputs bound by domain facts."""
    base = make_problem(
        3, locked=(), goal=And((atom("on", "b1", "blue"), atom("on", "b2", "blue")))
    )
    near = StreamSchema(
        "sample-pose-near",
        ("?b", "?r", "?o"),
        (Atom("block", ("?b",)), Atom("region", ("?r",)), Atom("block", ("?o",))),
        ("?p",),
        (Atom("pose", ("?b", "?p")), Atom("supported", ("?b", "?p", "?r"))),
    )
    streams = replace(base.streams, streams=(*base.streams.streams, near))
    return replace(base, streams=streams, name="pickplace-alternatives")


def _problems() -> dict[str, PDDLStreamProblem]:
    return {
        "alternatives-3": alternatives_problem(),
        # derived On / Busy, negative preconditions, a lock, an existential weld spot
        "pickplace-3": make_problem(
            3,
            locked=("b2",),
            weldable=("b1",),
            goal=And((atom("on", "b1", "blue"), atom("welded", "b1"), atom("swept", "red"))),
        ),
        "pickplace-4": make_problem(
            4, locked=(), goal=And(tuple(atom("on", f"b{i}", "blue") for i in (1, 2, 3, 4)))
        ),
        # atconf changes every step; per-object trajectory and pose tests
        "stacking-4": stacking_problem(4, 4),
    }


def _record(space: SkeletonSpace, node: SkeletonNode) -> list:
    kids = space.children(node)
    out = []
    for c in kids:
        out.append(
            [
                c.node_id,
                str(c.action),
                list(c.action.parameters),
                [[str(s), s.key] for s in c.action.streams],
                sorted(f"{p}{list(a)}" for p, a in c.facts),
                sorted(f"{p}{list(a)}" for p, a in space.state_key(c)),
                space.heuristic(c),
                space.is_goal(c),
            ]
        )
    return [node.node_id, out]


def _first_expansions(problem: PDDLStreamProblem, count: int, heuristic: str = "hadd") -> list:
    """Expand nodes in node-id order (breadth first over creation), ``count`` of them."""
    space = SkeletonSpace(problem, heuristic=heuristic)
    queue = [space.root()]
    records = []
    i = 0
    while i < len(queue) and len(records) < count:
        node = queue[i]
        i += 1
        records.append(_record(space, node))
        queue.extend(space.children(node))
    return records


def _astar_digest(problem: PDDLStreamProblem, cap: int) -> tuple[str, int, int]:
    space = SkeletonSpace(problem)
    best_first_search(
        space,
        lambda n: (n.depth + space.heuristic(n), n.node_id),
        should_stop=lambda: space.expansions >= cap,
    )
    h = hashlib.sha256()
    stack = [space.root()]
    while stack:
        n = stack.pop()
        if n.expanded:
            rec = _record(space, n)
            h.update(json.dumps(rec).encode())
            stack.extend(reversed(space.children(n)))
    return h.hexdigest(), space.expansions, space.generated


FIRST = 6
CAP = 40
BREADTH = 60


def _breadth_digest(problem: PDDLStreamProblem) -> str:
    recs = _first_expansions(problem, BREADTH, heuristic="zero")
    return hashlib.sha256(json.dumps(recs).encode()).hexdigest()


def compute() -> dict:
    out = {}
    for name, problem in _problems().items():
        digest, exp, gen = _astar_digest(problem, CAP)
        out[name] = {
            "first": _first_expansions(problem, FIRST),
            "astar_digest": digest,
            "astar_expansions": exp,
            "astar_generated": gen,
            "breadth_digest": _breadth_digest(problem),
        }
    return out


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name", sorted(_problems()))
def test_first_expansions_match_the_recorded_ones(golden: dict, name: str) -> None:
    problem = _problems()[name]
    got = json.loads(json.dumps(_first_expansions(problem, FIRST)))
    want = golden[name]["first"]
    for g, w in zip(got, want, strict=True):
        assert g[0] == w[0]
        assert len(g[1]) == len(w[1]), f"node {w[0]}: {len(g[1])} children, recorded {len(w[1])}"
        for gc, wc in zip(g[1], w[1], strict=True):
            assert gc == wc


@pytest.mark.parametrize("name", sorted(_problems()))
def test_astar_tree_matches_the_recorded_digest(golden: dict, name: str) -> None:
    digest, exp, gen = _astar_digest(_problems()[name], CAP)
    want = golden[name]
    assert (exp, gen) == (want["astar_expansions"], want["astar_generated"])
    assert digest == want["astar_digest"]


@pytest.mark.parametrize("name", sorted(_problems()))
def test_breadth_first_tree_matches_the_recorded_digest(golden: dict, name: str) -> None:
    assert _breadth_digest(_problems()[name]) == golden[name]["breadth_digest"]


if __name__ == "__main__":
    if "--write" in sys.argv:
        GOLDEN.write_text(json.dumps(compute(), indent=1) + "\n")
        print(f"wrote {GOLDEN}")
    else:
        print(json.dumps({k: v["astar_digest"] for k, v in compute().items()}, indent=1))


@pytest.mark.parametrize("threshold", [1, 10**9], ids=["always-compiled", "never-compiled"])
def test_compiled_and_interpreted_recipes_build_the_same_tree(
    golden: dict, threshold: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Child recipes and memo trace checks switch to generated code after some uses; both
    forms must give the recorded trees."""
    import lazytamp.planner.lazy.skeleton as skeleton
    import lazytamp.planner.lazy.streams as streams

    monkeypatch.setattr(skeleton, "_COMPILE_AFTER", threshold)
    monkeypatch.setattr(streams, "_COMPILE_AFTER", threshold)
    for name in ("alternatives-3", "stacking-4"):
        assert _breadth_digest(_problems()[name]) == golden[name]["breadth_digest"]
