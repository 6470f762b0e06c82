"""Lazy stream instantiation (paper, Section "Lazy Stream Instantiation in Skeleton Search")."""

from __future__ import annotations

from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.lazy.streams import StreamPlanner
from lazytamp.planner.pddl.model import And, Atom, StreamSchema
from tests.planner.pickplace_problem import atom, domain_and_streams, make_problem


def _planner() -> StreamPlanner:
    _, streams = domain_and_streams()
    return StreamPlanner(streams.streams)


INIT_CERT = {
    "block": {("b1",), ("b2",)},
    "region": {("red",), ("blue",)},
    "pose": {("b1", "p1"), ("b2", "p2")},
    "supported": {("b1", "p1", "red"), ("b2", "p2", "red")},
}


# a stream whose input ?r no goal mentions: bound by the domain facts Region(?r)
SPOT = StreamSchema(
    "sample-spot",
    ("?b", "?r"),
    (Atom("block", ("?b",)), Atom("region", ("?r",))),
    ("?s",),
    (Atom("spot", ("?b", "?s")),),
)


def _summary(plan) -> list[tuple[str, tuple[str, ...], tuple[str, ...]]]:
    return [(p.stream.name, p.inputs, p.outputs) for p in plan.instances]


def test_pick_goals_plan_grasp_ik_and_one_test_per_object():
    goals = [("kin", ("b1", "p1", "?g", "?q")), ("cfree", ("?q", "b2", "p2"))]
    (plan,) = _planner().plan(goals, ("?g", "?q"), INIT_CERT)
    names = [p.stream.name for p in plan.instances]
    assert names == ["sample-grasp", "ik", "test-cfree"]  # CG order: producers first
    grasp, ik, test = plan.instances
    assert grasp.inputs == ("b1",) and grasp.outputs == ("?g",)
    assert ik.inputs == ("b1", "p1", "?g") and ik.outputs == ("?q",)
    assert test.inputs == ("?q", "b2", "p2") and test.outputs == ()
    # ik certifies Conf(?q) as well: the test's domain fact needs no further instance.
    assert ("conf", ("?q",)) in ik.certified


def test_goal_in_init_needs_no_stream_and_missing_domain_means_no_plan():
    planner = _planner()
    (plan,) = planner.plan([("supported", ("b1", "p1", "red"))], (), INIT_CERT)
    assert plan.instances == ()
    # weld-spot needs Weldable(b1), which nothing gives: no plan.
    assert planner.plan([("weldspot", ("b1", "?w"))], ("?w",), INIT_CERT) == []
    facts = dict(INIT_CERT, weldable={("b1",)})
    (plan,) = planner.plan([("weldspot", ("b1", "?w"))], ("?w",), facts)
    assert _summary(plan) == [("weld-spot", ("b1",), ("?w",))]
    # A certified fact over objects only that no test certifies and init lacks: no plan.
    assert planner.plan([("kin", ("b1", "p1", "g0", "q0"))], (), INIT_CERT) == []


def test_one_instance_certifies_several_goals_and_outputs_are_fresh():
    planner = _planner()
    (plan,) = planner.plan(
        [("conf", ("?q",)), ("kin", ("b1", "p1", "?g", "?q"))], ("?g", "?q"), INIT_CERT
    )
    assert [p.stream.name for p in plan.instances] == ["sample-grasp", "ik"]
    # An output may not be an existing object: Grasp(b1, g0) over objects only has no achiever.
    assert planner.plan([("grasp", ("b1", "g0"))], (), INIT_CERT) == []


def test_alternative_achievers_give_distinct_plans():
    extra = StreamSchema(
        "sample-pose-near",
        ("?b", "?r"),
        (Atom("block", ("?b",)), Atom("region", ("?r",))),
        ("?p",),
        (Atom("pose", ("?b", "?p")), Atom("supported", ("?b", "?p", "?r"))),
    )
    _, streams = domain_and_streams()
    planner = StreamPlanner((*streams.streams, extra))
    plans = planner.plan([("supported", ("b1", "?p", "blue"))], ("?p",), INIT_CERT)
    assert sorted(p.instances[0].stream.name for p in plans) == ["sample-pose", "sample-pose-near"]


def _root_children(problem):
    space = SkeletonSpace(problem, heuristic="zero")
    return space, space.children(space.root())


def test_root_children_are_exactly_the_expected_actions():
    _, kids = _root_children(make_problem(2))
    got = {str(c.action): [str(s) for s in c.action.streams] for c in kids}
    assert got == {
        "(pick b1 p1 #o0 #o1)": [
            "sample-grasp(b1) -> #o0",
            "ik(b1, p1, #o0) -> #o1",
            "test-cfree(#o1, b2, p2)",
        ],
        "(unlock b2)": [],
        "(sweep blue)": [],  # red is Busy (derived): no (sweep red)
    }
    pick = next(c for c in kids if c.action.name == "pick")
    assert pick.action.parameters == ("?b", "?p", "?g", "?q")
    assert pick.state == frozenset(
        {atom("holding", "b1", "#o0"), atom("atpose", "b2", "p2"), atom("locked", "b2")}
    )


def test_negative_precondition_and_collision_tests_per_other_object():
    _, kids = _root_children(make_problem(3, locked=()))
    picks = {c.action.args[0]: c for c in kids if c.action.name == "pick"}
    assert sorted(picks) == ["b1", "b2", "b3"]  # nothing locked: every block can be picked
    tests = [s for s in picks["b2"].action.streams if s.stream == "test-cfree"]
    assert sorted(s.inputs[1:] for s in tests) == [("b1", "p1"), ("b3", "p3")]


def test_action_whose_certified_precondition_no_stream_certifies_is_not_a_child():
    goal = And((atom("on", "b1", "red"), atom("welded", "b1")))
    space = SkeletonSpace(make_problem(2, goal=goal), heuristic="zero")
    assert not any(c.action.name == "weld" for c in space.children(space.root()))
    space = SkeletonSpace(make_problem(2, weldable=("b1",), goal=goal), heuristic="zero")
    welds = [c for c in space.children(space.root()) if c.action.name == "weld"]
    assert [str(c.action) for c in welds] == ["(weld b1 #o2 red)"]  # derived On(b1, red) binds ?r
    assert [str(s) for s in welds[0].action.streams] == ["weld-spot(b1) -> #o2"]


def test_derived_predicate_gates_children_after_placing():
    space = SkeletonSpace(make_problem(1, locked=()), heuristic="zero")
    root = space.root()
    assert [str(c.action) for c in space.children(root) if c.action.name == "sweep"] == [
        "(sweep blue)"
    ]
    pick = next(c for c in space.children(root) if c.action.name == "pick")
    place_blue = next(c for c in space.children(pick) if c.action.args[-1] == "blue")
    sweeps = [str(c.action) for c in space.children(place_blue) if c.action.name == "sweep"]
    assert sweeps == ["(sweep red)"]  # b1 left red: red is free, blue is Busy now


def test_inputs_absent_from_the_goal_are_bound_by_domain_facts():
    plans = StreamPlanner((SPOT,)).plan([("spot", ("b1", "?s"))], ("?s",), INIT_CERT)
    assert sorted(p.instances[0].inputs for p in plans) == [("b1", "blue"), ("b1", "red")]
    assert StreamPlanner((SPOT,)).plan([("spot", ("b9", "?s"))], ("?s",), INIT_CERT) == []


def _concrete(objs, plan):
    """A slot plan written over objects again (plan variables kept)."""

    def term(t):
        return objs[t] if t.__class__ is int else t

    return [(p.stream.name, tuple(map(term, p.inputs)), p.outputs) for p in plan.instances]


def _pick_goals(b, p, others):
    goals = [("kin", (b, p, "?g", "?q"))]
    goals += [("cfree", ("?q", o, po)) for o, po in others]
    return goals


def test_memoised_plans_are_the_planners_plans_up_to_renaming():
    planner = _planner()
    facts = dict(INIT_CERT, pose={("b1", "p1"), ("b2", "p2"), ("b3", "p3")})
    facts["block"] = {("b1",), ("b2",), ("b3",)}
    calls = [
        ("b1", "p1", [("b2", "p2"), ("b3", "p3")]),
        ("b2", "p2", [("b1", "p1"), ("b3", "p3")]),  # same pattern: a memo hit
        ("b3", "p3", [("b1", "p1"), ("b2", "p2")]),
    ]
    for b, p, others in calls:
        goals = _pick_goals(b, p, others)
        objs, plans = planner.plan_slots(goals, ("?g", "?q"), facts)
        want = planner.plan(goals, ("?g", "?q"), facts)
        assert [_concrete(objs, sp) for sp in plans] == [_summary(w) for w in want]
    assert (planner.memo_misses, planner.memo_hits) == (1, 2)


def test_a_memo_entry_is_not_reused_when_a_tested_fact_differs():
    planner = _planner()
    facts = dict(INIT_CERT, pose={("b1", "p1"), ("b2", "p2")})
    objs, plans = planner.plan_slots(_pick_goals("b1", "p1", [("b2", "p2")]), ("?g", "?q"), facts)
    assert len(plans) == 1
    # Same pattern of objects, but Pose(b2, p9) is not a fact: the test instance's domain fails.
    goals = _pick_goals("b1", "p1", [("b2", "p9")])
    assert planner.plan(goals, ("?g", "?q"), facts) == []
    objs, plans = planner.plan_slots(goals, ("?g", "?q"), facts)
    assert plans == () and planner.memo_hits == 0 and planner.memo_misses == 2
    # both outcomes are now memoised, each under its own trace
    assert planner.plan_slots(goals, ("?g", "?q"), facts)[1] == ()
    assert (
        len(planner.plan_slots(_pick_goals("b2", "p2", [("b1", "p1")]), ("?g", "?q"), facts)[1])
        == 1
    )
    assert planner.memo_hits == 2


def test_plans_that_enumerate_facts_are_not_memoised():
    planner = StreamPlanner((SPOT,))
    for _ in range(2):
        objs, plans = planner.plan_slots([("spot", ("b1", "?s"))], ("?s",), INIT_CERT)
        got = sorted(_concrete(objs, sp)[0][1] for sp in plans)
        assert got == [("b1", "blue"), ("b1", "red")]
    assert planner.memo_hits == 0
