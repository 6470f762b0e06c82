"""lazytamp.db.feasibility.SQLiteFeasibility: the planner's Φ protocol, per-run rows, per-scene warm start."""

from __future__ import annotations

from lazytamp.db import Database
from lazytamp.db import queries as q
from lazytamp.db.feasibility import SQLiteFeasibility
from lazytamp.planner.lazy.feasibility import (
    Feasibility,
    InMemoryFeasibility,
    phi_of_counts,
    phi_of_streams,
    phi_with_prior,
    prior_cost_cap,
)


def test_implements_the_protocol_like_the_in_memory_table():
    a, b = SQLiteFeasibility(), InMemoryFeasibility()
    assert isinstance(a, Feasibility)
    for key, ok in [("k1", True), ("k1", False), ("k2", False), ("k1", False)]:
        a.record(key, ok)
        b.record(key, ok)
    assert sorted(a.items()) == sorted(b.items())
    assert a.attempts("k1") == 3 and a.successes("k1") == 1 and a.attempts("zz") == 0
    assert a.phi("k1") == (1 + 1) / (3 + 1)


def test_dirty_rows_and_delta_over_a_warm_start():
    t = SQLiteFeasibility([("k1", 4, 1)])
    assert t.take_dirty() == []
    t.record("k1", True)
    t.record("k2", False)
    assert t.take_dirty() == [("k1", 5, 2), ("k2", 1, 0)]
    assert t.take_dirty() == []
    assert sorted(t.delta()) == [("k1", 1, 1), ("k2", 1, 0)]


def test_roundtrip_through_sqlite(tmp_path):
    db = Database(tmp_path / "f.db")
    with db.write() as conn:
        pid = q.insert_problem(conn, {"domain": "d", "scene": {}, "goal": []})
        _, (run,) = q.create_batch(conn, [(pid, "{}", 0)], 1.0)
    t = SQLiteFeasibility.load(db.read(), "scene")
    assert len(t) == 0
    t.record("grasp(b1)", False)
    t.record("grasp(b1)", True)
    with db.write() as conn:
        assert t.flush(conn, run) == 1
        t.merge_into_scene(conn, "scene")
    warm = SQLiteFeasibility.load(db.read(), "scene")
    assert list(warm.items()) == [("grasp(b1)", 2, 1)]
    assert list(SQLiteFeasibility.load_run(db.read(), run).items()) == [("grasp(b1)", 2, 1)]

    class Inst:  # phi over a CG's stream instances, as the planner computes it
        key = "grasp(b1)"

    # the scene's rows are a prior, not own counts: a key that succeeded carries no penalty
    assert phi_of_streams([Inst()], warm) == phi_with_prior(0, 0, 2, 1) == 1.0
    warm.record("grasp(b1)", False)
    with db.write() as conn:
        warm.merge_into_scene(conn, "scene")  # only this run's own attempt is added
    assert q.phi_scene_rows(db.read(), "scene") == [("grasp(b1)", 3, 1)]
    db.close()


def test_a_scene_prior_is_bounded_and_this_runs_failures_count_in_full():
    t = SQLiteFeasibility([("grasp(b1)", 40, 0), ("grasp(b2)", 3, 3)])
    assert 1 / t.phi("grasp(b1)") == prior_cost_cap() == 2.0  # raw counts would give 41
    assert t.phi("grasp(b2)") == 1.0 and t.phi("never") == 1.0
    for _ in range(3):
        t.record("grasp(b1)", False)
    assert t.phi("grasp(b1)") == phi_with_prior(3, 0, 40, 0) == 1 / 5
    # the stored rows stay raw: the run's total and its own delta
    assert t.attempts("grasp(b1)") == 43 and t.delta() == [("grasp(b1)", 3, 0)]
    cold = SQLiteFeasibility()  # no starting rows: the paper's rule, unchanged
    for ok in (False, False, True):
        cold.record("k", ok)
    assert cold.phi("k") == phi_of_counts(3, 1)


def test_a_warm_runs_own_evidence_is_kept_apart_from_its_prior(tmp_path):
    """phi_run keeps a warm run's starting counts beside its totals: the run's own evidence
    (``phi_run_deltas``) and the scene's history per run (``phi_scene_history``) come back, and
    their sum is the scene's Φ."""
    db = Database(tmp_path / "h.db")
    with db.write() as conn:
        pid = q.insert_problem(conn, {"domain": "d", "scene": {"n": 1}, "goal": []})
        scene = q.get_problem(conn, pid)["scene_key"]
        _, (cold, warm) = q.create_batch(conn, [(pid, "{}", 0), (pid, "{}", 1)], 1.0)
    for run, base, outcomes in (
        (cold, [], [("g", False), ("g", False), ("t", True)]),
        (warm, None, [("g", True), ("u", False)]),
    ):
        with db.write() as conn:
            claimed = q.claim_next_run(conn, 1)
            assert claimed is not None and claimed.id == run
            if base is None:
                base = q.phi_scene_rows(conn, scene)
            q.record_phi_prior(conn, run, base)
        table = SQLiteFeasibility(base)
        for key, ok in outcomes:
            table.record(key, ok)
        with db.write() as conn:
            table.flush(conn, run)
            table.merge_into_scene(conn, scene)
            q.finish_run(conn, run, status="solved", message="solved")
    conn = db.read()
    assert q.phi_run_rows(conn, warm) == [("g", 3, 1), ("t", 1, 1), ("u", 1, 0)]  # totals
    assert q.phi_run_deltas(conn, cold) == [("g", 2, 0), ("t", 1, 1)]
    assert q.phi_run_deltas(conn, warm) == [("g", 1, 1), ("u", 1, 0)]  # without its prior
    history = q.phi_scene_history(conn, scene)
    assert [r[0] for r in history] == [cold, cold, warm, warm]
    summed: dict[str, list[int]] = {}
    for _, key, a, s in history:
        summed.setdefault(key, [0, 0])
        summed[key][0] += a
        summed[key][1] += s
    assert sorted((k, a, s) for k, (a, s) in summed.items()) == q.phi_scene_rows(conn, scene)
    db.close()


def test_the_store_keeps_a_run_s_samples_and_a_warm_start_reloads_them(tmp_path):
    """Samples merged into the scene come back with ``load`` as the prior's, a plan's first and
    at most ``SAMPLES_PER_KEY`` per key; the run that kept each is named."""
    from lazytamp.planner.lazy.replay import SAMPLES_PER_KEY, Sample

    db = Database(tmp_path / "s.db")
    with db.write() as conn:
        pid = q.insert_problem(conn, {"domain": "d", "scene": {}, "goal": []})
        _, (first, second) = q.create_batch(conn, [(pid, "{}", 0), (pid, "{}", 1)], 1.0)
    cold = SQLiteFeasibility()
    for i in range(SAMPLES_PER_KEY + 2):
        if cold.wants_sample("grasp(b1)"):
            cold.keep_sample("grasp(b1)", Sample('["t",[]]', f'["t",[["i",{i}]]]'))
    cold.keep_sample("ik(b1)", Sample("in", "plan", in_plan=True))
    with db.write() as conn:
        cold.merge_into_scene(conn, "scene", first)
    warm = SQLiteFeasibility.load(db.read(), "scene")
    assert len(warm.prior_samples("grasp(b1)")) == SAMPLES_PER_KEY
    assert list(warm.prior_samples("ik(b1)")) == [Sample("in", "plan", True)]
    assert list(warm.samples()) == []  # the prior's are not this run's
    warm.keep_sample("grasp(b1)", Sample('["t",[]]', '["t",[["i",9]]]', in_plan=True))
    with db.write() as conn:
        warm.merge_into_scene(conn, "scene", second)
    rows = q.phi_scene_samples(db.read(), "scene")
    grasps = [s for k, s in rows if k == "grasp(b1)"]
    assert len(grasps) == SAMPLES_PER_KEY and grasps[0] == Sample(
        '["t",[]]', '["t",[["i",9]]]', True
    )
    owners = db.read().execute(
        "SELECT rank, run_id FROM phi_scene_samples WHERE key = 'grasp(b1)' ORDER BY rank"
    )
    assert [tuple(r) for r in owners][:2] == [(0, second), (1, first)]
    assert q.phi_scene_samples(db.read(), "other") == []
    db.close()
