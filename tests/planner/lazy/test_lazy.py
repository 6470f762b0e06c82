"""Algorithm 1 (lazy bi-level search) over a hand-built search space: feedback, deadline, cancel,
determinism, event order and search-tree persistence.  The same behaviour on real PDDLStream
domains is tested in tests/domains/."""

from __future__ import annotations

import threading
import time

from lazytamp.planner.lazy.algorithm import ExpansionRelay, lazy_on_space
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.pddl.model import And, Domain, StreamFile
from lazytamp.planner.samplers import from_gen_fn
from lazytamp.planner.structs import LazyConfig, PDDLStreamProblem
from tests.planner.lazy_fake_space import FakeSpace

# s0 --direct(narrow)--> goal            (1 action; its stream never succeeds)
# s0 --up(wide)--> m --down(wide)--> goal (2 actions; streams succeed)
GRAPH = {
    "s0": [
        ("direct", ("x",), [("narrow", ("x",), 1)], "goal"),
        ("up", ("x",), [("wide", ("x",), 1)], "m"),
        ("loop", ("x",), [], "s1"),
    ],
    "m": [("down", ("x",), [("wide2", ("^0",), 1)], "goal")],
    "s1": [("back", ("x",), [], "s2")],
    "s2": [("on", ("x",), [], "s3")],
}


def _counter():
    n = 0
    while True:
        n += 1
        yield (n,)


def _never(*_):
    while True:
        yield None


def _problem(narrow=_never):
    domain = Domain("d", frozenset(), {"object": None}, {}, {}, {}, ())
    streams = {
        "narrow": from_gen_fn(narrow),
        "wide": from_gen_fn(lambda x: _counter()),
        "wide2": from_gen_fn(lambda y: ((y * 10,) for _ in iter(int, 1))),
    }
    return PDDLStreamProblem(domain, StreamFile("s", ()), streams, frozenset(), And(()), {"x": 0})


def _run(config=None, *, time_limit=2.0, seed=0, cancel=None, events=None, problem=None):
    config = config or LazyConfig()
    relay = ExpansionRelay() if events is not None else None
    space = FakeSpace(GRAPH, "s0", {"goal"}, h={"s0": 1.0, "m": 1.0}, on_expand=relay)
    res = lazy_on_space(
        space,
        problem or _problem(),
        config,
        time_limit=time_limit,
        seed=seed,
        cancel=cancel,
        on_event=None if events is None else events.append,
        relay=relay,
    )
    return res, space


def test_feedback_switches_skeleton_and_solves():
    res, space = _run(LazyConfig(n_max=3))
    assert res.status == "solved", res.message
    assert [a.name for a in res.plan] == ["up", "down"]
    assert res.plan[1].values == {"?p0": 0, "?p1": 10}  # x is initial, #o of down bound to 10
    assert res.stats.skeletons >= 2 and res.stats.stream_evaluations > 3


def test_without_feedback_the_same_skeleton_is_retried_until_the_deadline():
    t0 = time.perf_counter()
    res, space = _run(LazyConfig(n_max=3, feedback=False), time_limit=0.5)
    assert res.status == "deadline" and res.plan is None
    assert time.perf_counter() - t0 < 1.0
    assert res.stats.skeletons > 10
    assert "time limit" in res.message


def test_max_skeletons_and_no_skeleton():
    res, _ = _run(LazyConfig(n_max=2, feedback=False, max_skeletons=3))
    assert res.status == "max_skeletons" and res.stats.skeletons == 3
    space = FakeSpace({"s0": [("loop", ("x",), [], "s1")]}, "s0", {"goal"})
    res = lazy_on_space(space, _problem(), LazyConfig(), time_limit=1.0)
    assert res.status == "no_skeleton" and res.stats.skeletons == 0


def test_cancel_from_another_thread_returns_quickly():
    cancel = threading.Event()
    out = {}

    def target():
        out["res"] = _run(LazyConfig(feedback=False), time_limit=30.0, cancel=cancel)[0]

    th = threading.Thread(target=target)
    th.start()
    time.sleep(0.3)
    t0 = time.perf_counter()
    cancel.set()
    th.join(5.0)
    assert not th.is_alive()
    assert time.perf_counter() - t0 < 0.5
    assert out["res"].status == "cancelled"


def _strip(events):
    return [{k: v for k, v in e.to_dict().items() if k != "t"} for e in events]


def test_same_seed_same_result_and_events_in_order():
    def rnd_narrow(x):
        import random

        rng = random.Random(x)
        while True:
            yield (1,) if rng.random() < 0.05 else None

    runs = []
    for _ in range(2):
        events = []
        res, _ = _run(LazyConfig(n_max=2), seed=7, events=events, problem=_problem(rnd_narrow))
        runs.append((res, _strip(events)))
    (r1, e1), (r2, e2) = runs
    assert r1.status == r2.status == "solved"
    assert [(a.name, a.values) for a in r1.plan] == [(a.name, a.values) for a in r2.plan]
    assert e1 == e2
    kinds = [e["kind"] for e in e1]
    assert kinds[0] == "node_expanded" and kinds[-1] == "solved"
    first_sk = kinds.index("skeleton_found")
    assert kinds[first_sk + 1] == "refinement_started"
    assert kinds[first_sk + 2] == "stream_evaluated"
    assert kinds[first_sk + 3] == "feasibility_updated"
    assert "refinement_failed" in kinds
    assert kinds.index("refinement_failed") < len(kinds) - 1
    sk = [e for e in e1 if e["kind"] == "skeleton_found"]
    assert sk[0]["actions"] == ["(direct x #o0)"]
    assert sk[0]["cg"][0]["key"] == "narrow(x)"
    assert [e["skeleton_id"] for e in sk] == list(range(len(sk)))


def test_search_tree_persists_no_node_expanded_twice():
    events = []
    res, space = _run(LazyConfig(n_max=2), events=events)
    assert res.status == "solved" and res.stats.skeletons >= 2
    assert len(space.expanded_ids) == len(set(space.expanded_ids))
    assert space.children_calls > space.expansions  # later iterations re-traverse the cached tree
    expanded = [e.node_id for e in events if e.kind == "node_expanded"]
    assert expanded == space.expanded_ids
    assert res.stats.expansions == space.expansions


def test_starts_from_a_given_feasibility_table():
    table = InMemoryFeasibility({"narrow(x)": (50, 0)})
    space = FakeSpace(GRAPH, "s0", {"goal"}, h={"s0": 1.0, "m": 1.0})
    res = lazy_on_space(space, _problem(), LazyConfig(), time_limit=2.0, feasibility=table)
    assert res.status == "solved" and res.stats.skeletons == 1  # Φ already steers away
    assert table.attempts("wide(x)") >= 1


def test_levints_and_beam_also_switch_with_feedback():
    for cfg in (
        LazyConfig(priority="levints", n_max=3),
        LazyConfig(search="beam", beam_width=2, n_max=3),
    ):
        res, _ = _run(cfg)
        assert res.status == "solved", (cfg, res.message)
        assert [a.name for a in res.plan] == ["up", "down"]


def test_a_skeleton_found_again_goes_on_from_its_kept_prefix():
    # s0 --a(once)--> m --b(late(^0))--> goal: "once" gives one sample and then none, "late"
    # fails on its first call per input.  Without feedback the search finds [a, b] every time;
    # its second refinement can only succeed from the first one's grounding of a.
    def once():
        yield (1,)
        while True:
            yield None

    def late(x):
        yield None
        while True:
            yield (x + 1,)

    graph = {
        "s0": [("a", ("x",), [("once", (), 1)], "m")],
        "m": [("b", ("x",), [("late", ("^0",), 1)], "goal")],
    }
    domain = Domain("d", frozenset(), {"object": None}, {}, {}, {}, ())
    streams = {"once": from_gen_fn(once), "late": from_gen_fn(late)}
    problem = PDDLStreamProblem(domain, StreamFile("s", ()), streams, frozenset(), And(()), {})

    def run(keep):
        space = FakeSpace(graph, "s0", {"goal"})
        config = LazyConfig(n_max=1, feedback=False, max_skeletons=5, keep_groundings=keep)
        return lazy_on_space(space, problem, config, time_limit=2.0)

    res = run(True)
    assert res.status == "solved" and res.stats.skeletons == 2, res.message
    assert [a.values["?p1"] for a in res.plan] == [1, 2]
    res = run(False)
    assert res.status == "max_skeletons", res.message
