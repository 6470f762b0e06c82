"""PDDLStream's Python entry point: ``PDDLProblem`` with tuple facts and Python values, the
goal formulas, the sampler wrappers and ``solve``'s (plan, cost, evaluations); bad input is a
``PDDLStreamError`` / ``PDDLError`` that names the problem.  The README's example runs as
written."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from lazytamp.planner import PDDLProblem, solve
from lazytamp.planner.pddl.model import PDDLError
from lazytamp.planner.pddlstream import (
    Action,
    And,
    Exists,
    Not,
    Or,
    PDDLStreamError,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_test,
    to_problem,
)

README = Path(__file__).resolve().parents[2] / "README.md"

DOMAIN = """(define (domain move1d)
  (:requirements :strips :equality)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (Contained ?b ?p ?r) (AtPose ?b ?p)
               (In ?b ?r) (Holding ?b) (HandEmpty) (Free ?b ?p))
  (:action pick
    :parameters (?b ?p)
    :precondition (and (Block ?b) (AtPose ?b ?p) (HandEmpty))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place
    :parameters (?b ?p ?r)
    :precondition (and (Holding ?b) (Region ?r) (Contained ?b ?p ?r) (Free ?b ?p))
    :effect (and (AtPose ?b ?p) (In ?b ?r) (HandEmpty) (not (Holding ?b)))))
"""

STREAMS = """(define (stream move1d)
  (:stream sample-pose
    :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream test-free
    :inputs (?b ?p) :domain (Pose ?b ?p) :certified (Free ?b ?p)))
"""


class Pose:
    """A user's own pose type: not hashable, compared by identity."""

    __hash__ = None  # type: ignore[assignment]  # unhashable on purpose: named by identity

    def __init__(self, x: float) -> None:
        self.x = x

    def __repr__(self) -> str:
        return f"Pose({self.x})"


def pose_problem(goal: object, start: Pose) -> PDDLProblem:
    regions = {"left": (0.0, 1.0), "right": (4.0, 5.0)}

    def sample_pose(block: str, region: str) -> Iterator[tuple[Pose]]:
        lo, hi = regions[region]
        k = 0
        while True:
            k += 1
            yield (Pose(lo + (hi - lo) * k / 10),)

    init = [
        ("Block", "b1"),
        ("Region", "left"),
        ("Region", "right"),
        ("Pose", "b1", start),
        ("AtPose", "b1", start),
        ("Contained", "b1", start, "left"),
        ("In", "b1", "left"),
        ("HandEmpty",),
    ]
    stream_map = {
        "sample-pose": from_gen_fn(sample_pose),
        "TEST-FREE": from_test(lambda b, p: p.x > 4.15),  # names ignore case, as PDDLStream's
    }
    return PDDLProblem(DOMAIN, {}, STREAMS, stream_map, init, goal)


def test_a_problem_round_trips_with_tuple_facts_and_python_object_poses():
    start = Pose(0.5)
    plan, cost, evaluations = solve(pose_problem(("In", "b1", "right"), start), max_time=20)
    assert plan is not None
    assert [a.name for a in plan] == ["pick", "place"]
    assert plan[0] == Action("pick", ("b1", start)) and plan[0].args[1] is start
    block, pose, region = plan[1].args
    assert (block, region) == ("b1", "right")
    assert isinstance(pose, Pose) and pose.x > 4.15  # a sample the test accepted
    assert cost == 2.0  # no action costs: the plan's length
    assert ("AtPose", "b1", start) not in evaluations  # predicates are the domain's (lower case)
    assert ("atpose", "b1", start) in evaluations
    assert ("contained", "b1", pose, "right") in evaluations  # certified by sample-pose
    assert ("free", "b1", pose) in evaluations


def test_several_stream_files():
    sample, test = STREAMS.split("  (:stream test-free")
    files = [sample + ")", "(define (stream more)\n  (:stream test-free" + test]
    problem = pose_problem(("In", "b1", "right"), Pose(0.5))
    plan, _, _ = solve(problem._replace(stream_pddl=files), max_time=20)
    assert plan is not None and [a.name for a in plan] == ["pick", "place"]


def test_values_are_named_internally_and_mapped_back():
    start = Pose(0.5)
    problem = to_problem(pose_problem(("In", "b1", "right"), start))
    assert problem.values["@v0"] is start
    assert problem.values["b1"] == "b1" and problem.values["left"] == "left"
    assert {a.args for a in problem.init if a.predicate == "atpose"} == {("b1", "@v0")}


@pytest.mark.parametrize(
    "goal",
    [
        And(("In", "b1", "right"), Not(("Holding", "b1"))),
        Or(("In", "b1", "right"), ("Holding", "b9")),
        Exists(["?r"], And(("In", "b1", "?r"), ("Region", "?r"), Not(("=", "?r", "left")))),
        [("In", "b1", "right"), ("HandEmpty",)],
    ],
)
def test_goal_formulas(goal):
    solution = solve(pose_problem(goal, Pose(0.5)), max_time=20)
    assert solution.plan is not None, solution.result
    assert solution.plan[-1].args[2] == "right"


def test_from_list_fn_and_a_bare_list_generator_function():
    start = Pose(0.5)
    problem = pose_problem(("In", "b1", "right"), start)
    calls: list[str] = []

    def poses(block: str, region: str) -> list[tuple[Pose]]:
        calls.append(region)
        return [(Pose(4.2),), (Pose(4.9),)]

    for sampler in (from_list_fn(poses), lambda b, r: iter([poses(b, r)])):
        stream_map = {**problem.stream_map, "sample-pose": sampler}
        plan, _, _ = solve(problem._replace(stream_map=stream_map), max_time=20)
        assert plan is not None and plan[1].args[1].x in (4.2, 4.9)
    assert calls


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"init": [("Block", "b1"), ("Blokc", "b2")]},
            "initial fact (blokc b2): unknown predicate 'blokc'",
        ),
        ({"stream_map": {}}, "no sampler for stream(s): sample-pose, test-free"),
        ({"stream_map": {"sample-pose": 3, "test-free": 4}}, "stream_map['sample-pose'] is not"),
        ({"constant_map": {"c1": 1.0}}, "constant_map: 'c1' is not a constant of the domain"),
        ({"goal": ("In", "?x", "right")}, "variable '?x' is not quantified"),
        ({"goal": 42}, "goal: expected a fact or a formula, got 42"),
        ({"init": [("=", ("Dist", "a"), "far")]}, "init[0] ('=', ('Dist', 'a'), 'far')"),
    ],
)
def test_bad_problems_name_what_is_wrong(change, message):
    problem = pose_problem(("In", "b1", "right"), Pose(0.5))._replace(**change)
    with pytest.raises(PDDLStreamError) as e:
        solve(problem, max_time=5)
    assert message in str(e.value)
    assert e.value.__cause__ is None  # raised from None: no internal traceback chained
    assert e.value.__context__ is None or e.value.__suppress_context__


def test_bad_pddl_names_the_argument_line_and_column():
    problem = pose_problem(("In", "b1", "right"), Pose(0.5))
    bad = STREAMS.replace(":certified (Free ?b ?p)", ":certified (Free ?b ?q)")
    with pytest.raises(PDDLError) as e:
        solve(problem._replace(stream_pddl=[STREAMS.replace("test-free", "other"), bad]))
    loc = e.value.location
    assert loc is not None and (loc.file, loc.line) == ("stream_pddl[1]", 6)
    with pytest.raises(PDDLError, match=r"^domain_pddl:2:"):
        solve(problem._replace(domain_pddl=DOMAIN.replace(":strips", ":durative-actions")))


def test_unknown_options_are_refused_and_pddlstreams_own_are_accepted():
    problem = pose_problem(("In", "b1", "right"), Pose(0.5))
    with pytest.raises(TypeError, match="max_tiem"):
        solve(problem, max_tiem=3)
    plan, _, _ = solve(problem, max_time=20, algorithm="adaptive", success_cost=10)
    assert plan is not None


def test_an_unsolvable_problem_returns_no_plan_and_infinite_cost():
    problem = pose_problem(("In", "b1", "right"), Pose(0.5))
    never = from_fn(lambda b, p: None)  # no pose is ever free
    stream_map = {"sample-pose": problem.stream_map["sample-pose"], "test-free": never}
    solution = solve(problem._replace(stream_map=stream_map), max_time=3, max_skeletons=2)
    plan, cost, evaluations = solution
    assert plan is None and cost == float("inf")
    assert solution.result is not None and solution.result.status == "max_skeletons"
    assert ("block", "b1") in evaluations


def readme_example() -> str:
    text = README.read_text(encoding="utf-8")
    section = text.split("### PDDLStream's Python API", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None, "the README's PDDLStream section has no python block"
    return match.group(1)


def test_importing_the_planners_types_does_not_load_the_entry_point_or_the_search():
    import subprocess
    import sys

    script = (
        "import sys, lazytamp.planner.structs, lazytamp.planner.pddl\n"
        "print(sorted(m for m in ('lazytamp.planner.pddlstream', 'lazytamp.planner.lazy.algorithm')"
        " if m in sys.modules))\n"
        "from lazytamp.planner import from_gen_fn, solve\n"
        "print('lazytamp.planner.pddlstream' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert out.stdout.split() == ["[]", "True"], out.stderr


def test_the_readme_example_runs_as_written(capsys):
    namespace: dict[str, object] = {"__name__": "readme_example"}
    exec(compile(readme_example(), "README.md", "exec"), namespace)  # noqa: S102
    out = capsys.readouterr().out
    assert "Solved: True" in out
    plan = namespace["plan"]
    assert isinstance(plan, list) and [a.name for a in plan] == ["pick", "place"]


def test_constants_take_their_values_from_the_constant_map():
    domain = DOMAIN.replace("(:predicates", "(:constants home spare)\n  (:predicates")
    start = Pose(0.5)
    problem = pose_problem(("In", "b1", "right"), start)._replace(
        domain_pddl=domain, constant_map={"HOME": start, "spare": start}
    )
    planned = to_problem(problem)
    assert planned.values["home"] is start and planned.values["spare"] is start
    assert {a.args for a in planned.init if a.predicate == "atpose"} == {("b1", "home")}
    plan, _, _ = solve(problem, max_time=20)
    assert plan is not None and plan[0].args == ("b1", start)
