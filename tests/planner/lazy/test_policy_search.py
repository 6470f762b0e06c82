"""Policy-guided LAZY: LevinTS under Beam_W and best-first search with feedback
(π̄ ∝ π φ, paper Section "Feedback in LevinTS Priority"), the ablations policy-only and
search-only (Section "Results and Discussion"), and the LevinTS space built without h."""

from __future__ import annotations

import math

import pytest

from lazytamp.planner.configs import named_config
from lazytamp.planner.lazy.algorithm import lazy, lazy_on_space, policy_for, space_heuristic
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.priority import LevinTSPriority
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import And, Atom
from lazytamp.planner.policy import MixedPolicy, UniformPolicy, get_policy
from lazytamp.planner.structs import LazyConfig
from tests.planner.lazy.test_lazy import GRAPH, _problem
from tests.planner.lazy_fake_space import FakeSpace
from tests.planner.pickplace_problem import make_problem
from tests.planner.registered_policy import FixedPolicy, register_policies

BEAM1 = LazyConfig(search="beam", beam_width=1, priority="levints", policy="test-policy")


def _fake_run(config, policy, *, monkeypatch, table=None, time_limit=2.0, graph=GRAPH):
    """LAZY on the hand-built space of test_lazy (direct: never refines; up, down: refine)
    with ``policy`` registered as "test-policy"; the result, the space and the skeletons."""
    register_policies(monkeypatch, **{"test-policy": lambda problem, model: policy})
    space = FakeSpace(graph, "s0", {"goal"}, h={"s0": 1.0, "m": 1.0})
    found = []

    def on_event(e):
        if e.kind == "skeleton_found":
            found.append(tuple(e.actions))

    res = lazy_on_space(
        space,
        _problem(),
        config,
        time_limit=time_limit,
        feasibility=table,
        on_event=on_event,
    )
    return res, space, found


# ---------------------------------------------------------------------------
# LAZY(beam_1) follows a policy that knows the demonstration


def _canonical(space, action):
    """An action with its objects named by CG key: the same in every space of the problem."""
    return (action.name, tuple(space.key_of(a) for a in action.args))


def _demonstration(problem):
    """A solution skeleton of ``problem`` (LAZY(h_add)), as canonical actions."""
    space = SkeletonSpace(problem)
    res = lazy_on_space(space, problem, LazyConfig(), time_limit=20.0)
    assert res.status == "solved", res.message
    node = space.root()
    demo = []
    for a in res.plan:  # walk the tree along the plan to read each action's keys
        node = next(c for c in space.children(node) if c.action.args == a.args)
        demo.append(_canonical(space, node.action))
    return demo


class DemonstrationPolicy:
    """All mass on the demonstrated action at the node's depth (none on anything else)."""

    def __init__(self, space, demo):
        self.space, self.demo = space, demo

    def probabilities(self, node, children):
        want = self.demo[node.depth] if node.depth < len(self.demo) else None
        hits = [_canonical(self.space, c.action) == want for c in children]
        assert any(hits), f"the demonstrated action {want} is not a child at depth {node.depth}"
        return [1.0 if h else 0.0 for h in hits]


@pytest.mark.parametrize(
    "config",
    [
        BEAM1,
        LazyConfig(search="beam", beam_width=10, priority="levints", policy="test-policy"),
        LazyConfig(search="bfs", priority="levints", policy="test-policy"),
        LazyConfig(search="policy_only", priority="levints", policy="test-policy"),
    ],
    ids=["beam1", "beam10", "bfs", "policy_only"],
)
def test_a_policy_on_the_demonstration_finds_it_in_exactly_its_length_in_expansions(
    monkeypatch, config
):
    goal = And(tuple(Atom("on", (b, "blue")) for b in ("b1", "b2", "b3")))
    problem = make_problem(3, locked=(), goal=goal)
    demo = _demonstration(problem)
    assert len(demo) >= 6
    space = SkeletonSpace(problem, heuristic=space_heuristic(config))
    policy = DemonstrationPolicy(space, demo)
    register_policies(monkeypatch, **{"test-policy": lambda problem, model: policy})
    res = lazy_on_space(space, problem, config, time_limit=20.0)
    assert res.status == "solved", res.message
    assert res.stats.skeletons == 1
    assert res.stats.expansions == len(demo)  # the root and each demonstrated node but the last
    node = space.root()
    found = []
    for a in res.plan:
        node = next(c for c in space.children(node) if c.action.args == a.args)
        found.append(_canonical(space, node.action))
    assert found == demo


def test_levints_space_is_built_without_h():
    assert space_heuristic(LazyConfig(priority="levints", heuristic="hadd")) == "zero"
    assert space_heuristic(LazyConfig(heuristic="hmax")) == "hmax"
    # LevinTS still solves on the real space (h "zero" is never read by its priority)
    res = lazy(make_problem(2, locked=()), LazyConfig(priority="levints"), time_limit=10.0)
    assert res.status == "solved", res.message


# ---------------------------------------------------------------------------
# feedback in LevinTS: π̄ ∝ π φ


def test_feedback_lowers_pi_bar_of_the_failing_action():
    space = FakeSpace(GRAPH, "s0", {"goal"})
    root = space.root()
    direct, up, loop = space.children(root)
    table = InMemoryFeasibility()
    policy = FixedPolicy({"direct": 8.0, "up": 1.0, "loop": 1.0})
    f = LevinTSPriority(space, table, policy)
    before = f.conditional(root)
    assert before[direct.node_id] == pytest.approx(0.8)
    for _ in range(9):
        table.record("narrow(x)", False)  # φ(direct) = 1/10
    f.invalidate(["narrow(x)"])
    after = f.conditional(root)
    z = 0.8 / 10 + 0.1 + 0.1
    assert after[direct.node_id] == pytest.approx(0.08 / z)
    assert after[up.node_id] == pytest.approx(0.1 / z) and after[up.node_id] > before[up.node_id]
    assert f(direct) > f(up)  # the failing action now comes after its sibling
    assert f(direct) == pytest.approx(math.log(1) - math.log(0.08 / z))


def test_beam1_switches_away_from_the_failing_action(monkeypatch):
    policy = FixedPolicy({"direct": 8.0, "up": 1.0, "loop": 1.0})
    res, space, found = _fake_run(BEAM1, policy, monkeypatch=monkeypatch)
    assert res.status == "solved", res.message
    assert [a.name for a in res.plan] == ["up", "down"]
    # first the policy's favourite, then (φ(direct) = 1/11 after N_max = 10 failed passes) up
    assert [len(s) for s in found] == [1, 2] and found[0][0].startswith("(direct")
    # the tree is kept: root, then up's node; nothing expanded twice
    assert space.expansions == 2 == len(set(space.expanded_ids))


def test_beam1_without_feedback_keeps_the_failing_action(monkeypatch):
    policy = FixedPolicy({"direct": 8.0, "up": 1.0, "loop": 1.0})
    cfg = LazyConfig(
        search="beam", priority="levints", policy="test-policy", feedback=False, max_skeletons=4
    )
    res, _, found = _fake_run(cfg, policy, monkeypatch=monkeypatch)
    assert res.status == "max_skeletons"
    assert len(found) == 4 and len(set(found)) == 1 and found[0][0].startswith("(direct")


# ---------------------------------------------------------------------------
# the ablations


POLICY_ONLY = LazyConfig(search="policy_only", priority="levints", policy="test-policy", n_max=3)


def test_policy_only_follows_the_argmax_and_keeps_refining_that_skeleton(monkeypatch):
    policy = FixedPolicy({"direct": 8.0, "up": 1.0, "loop": 1.0})
    cfg = LazyConfig(**{**POLICY_ONLY.__dict__, "max_skeletons": 5})
    table = InMemoryFeasibility()
    res, space, found = _fake_run(cfg, policy, monkeypatch=monkeypatch, table=table)
    # where LAZY(beam_1) switches to up after feedback, policy-only stays with direct
    assert res.status == "max_skeletons", res.message
    assert len(found) == 5 and set(found) == {found[0]} and found[0][0].startswith("(direct")
    assert table.attempts("narrow(x)") == 5 * 3  # N_max passes each time, new samples each
    assert space.expansions == 1  # one rollout: the root only (direct's node is the goal)
    assert res.stats.search_seconds >= 0.0


def test_policy_only_solves_when_the_argmax_rollout_refines(monkeypatch):
    policy = FixedPolicy({"direct": 1.0, "up": 8.0, "loop": 1.0})
    res, space, found = _fake_run(POLICY_ONLY, policy, monkeypatch=monkeypatch)
    assert res.status == "solved" and [a.name for a in res.plan] == ["up", "down"]
    assert res.stats.skeletons == 1 and space.expansions == 2


def test_policy_only_until_the_deadline(monkeypatch):
    policy = FixedPolicy({"direct": 8.0})
    res, _, found = _fake_run(POLICY_ONLY, policy, monkeypatch=monkeypatch, time_limit=0.3)
    assert res.status == "deadline" and len(found) > 5 and len(set(found)) == 1


def test_policy_only_needs_levints():
    with pytest.raises(ValueError, match="policy_only.*needs priority levints"):
        lazy_on_space(
            FakeSpace(GRAPH, "s0", {"goal"}), _problem(), LazyConfig(search="policy_only")
        )


def test_search_only_is_levints_with_the_uniform_policy_and_feedback():
    cfg = named_config("search-only")
    assert cfg.priority == "levints" and cfg.feedback
    assert isinstance(policy_for(cfg, _problem()), UniformPolicy)
    space = FakeSpace(GRAPH, "s0", {"goal"}, h={"s0": 1.0, "m": 1.0})
    res = lazy_on_space(space, _problem(), cfg, time_limit=2.0)
    # uniform π̄ pops direct first (depth 1); its failure lowers its π̄ until up, down comes
    assert res.status == "solved" and [a.name for a in res.plan] == ["up", "down"]
    assert res.stats.skeletons == 2
    nofb = lazy_on_space(
        FakeSpace(GRAPH, "s0", {"goal"}),
        _problem(),
        LazyConfig(**{**cfg.__dict__, "feedback": False, "max_skeletons": 3}),
    )
    assert nofb.status == "max_skeletons"  # without feedback uniform LevinTS stays on direct


def test_a_beam_pass_without_a_goal_is_pi_null_and_ends_the_run(monkeypatch):
    # the policy's favourite, loop, leads to a dead end (s1 -> s2 -> s3); Beam_1 does not
    # backtrack, so the pass returns null (appendix listing) and Algorithm 1 stops
    policy = FixedPolicy({"loop": 8.0})
    paper = LazyConfig(**{**BEAM1.__dict__, "beam_widening": False})
    res, space, found = _fake_run(paper, policy, monkeypatch=monkeypatch)
    assert res.status == "no_skeleton" and found == []
    assert "the Beam_1 pass ended without a goal" in res.message
    assert space.expansions == 4  # root, s1, s2, s3
    # best-first LevinTS with the same policy backtracks and solves
    bfs = LazyConfig(priority="levints", policy="test-policy")
    res, _, _ = _fake_run(bfs, policy, monkeypatch=monkeypatch)
    assert res.status == "solved"


# ---------------------------------------------------------------------------
# the policy mixed with the uniform one: (1 - ε) π + ε / |children|


def test_the_mixed_policy_keeps_every_action_at_least_epsilon_over_n():
    children = [type("C", (), {"action": type("A", (), {"name": n})()})() for n in "abcd"]
    mixed = MixedPolicy(FixedPolicy({"a": 1e9}), 0.2)
    p = mixed.probabilities(None, children)
    assert math.isclose(math.fsum(p), 1.0) and min(p) >= 0.2 / 4
    assert p[0] == pytest.approx(0.8 + 0.05, abs=1e-8)
    assert mixed.probabilities(None, []) == []
    with pytest.raises(ValueError, match="policy_mix"):
        MixedPolicy(UniformPolicy(), 1.5)


def test_get_policy_mixes_a_policy_but_not_the_uniform_one(monkeypatch):
    register_policies(monkeypatch, sure=lambda problem, model: FixedPolicy({"direct": 9.0}))
    assert isinstance(get_policy("sure", None, None, 0.1), MixedPolicy)
    assert isinstance(get_policy("sure", None, None, 0.0), FixedPolicy)
    assert isinstance(get_policy(None, None, None, 0.3), UniformPolicy)  # mixing changes nothing
    cfg = LazyConfig(priority="levints", policy="sure", policy_mix=0.25)
    assert policy_for(cfg, _problem()).epsilon == 0.25


def test_feedback_moves_beam1_off_a_sure_policy_s_failing_action_only_when_mixed(monkeypatch):
    # π(direct) / π(up) = 1e6: φ(direct) = 1 / (k + 1) after k failures of its stream (it never
    # refines) does not move π̄ off it within 30 skeletons; mixed with ε = 0.5 it does in a few
    policy = FixedPolicy({"direct": 1e6})
    sure = LazyConfig(**{**BEAM1.__dict__, "max_skeletons": 30})
    res, _, found = _fake_run(sure, policy, monkeypatch=monkeypatch)
    assert res.status == "max_skeletons" and set(found) == {("(direct x #o0)",)}
    mixed = LazyConfig(**{**sure.__dict__, "policy_mix": 0.5})
    res, _, found = _fake_run(mixed, policy, monkeypatch=monkeypatch)
    assert res.status == "solved" and [a.name for a in res.plan] == ["up", "down"]
    assert len(found) <= 5


def test_a_widened_beam_goes_on_where_the_beam_1_pass_dies(monkeypatch):
    # LAZY's default: the dead Beam_1 pass (root, s1, s2, s3) is followed by a Beam_2 pass,
    # which keeps direct (tied with up, first in) beside loop and returns it; direct fails to
    # refine, its φ falls, and the next Beam_2 pass keeps up instead, which refines
    policy = FixedPolicy({"loop": 8.0})
    res, space, found = _fake_run(BEAM1, policy, monkeypatch=monkeypatch)
    assert res.status == "solved" and [a.name for a in res.plan] == ["up", "down"]
    assert [a[0].split()[0] for a in found] == ["(direct", "(up"]
    assert space.expansions == 5  # root, s1, s2, s3 (Beam_1), m (Beam_2): the tree is kept


def test_a_widened_beam_that_drops_nothing_has_exhausted_the_space(monkeypatch):
    # only loop is applicable: every pass is the same single path to the dead end s3
    policy = FixedPolicy({"loop": 8.0})
    graph = {k: [e for e in v if e[0] not in ("direct", "up")] for k, v in GRAPH.items()}
    res, space, found = _fake_run(BEAM1, policy, monkeypatch=monkeypatch, graph=graph)
    assert res.status == "no_skeleton" and found == []
    assert "the search space is exhausted (a widened Beam pass dropped no open node)" in (
        res.message
    )
