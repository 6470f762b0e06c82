"""Best-first search and Beam_W (lazytamp.planner.search) on hand-built spaces: appendix semantics."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from lazytamp.planner.classical.grounding import ground
from lazytamp.planner.classical.planning import ClassicalSpace, search_task
from lazytamp.planner.search import beam_search, best_first_search, widening_beam_search
from tests.planner.hand_domains import BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM, load


@dataclass(frozen=True)
class N:
    state: str
    parent: N | None = None

    def path(self) -> list[str]:
        out, n = [], self
        while n is not None:
            out.append(n.state)
            n = n.parent
        return out[::-1]


class GraphSpace:
    """Explicit graph; records expansions per state and the order of goal tests."""

    def __init__(self, edges: dict[str, list[str]], goal: set[str], root: str = "r") -> None:
        self.edges, self.goal, self.start = edges, goal, root
        self.expanded: Counter[str] = Counter()
        self.goal_tests: list[str] = []

    def root(self) -> N:
        return N(self.start)

    def children(self, node: N) -> list[N]:
        self.expanded[node.state] += 1
        return [N(s, node) for s in self.edges.get(node.state, [])]

    def is_goal(self, node: N) -> bool:
        self.goal_tests.append(node.state)
        return node.state in self.goal

    def state_key(self, node: N) -> str:
        return node.state


def f_of(h: dict[str, float]):
    return lambda node: h[node.state]


# r -> a (h 1), b (h 2); a -> r (back to the closed root); b -> g (goal)
DEAD_END = {"r": ["a", "b"], "a": ["r"], "b": ["g"]}
H = {"r": 3, "a": 1, "b": 2, "g": 0}


def test_beam_1_follows_the_best_child_and_fails_on_a_closed_dead_end():
    space = GraphSpace(DEAD_END, {"g"})
    result = beam_search(space, f_of(H), 1)
    assert result.status == "exhausted" and result.node is None
    # layer 1: r; layer 2: the best child a; layer 3: a's only child r is closed
    assert dict(space.expanded) == {"r": 1, "a": 1}


def test_a_pass_that_drops_open_nodes_says_so():
    space = GraphSpace(DEAD_END, {"g"})
    assert beam_search(space, f_of(H), 1).pruned  # b had no place in the beam
    assert not best_first_search(GraphSpace(DEAD_END, {"g"}), f_of(H)).pruned


def test_widening_beam_doubles_the_width_until_a_pass_finds_the_goal():
    space = GraphSpace(DEAD_END, {"g"})
    result = widening_beam_search(space, f_of(H), 1)
    assert result.status == "solved" and result.node.path() == ["r", "b", "g"]
    # Beam_1 expanded r, a and died at the closed root; Beam_2 expanded r, a, b
    assert result.expansions == 5 and dict(space.expanded) == {"r": 2, "a": 2, "b": 1}


def test_widening_beam_is_exhausted_when_a_pass_drops_no_open_node():
    edges = {"r": ["a", "b", "c"], "a": ["r"], "b": [], "c": ["d"], "d": []}
    h = {"r": 3, "a": 1, "b": 2, "c": 2, "d": 0}
    space = GraphSpace(edges, {"g"})
    result = widening_beam_search(space, f_of(h), 1)
    assert result.status == "exhausted" and result.node is None and not result.pruned
    # Beam_1: r, a; Beam_2: r, a, b (c dropped); Beam_4: r, a, b, c, d
    assert result.expansions == 2 + 3 + 5
    assert beam_search(GraphSpace(edges, {"g"}), f_of(h), 4).pruned is False


def test_beam_1_passes_over_a_closed_child_to_an_open_sibling():
    # a's best child is the closed root; its other child c leads to the goal
    edges = {"r": ["a"], "a": ["r", "c"], "c": ["g"]}
    h = {"r": 0.5, "a": 1, "c": 2, "g": 0}
    space = GraphSpace(edges, {"g"})
    result = beam_search(space, f_of(h), 1)
    assert result.status == "solved" and result.node.path() == ["r", "a", "c", "g"]
    assert dict(space.expanded) == {"r": 1, "a": 1, "c": 1}


def test_greedy_best_first_backtracks_where_beam_1_fails():
    space = GraphSpace(DEAD_END, {"g"})
    result = best_first_search(space, f_of(H))
    assert result.status == "solved" and result.node.path() == ["r", "b", "g"]
    assert dict(space.expanded) == {"r": 1, "a": 1, "b": 1}


def test_beam_1_equals_greedy_descent_without_dead_ends():
    # a chain of choices: the best child at every layer leads to the goal
    edges = {"r": ["a", "b"], "a": ["c", "d"], "b": ["g"], "c": ["g"], "d": []}
    h = {"r": 4, "a": 1, "b": 2, "c": 1, "d": 3, "g": 0}
    beam = beam_search(GraphSpace(edges, {"g"}), f_of(h), 1)
    greedy = best_first_search(GraphSpace(edges, {"g"}), f_of(h))
    assert beam.node.path() == greedy.node.path() == ["r", "a", "c", "g"]


def test_wider_beam_keeps_the_second_best_child():
    space = GraphSpace(DEAD_END, {"g"})
    result = beam_search(space, f_of(H), 2)
    assert result.status == "solved" and result.node.path() == ["r", "b", "g"]


def test_each_state_is_expanded_at_most_once():
    # a diamond with a cycle: d is reached from b and c, everything loops back to r
    edges = {"r": ["b", "c"], "b": ["d", "r"], "c": ["d", "r"], "d": ["r", "b", "c"]}
    h = {"r": 3, "b": 1, "c": 1, "d": 2}
    for run in (lambda s: best_first_search(s, f_of(h)), lambda s: beam_search(s, f_of(h), 3)):
        space = GraphSpace(edges, set())
        result = run(space)
        assert result.status == "exhausted"
        assert set(space.expanded.values()) == {1}
        assert set(space.expanded) == {"r", "b", "c", "d"}
        assert result.expansions == 4


def test_goal_test_happens_on_pop_not_on_generation():
    # g is generated by r's expansion but has a bad priority: a and its child x are popped
    # (goal-tested) first
    edges = {"r": ["g", "a"], "a": ["x"], "x": []}
    h = {"r": 5, "g": 9, "a": 1, "x": 2}
    space = GraphSpace(edges, {"g"})
    result = best_first_search(space, f_of(h))
    assert result.node.state == "g"
    assert space.goal_tests == ["r", "a", "x", "g"]
    assert result.expansions == 3


def test_beam_1_and_gbfs_on_a_grounded_task():
    task = ground(*load(BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM))
    beam = search_task(task, search="beam", beam_width=1, priority="gbfs", heuristic="hadd")
    gbfs = search_task(task, search="bfs", priority="gbfs", heuristic="hadd")
    assert beam.status == gbfs.status == "solved"
    # beam_1 expands one node per layer
    assert beam.expansions == len(beam.plan)
    assert ClassicalSpace(task).root().depth == 0


# r -> a, b, c with one f; only c leads on to the goal
TIES = {"r": ["a", "b", "c"], "c": ["g"]}


def test_ties_in_f_go_first_in_first_out_without_a_tie_break():
    space = GraphSpace(TIES, {"g"})
    res = best_first_search(space, lambda n: 0.0)
    assert res.status == "solved"
    assert space.goal_tests[:4] == ["r", "a", "b", "c"]


def test_a_tie_break_orders_nodes_of_equal_f_and_never_overrides_f():
    space = GraphSpace(TIES, {"g"})
    second = {"r": 0.0, "a": 0.0, "b": -1.0, "c": -2.0, "g": -3.0}
    res = best_first_search(space, lambda n: 0.0, tie_break=lambda n: second[n.state])
    assert res.status == "solved"
    assert space.goal_tests == ["r", "c", "g"]  # c first among the ties; its child g next
    # a lower f still wins over any tie-break: a has f -1
    space = GraphSpace(TIES, {"g"})
    f = {"r": 0.0, "a": -1.0, "b": 0.0, "c": 0.0, "g": 0.0}
    best_first_search(space, lambda n: f[n.state], tie_break=lambda n: second[n.state])
    assert space.goal_tests[:3] == ["r", "a", "c"]
