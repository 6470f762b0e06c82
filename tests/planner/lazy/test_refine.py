"""Algorithm "Skeleton Refinement": CG order, Φ on every attempt, partial groundings on dead ends."""

from __future__ import annotations

import random

import pytest

from lazytamp.planner.events import Emitter
from lazytamp.planner.lazy.cg import ComputationGraph
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.refine import (
    PartialGroundings,
    refine,
    refine_detailed,
    refinement_steps,
)
from lazytamp.planner.pddl.model import And, Domain, StreamFile
from lazytamp.planner.samplers import SamplerPool, from_fn, from_gen_fn, from_test
from lazytamp.planner.structs import PDDLStreamProblem
from tests.planner.lazy_fake_space import FakeGroundAction


def _problem(stream_map, values=None, deferred=frozenset()):
    domain = Domain("d", frozenset(), {"object": None}, {}, {}, {}, ())
    return PDDLStreamProblem(
        domain,
        StreamFile("s", ()),
        stream_map,
        frozenset(),
        And(()),
        values or {},
        deferred=frozenset(deferred),
    )


def _skeleton(spec):
    """spec: list of (action, [(stream, inputs, n_out)]); '$k.j' = output j of the k-th instance
    of the whole skeleton so far."""
    cg = ComputationGraph()
    all_insts = []
    out = []
    k = 0
    for name, streams in spec:
        insts = []
        for stream, inputs, n_out in streams:
            ins = []
            for x in inputs:
                if x.startswith("$"):
                    i, j = x[1:].split(".")
                    ins.append(all_insts[int(i)].outputs[int(j)])
                else:
                    ins.append(x)
            outs = tuple(f"#o{k + n}" for n in range(n_out))
            k += n_out
            inst = cg.make_instance(stream, tuple(ins), outs)
            cg = cg.extend([inst])
            insts.append(inst)
            all_insts.append(inst)
        args = tuple(o for i in insts for o in i.outputs)
        out.append(
            FakeGroundAction(name, args, tuple(f"?p{n}" for n in range(len(args))), tuple(insts))
        )
    return out


def test_backtracks_to_recorded_partial_grounding_on_dead_end():
    # a0: g() -> x   (1, 2, 3, ...)
    # a1: h(x) -> y  succeeds only for x == 1
    # a2: k(y) -> z  fails on its first call for a given y, succeeds on the second
    def g():
        n = 0
        while True:
            n += 1
            yield (n,)

    def h(x):
        while True:
            yield (f"h{x}",) if x == 1 else None

    def k(y):
        yield None
        while True:
            yield (f"k{y}",)

    problem = _problem({"g": from_gen_fn(g), "h": from_gen_fn(h), "k": from_gen_fn(k)})
    sk = _skeleton(
        [("a0", [("g", (), 1)]), ("a1", [("h", ("$0.0",), 1)]), ("a2", [("k", ("$1.0",), 1)])]
    )
    table = InMemoryFeasibility()
    events = []
    res = refine_detailed(sk, 5, table, problem, emitter=Emitter(events.append))
    # pass 1: x=1, y=h1, k(h1) fails and a2 has no partial grounding -> dead end at index 2
    # pass 2: x=2, h(2) fails -> reuse a1's partial grounding {x: 1, y: h1}; k(h1) now succeeds
    assert res.success and res.passes == 2
    assert res.bindings == {"#o0": 1, "#o1": "h1", "#o2": "kh1"}
    assert res.failed_index == 2
    assert table.attempts("g()") == 2 and table.successes("g()") == 2
    assert (table.attempts("h(g()[0])"), table.successes("h(g()[0])")) == (2, 1)
    assert (table.attempts("k(h(g()[0])[0])"), table.successes("k(h(g()[0])[0])")) == (2, 1)
    # the events carry the raw stream values; to_dict() renders them JSON-safe
    evaluated = [
        (d["stream"], d["inputs"], d["outputs"])
        for d in (e.to_dict() for e in events)
        if d["kind"] == "stream_evaluated"
    ]
    assert evaluated == [
        ("g", [], [1]),
        ("h", [1], ["h1"]),
        ("k", ["h1"], None),
        ("g", [], [2]),
        ("h", [2], None),
        ("k", ["h1"], ["kh1"]),
    ]
    assert [e.kind for e in events].count("feasibility_updated") == 6


def test_dead_end_without_partial_grounding_returns_none_and_deepest_action():
    problem = _problem(
        {
            "g": from_fn(lambda: (7,)),
            "ok": from_test(lambda x: x == 7),
            "never": from_test(lambda x: False),
        },
        values={"b1": (0.5, 0.25)},
    )
    sk = _skeleton(
        [
            ("pick", [("g", (), 1), ("ok", ("$0.0",), 0)]),
            ("place", [("never", ("b1",), 0)]),
        ]
    )
    table = InMemoryFeasibility()
    res = refine_detailed(sk, 4, table, problem)
    assert res.bindings is None and res.failed_index == 1 and res.passes == 4
    assert refine(sk, 4, InMemoryFeasibility(), problem) is None
    # every attempt counted (the test stream is deterministic but still an attempt each pass)
    assert table.attempts("never(b1)") == 4 and table.successes("never(b1)") == 0
    assert table.attempts("g()") == 4


def test_initial_objects_enter_as_values_and_sampler_errors_are_failed_evaluations():
    seen = []

    def boom(p):
        seen.append(p)
        raise RuntimeError("no IK")

    problem = _problem({"ik": from_fn(boom)}, values={"p1": (1.0, 2.0)})
    sk = _skeleton([("move", [("ik", ("p1",), 1)])])
    events = []
    table = InMemoryFeasibility()
    res = refine_detailed(sk, 2, table, problem, emitter=Emitter(events.append), skeleton_id=3)
    assert res.bindings is None
    assert seen == [(1.0, 2.0)] * 2  # a raising sampler is retried on the next pass
    ev = [e for e in events if e.kind == "stream_evaluated"]
    assert ev[0].error == "the sampler of stream 'ik' (instance ik(p1)) raised RuntimeError: no IK"
    assert ev[0].outputs is None
    assert ev[0].skeleton_id == 3 and ev[0].inputs == ((1.0, 2.0),) and ev[0].cg_key == "ik(p1)"
    assert ev[0].to_dict()["inputs"] == [[1.0, 2.0]]
    assert table.attempts("ik(p1)") == 2


def test_wrong_output_arity_is_a_failure_and_stop_is_honoured():
    problem = _problem({"g": from_fn(lambda: (1, 2))})
    sk = _skeleton([("a", [("g", (), 1)])])
    events = []
    assert (
        refine_detailed(
            sk, 1, InMemoryFeasibility(), problem, emitter=Emitter(events.append)
        ).bindings
        is None
    )
    assert "returned 2 values, expected 1" in events[0].error
    res = refine_detailed(sk, 3, InMemoryFeasibility(), problem, should_stop=lambda: True)
    assert res.stopped and res.evaluations == 0


def test_pool_keeps_generators_across_refinements_and_rng_picks_partial():
    calls = []

    def g():
        n = 0
        while True:
            n += 1
            calls.append(n)
            yield (n,)

    problem = _problem({"g": from_gen_fn(g), "bad": from_test(lambda x: False)})
    sk = _skeleton([("a", [("g", (), 1)])])
    pool = SamplerPool(problem.stream_map)
    table = InMemoryFeasibility()
    r1 = refine(sk, 1, table, problem, pool=pool, rng=random.Random(0))
    r2 = refine(sk, 1, table, problem, pool=pool, rng=random.Random(0))
    assert (r1, r2) == ({"#o0": 1}, {"#o0": 2})  # same instance: new samples, not a restart
    with pytest.raises(ValueError, match="n_max"):
        refine(sk, 0, table, problem)


def _motion_skeleton():
    # a0: grasp() -> g; kin0(g), a cheap test; motion(g) -> t (deferred); traj-ok(t) reads t
    # a1: place() -> p; motion(p) -> u (deferred); kin-ok(g, p), a cheap test after it in CG order
    return _skeleton(
        [
            (
                "a0",
                [
                    ("grasp", (), 1),
                    ("motion", ("$0.0",), 1),
                    ("traj-ok", ("$1.0",), 0),
                    ("kin0", ("$0.0",), 0),
                ],
            ),
            ("a1", [("place", (), 1), ("motion", ("$4.0",), 1), ("kin-ok", ("$0.0", "$4.0"), 0)]),
        ]
    )


def test_deferred_streams_and_their_readers_come_after_their_action_s_other_streams():
    sk = _motion_skeleton()
    steps = refinement_steps(sk, frozenset({"motion"}))
    assert [(i, [inst.stream for inst in insts]) for i, insts in steps] == [
        (0, ["grasp", "kin0"]),
        (0, ["motion", "traj-ok"]),
        (1, ["place", "kin-ok"]),
        (1, ["motion"]),
    ]
    # without deferred streams: one step per action, the paper's order
    assert [(i, [inst.stream for inst in insts]) for i, insts in refinement_steps(sk)] == [
        (0, ["grasp", "motion", "traj-ok", "kin0"]),
        (1, ["place", "motion", "kin-ok"]),
    ]


def _motion_problem(kin_ok, deferred):
    planned = []

    def motion(x):  # a new trajectory each call
        while True:
            planned.append(x)
            yield (f"t{x}",)

    problem = _problem(
        {
            "grasp": from_fn(lambda: (1,)),
            "motion": from_gen_fn(motion),
            "traj-ok": from_test(lambda t: True),
            "kin0": from_test(lambda g: True),
            "place": from_fn(lambda: (2,)),
            "kin-ok": from_test(kin_ok),
        },
        deferred=deferred,
    )
    return problem, planned


def test_a_deferred_motion_is_not_planned_when_its_action_s_cheap_test_fails():
    sk = _motion_skeleton()
    problem, planned = _motion_problem(lambda g, p: False, {"motion"})
    table = InMemoryFeasibility()
    res = refine_detailed(sk, 3, table, problem)
    assert res.bindings is None and res.failed_index == 1 and res.passes == 3
    # a0's motion is planned in every pass (its tests are feedback), a1's never
    assert planned == [1, 1, 1] and table.attempts("motion(place()[0])") == 0
    assert table.attempts("kin-ok(grasp()[0],place()[0])") == 3
    # the paper's order also plans a1's motion in every pass before reaching its test
    problem, planned = _motion_problem(lambda g, p: False, frozenset())
    assert refine_detailed(sk, 3, InMemoryFeasibility(), problem).bindings is None
    assert planned == [1, 2, 1, 2, 1, 2]


def test_deferred_evaluation_binds_the_same_values():
    sk = _motion_skeleton()
    problem, planned = _motion_problem(lambda g, p: True, {"motion"})
    deferred = refine_detailed(sk, 2, InMemoryFeasibility(), problem)
    problem, _ = _motion_problem(lambda g, p: True, frozenset())
    plain = refine_detailed(sk, 2, InMemoryFeasibility(), problem)
    assert deferred.bindings == plain.bindings == {"#o0": 1, "#o1": "t1", "#o2": 2, "#o3": "t2"}
    assert planned == [1, 2] and deferred.evaluations == plain.evaluations == 7


def _once_then_never():
    yield (1,)
    while True:
        yield None


def _fails_first_per_input(x):
    yield None
    while True:
        yield (x * 10,)


def test_kept_partial_groundings_carry_a_prefix_to_the_next_refinement():
    # a0: g() -> x gives 1 once, then nothing; a1: k(x) -> y fails on its first call per x.
    # Refinement 1 grounds a0 with x = 1 and fails at a1; refinement 2 gets no new x: alone it
    # is a dead end at a0, with the kept grounding it goes on from x = 1 and k(1) succeeds.
    def run(partials):
        problem = _problem(
            {"g": from_gen_fn(_once_then_never), "k": from_gen_fn(_fails_first_per_input)}
        )
        sk = _skeleton([("a0", [("g", (), 1)]), ("a1", [("k", ("$0.0",), 1)])])
        pool = SamplerPool(problem.stream_map)
        table = InMemoryFeasibility()
        kw = {"pool": pool, "rng": random.Random(0), "partials": partials}
        first = refine_detailed(sk, 1, table, problem, **kw)
        second = refine_detailed(sk, 1, table, problem, **kw)
        return first, second, table

    first, second, table = run(PartialGroundings())
    assert first.bindings is None and first.failed_index == 1
    assert second.bindings == {"#o0": 1, "#o1": 10}
    assert (table.attempts("g()"), table.successes("g()")) == (2, 1)
    first, second, _ = run(None)
    assert first.bindings is None and second.bindings is None and second.failed_index == 0


def test_kept_groundings_serve_only_the_same_prefix():
    problem = _problem(
        {
            "g": from_gen_fn(_once_then_never),
            "h": from_test(lambda: False),
            "k": from_gen_fn(_fails_first_per_input),
            "m": from_fn(lambda x: (x + 1,)),
        }
    )
    kept = PartialGroundings()
    pool = SamplerPool(problem.stream_map)
    kw = {"pool": pool, "rng": random.Random(0), "partials": kept}
    table = InMemoryFeasibility()
    sk = _skeleton([("a0", [("g", (), 1)]), ("a1", [("k", ("$0.0",), 1)])])
    assert refine_detailed(sk, 1, table, problem, **kw).bindings is None
    # another skeleton through the same first action (same instance, same output) reuses x = 1
    other = _skeleton([("a0", [("g", (), 1)]), ("a2", [("m", ("$0.0",), 1)])])
    assert refine_detailed(other, 1, table, problem, **kw).bindings == {"#o0": 1, "#o1": 2}
    # the same action name with another first instance (a failing test h before g) is another
    # prefix: nothing kept for it, so its pass ends at a0
    third = _skeleton([("a0", [("h", (), 0), ("g", (), 1)]), ("a1", [("k", ("$1.0",), 1)])])
    res = refine_detailed(third, 1, table, problem, **kw)
    assert res.bindings is None and res.failed_index == 0


def test_kept_groundings_are_at_most_the_limit_per_prefix():
    problem = _problem({"g": from_gen_fn(_counter_gen), "bad": from_test(lambda x: False)})
    sk = _skeleton([("a0", [("g", (), 1)]), ("a1", [("bad", ("$0.0",), 0)])])
    kept = PartialGroundings(limit=3)
    pool = SamplerPool(problem.stream_map)
    for _ in range(4):
        refine_detailed(sk, 2, InMemoryFeasibility(), problem, pool=pool, partials=kept)
    first, second = kept.lists(refinement_steps(sk), sk)
    assert len(first) == 3 and second == []
    values = {g.bindings()["#o0"] for g in first}
    assert values <= set(range(1, 9)) and len(values) == 3


def _counter_gen():
    n = 0
    while True:
        n += 1
        yield (n,)
