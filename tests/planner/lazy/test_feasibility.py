"""Φ and φ(a|s) (paper, Section "Incorporating Feedback")."""

from __future__ import annotations

import pytest

from lazytamp.db.feasibility import SQLiteFeasibility
from lazytamp.planner.lazy.cg import ComputationGraph
from lazytamp.planner.lazy.feasibility import (
    PRIOR_STRENGTH,
    PRIOR_STRENGTH_SEEN,
    Feasibility,
    InMemoryFeasibility,
    phi,
    phi_of_counts,
    phi_with_prior,
    prior_cost_cap,
    stream_feasibility,
)
from tests.planner.lazy_fake_space import FakeGroundAction


def _action(*stream_inputs: tuple[str, tuple[str, ...]]) -> FakeGroundAction:
    cg = ComputationGraph()
    insts = []
    k = 0
    for stream, ins in stream_inputs:
        inst = cg.make_instance(stream, ins, (f"#o{k}",))
        k += 1
        cg = cg.extend([inst])
        insts.append(inst)
    return FakeGroundAction("a", (), (), tuple(insts))


def test_in_memory_table_counts_and_protocol():
    t = InMemoryFeasibility()
    assert isinstance(t, Feasibility)
    assert t.attempts("grasp(b1)") == 0 and t.successes("grasp(b1)") == 0
    t.record("grasp(b1)", True)
    t.record("grasp(b1)", False)
    t.record("grasp(b1)", False)
    t.record("ik(b1)", True)
    assert (t.attempts("grasp(b1)"), t.successes("grasp(b1)")) == (3, 1)
    assert sorted(t.items()) == [("grasp(b1)", 3, 1), ("ik(b1)", 1, 1)]
    assert stream_feasibility("grasp(b1)", t) == pytest.approx(2 / 4)


def test_phi_is_min_over_streams_of_laplace_ratio():
    a = _action(("grasp", ("b1",)), ("place", ("b1", "red")))
    g_key, p_key = (s.key for s in a.streams)
    assert (g_key, p_key) == ("grasp(b1)", "place(b1,red)")
    t = InMemoryFeasibility({g_key: (4, 3), p_key: (9, 0)})
    assert phi(a, t) == pytest.approx(min(4 / 5, 1 / 10))
    # never evaluated -> optimistic 1; no streams -> 1
    assert phi(a, InMemoryFeasibility()) == 1.0
    assert phi(FakeGroundAction("move", ("x",), ("?x",), ()), t) == 1.0
    assert phi(None, t) == 1.0


def test_bad_counts_are_refused():
    with pytest.raises(ValueError, match="successes <= attempts"):
        InMemoryFeasibility({"k": (1, 2)})


def test_phi_of_counts_is_the_laplace_ratio():
    assert phi_of_counts(0, 0) == 1.0
    assert phi_of_counts(3, 1) == 2 / 4
    assert phi_of_counts(9, 0) == 1 / 10


def test_in_memory_and_sqlite_tables_give_identical_phi():
    """The same counts give the same φ, per key and per action, in both tables: own counts by
    the paper's rule, starting (prior) rows by ``phi_with_prior`` in both."""
    counts = {f"s{a}_{s}": (a, s) for a in range(6) for s in range(a + 1)}
    memory = InMemoryFeasibility(counts)
    rows = [(k, a, s) for k, (a, s) in counts.items()]
    warm, sqlite = InMemoryFeasibility(prior=rows), SQLiteFeasibility(rows)
    for key, (a, s) in counts.items():
        assert stream_feasibility(key, memory) == phi_of_counts(a, s)
        expected = phi_with_prior(0, 0, a, s)
        assert stream_feasibility(key, sqlite) == stream_feasibility(key, warm) == expected
        assert sqlite.phi(key) == expected
        assert (warm.attempts(key), warm.successes(key)) == (a, s)
    assert stream_feasibility("never", memory) == stream_feasibility("never", sqlite) == 1.0
    # the same record sequence, read through an action's streams
    a = _action(("grasp", ("b1",)), ("place", ("b1", "red")))
    m2, s2 = InMemoryFeasibility(), SQLiteFeasibility()
    for inst, ok in zip(
        [*a.streams, *a.streams, a.streams[1]], [True, False, False, True, False], strict=True
    ):
        m2.record(inst.key, ok)
        s2.record(inst.key, ok)
    assert phi(a, m2) == phi(a, s2) == min(phi_of_counts(2, 1), phi_of_counts(3, 1))


def test_a_prior_weighs_at_most_its_strength_and_fades_with_own_evidence():
    # raw, 50 failures would price the action at 51; as a prior at most strength + 1
    assert 1 / phi_with_prior(0, 0, 50, 0) == prior_cost_cap() == 2.0
    assert 1 / phi_with_prior(0, 0, 50, 0, strength=3.0) == prior_cost_cap(3.0) == 4.0
    assert phi_with_prior(0, 0, 1, 0) == phi_of_counts(1, 0)  # a small prior counts in full
    # a key that ever succeeded is proven feasible: its failures carry no penalty
    assert phi_with_prior(0, 0, 40, 1) == 1.0
    assert phi_with_prior(2, 1, 40, 20) == phi_of_counts(2, 1)  # its own counts: the paper's rule
    assert phi_with_prior(3, 1, 0, 0) == phi_of_counts(3, 1)  # no prior: the paper's rule
    # this run's own failures count in full on top of the prior
    assert phi_with_prior(4, 0, 50, 0) == pytest.approx(1 / 6)
    # own successes lift a key the prior condemned, the prior's share shrinking
    assert phi_with_prior(4, 4, 50, 0) == pytest.approx(5 / 6)


def test_in_memory_prior_is_kept_apart_from_own_counts():
    t = InMemoryFeasibility(prior=[("k", 9, 0), ("p", 2, 2)])
    t.record("k", True)
    assert t.attempts("k") == 10 and t.successes("k") == 1
    assert sorted(t.items()) == [("k", 10, 1), ("p", 2, 2)] and len(t) == 2
    assert list(t.own_items()) == [("k", 1, 1)]
    assert t.phi("k") == phi_with_prior(1, 1, 9, 0)
    with pytest.raises(ValueError):
        InMemoryFeasibility(prior=[("k", 1, 2)])


def test_the_run_chooses_the_priors_strength_unless_it_was_given():
    """``resolve_prior_strength`` (called by ``lazy``: m = 3 where h learns the prior, else 1)
    sets m of a table made without one; an explicit ``prior_strength`` stands."""
    for make in (
        lambda **k: InMemoryFeasibility(prior=[("k", 50, 0), ("ok", 5, 1)], **k),
        lambda **k: SQLiteFeasibility([("k", 50, 0), ("ok", 5, 1)], **k),
    ):
        auto, fixed = make(), make(prior_strength=1.0)
        assert auto.prior_failures() == fixed.prior_failures() == frozenset({"k"})
        assert 1 / auto.phi("k") == prior_cost_cap(PRIOR_STRENGTH) == 2.0
        auto.resolve_prior_strength(PRIOR_STRENGTH_SEEN)
        fixed.resolve_prior_strength(PRIOR_STRENGTH_SEEN)
        assert 1 / auto.phi("k") == prior_cost_cap(PRIOR_STRENGTH_SEEN) == 4.0
        assert 1 / fixed.phi("k") == 2.0
        assert auto.phi("ok") == fixed.phi("ok") == 1.0
