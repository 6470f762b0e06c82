"""A warm start from a prior Φ (``phi_with_prior``) against the same Φ taken as raw counts, on
hand-built search spaces: the prior must never block A* the way raw counts carried across runs
do, and must still steer away from an obstruction that is still there."""

from __future__ import annotations

from lazytamp.planner.lazy.algorithm import lazy_on_space
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.pddl.model import And, Domain, StreamFile
from lazytamp.planner.samplers import from_gen_fn
from lazytamp.planner.structs import LazyConfig, PDDLStreamProblem
from tests.planner.lazy.test_lazy import _counter, _never
from tests.planner.lazy_fake_space import FakeSpace

DEPTH = 11  # the distracting tree: 2^(DEPTH+1) - 1 states without a goal


def _graph():
    """s0 --grasp(b1)--> goal (one action), beside a binary tree of 'wander' actions (no goal)."""
    graph = {"s0": [("grasp", ("b1",), [("grasp", ("b1",), 1)], "goal"), ("wl", (), [], "w")]}
    frontier = ["w"]
    for _ in range(DEPTH):
        nxt = []
        for s in frontier:
            graph[s] = [("wl", (), [], s + "0"), ("wr", (), [], s + "1")]
            nxt += [s + "0", s + "1"]
        frontier = nxt
    return graph


def _problem(grasp):
    domain = Domain("d", frozenset(), {"object": None}, {}, {}, {}, ())
    streams = {
        "grasp": from_gen_fn(grasp),
        "narrow": from_gen_fn(_never),
        "wide": from_gen_fn(lambda x: _counter()),
        "wide2": from_gen_fn(lambda y: ((y * 10,) for _ in iter(int, 1))),
    }
    return PDDLStreamProblem(
        domain, StreamFile("s", ()), streams, frozenset(), And(()), {"b1": 0, "x": 0}
    )


def _solve(graph, problem, table, h=None, time_limit=5.0):
    space = FakeSpace(graph, "s0", {"goal"}, h=h or {"s0": 1.0})
    res = lazy_on_space(space, problem, LazyConfig(), time_limit=time_limit, feasibility=table)
    return res, space


def _cold_phi(graph, problem, h=None):
    table = InMemoryFeasibility()
    res, _ = _solve(graph, problem, table, h)
    return res, [tuple(r) for r in table.items()]


def test_a_failure_under_a_gone_obstruction_does_not_block_the_warm_run():
    """grasp(b1) failed 40 times in an earlier run (a blocker stood beside b1); now it succeeds
    at once.  Raw counts price it at 41 and A* exhausts the whole distracting tree first; as a
    prior it costs at most 2, and the warm run finds the solution as soon as the cold run."""
    graph, problem = _graph(), _problem(lambda x: _counter())
    prior = [("grasp(b1)", 40, 0)]
    cold, cold_space = _solve(graph, problem, InMemoryFeasibility())
    warm, warm_space = _solve(graph, problem, InMemoryFeasibility(prior=prior))
    raw, raw_space = _solve(graph, problem, InMemoryFeasibility({"grasp(b1)": (40, 0)}))
    assert cold.solved and warm.solved
    assert warm.stats.skeletons <= cold.stats.skeletons == 1
    assert warm_space.expansions <= cold_space.expansions + 2  # the root's one wander child
    # the raw rule (the warm start before the prior) expands every state of the tree first
    assert raw_space.expansions >= 2 ** (DEPTH + 1)


# s0 --direct(narrow)--> goal   (its stream never succeeds: the obstruction is still there)
# s0 --side(wide)--> goal       (the detour, as short; A* tries direct first on a tie)
DETOUR = {
    "s0": [
        ("direct", ("x",), [("narrow", ("x",), 1)], "goal"),
        ("side", ("x",), [("wide", ("x",), 1)], "goal"),
    ],
}


def test_an_obstruction_still_there_is_avoided_in_fewer_skeletons():
    problem = _problem(_never)
    cold, prior = _cold_phi(DETOUR, problem)
    assert cold.solved and cold.stats.skeletons == 2  # cold tries direct, then the detour
    warm, _ = _solve(DETOUR, problem, InMemoryFeasibility(prior=prior))
    assert warm.solved and warm.stats.skeletons == 1
    assert [a.name for a in warm.plan or []] == ["side"]
    # this run's own failures still count in full: a prior that says 'side' failed once and
    # 'direct' never did leaves direct first, and its failures here then switch to side
    flipped = InMemoryFeasibility(prior=[("wide(x)", 1, 0)])
    again, _ = _solve(DETOUR, problem, flipped)
    assert again.solved and again.stats.skeletons == 2


def test_the_skeleton_the_prior_proved_is_tried_first():
    """Two routes of equal cost that both work: cold A* takes the first generated (direct);
    after a run whose solution went the other way (side's stream succeeded, direct's never
    tried), the warm run breaks the tie towards the proven route and refines it first."""
    both = {
        "s0": [
            ("direct", ("x",), [("wide2", ("x",), 1)], "goal"),
            ("side", ("x",), [("wide", ("x",), 1)], "goal"),
        ],
    }
    problem = _problem(lambda x: _counter())
    cold, _ = _solve(both, problem, InMemoryFeasibility())
    assert [a.name for a in cold.plan or []] == ["direct"]
    warm, _ = _solve(both, problem, InMemoryFeasibility(prior=[("wide(x)", 2, 1)]))
    assert warm.solved and warm.stats.skeletons == 1
    assert [a.name for a in warm.plan or []] == ["side"]
    # a prior that proved nothing leaves A*'s first-in first-out order
    unproven, _ = _solve(both, problem, InMemoryFeasibility(prior=[("wide(x)", 2, 0)]))
    assert [a.name for a in unproven.plan or []] == ["direct"]


def _random_case(rng):
    """A random tree of states (depth 4, 2-3 actions each, a stream per action from a pool of 6,
    goals at some leaves) and two problems on it: which streams never succeed in each."""
    pool = [f"k{i}" for i in range(6)]
    graph, frontier, n = {}, ["s0"], 0
    goals = set()
    for depth in range(4):
        nxt = []
        for s in frontier:
            edges = []
            for _ in range(rng.randint(2, 3)):
                n += 1
                child = f"n{n}"
                edges.append((f"a{n}", ("x",), [(rng.choice(pool), ("x",), 1)], child))
                nxt.append(child)
                if depth == 3 and rng.random() < 0.3:
                    goals.add(child)
            graph[s] = edges
        frontier = nxt
    goals.add(frontier[-1])

    def problem(failing):
        domain = Domain("d", frozenset(), {"object": None}, {}, {}, {}, ())
        streams = {k: from_gen_fn(_never if k in failing else (lambda x: _counter())) for k in pool}
        return PDDLStreamProblem(
            domain, StreamFile("s", ()), streams, frozenset(), And(()), {"x": 0}
        )

    before = set(rng.sample(pool, 3))
    after = set(rng.sample(pool, 2))
    return graph, goals, problem(before), problem(after)


def _solve_tree(graph, goals, problem, table):
    space = FakeSpace(graph, "s0", goals, h={})
    config = LazyConfig(n_max=3, max_skeletons=40)
    res = lazy_on_space(space, problem, config, time_limit=2.0, feasibility=table)
    return res, space.expansions


def test_warm_never_expands_much_more_than_cold_on_random_trees():
    """Property on 30 random cases: Φ of one problem as the prior of another on the same tree
    (the obstructions moved); the warm run solves what cold solves, with at most a bounded
    number of extra expansions (each prior penalty is at most one unit action).  Raw counts
    as the prior fail it (a warm run exhausts its skeleton budget on a case cold solves)."""
    import random

    rng = random.Random(17)
    worst = 0
    for _ in range(30):
        graph, goals, first, second = _random_case(rng)
        table = InMemoryFeasibility()
        _solve_tree(graph, goals, first, table)
        prior = [tuple(r) for r in table.items()]
        cold, cold_exp = _solve_tree(graph, goals, second, InMemoryFeasibility())
        warm, warm_exp = _solve_tree(graph, goals, second, InMemoryFeasibility(prior=prior))
        assert warm.solved == cold.solved
        worst = max(worst, warm_exp - cold_exp)
    assert worst <= 20, worst
