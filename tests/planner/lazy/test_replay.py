"""Sample replay (``lazytamp.planner.lazy.replay``): a warm start's refinement tries the prior's
successful outputs first, tests still decide, and a cold run is unchanged.

The problems are the small pick-and-place domain of tests/planner/data/pickplace/ on a line:
poses and confs are floats, region ``red`` is [0, 1), ``blue`` [2, 3); IK succeeds on one call in
four (seeded), its conf is the pose plus a tenth of the grasp, and a conf is free of a block
more than 0.05 away from it.  So a cold run spends several IK evaluations per action.
"""

from __future__ import annotations

import random
from dataclasses import replace

import numpy as np

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.replay import (
    SAMPLES_PER_KEY,
    Sample,
    SampleReplay,
    SampleShelf,
    merge_samples,
)
from lazytamp.planner.samplers import from_gen_fn, from_test
from lazytamp.planner.structs import LazyConfig, LazyResult
from tests.planner.pickplace_problem import atom, make_problem

REGIONS = {"red": (0.0, 1.0), "blue": (2.0, 3.0)}
CLEARANCE = 0.05


def _problem(p2: float = 0.2, seed: int = 0):
    """b1 at 0.5 (red) to move to blue; b2 (locked) at ``p2``."""
    rng = random.Random(seed)

    def grasp(b):
        while True:
            yield (rng.choice([1, 2, 3]),)

    def pose(b, r):
        lo, hi = REGIONS[r]
        while True:
            yield (lo + (hi - lo) * rng.random(),)

    def ik(b, p, g):
        while True:
            yield (p + 0.1 * g,) if rng.random() < 0.25 else None

    def cfree(q, b, p):
        return abs(q - p) > CLEARANCE

    problem = make_problem(2, goal=atom("on", "b1", "blue"))
    stream_map = {
        **problem.stream_map,
        "sample-grasp": from_gen_fn(grasp),
        "sample-pose": from_gen_fn(pose),
        "ik": from_gen_fn(ik),
        "test-cfree": from_test(cfree),
    }
    return replace(problem, stream_map=stream_map, values={"p1": 0.5, "p2": p2})


def _valid(result: LazyResult, p2: float) -> bool:
    """The plan's values satisfy every certified fact: IK, the region, clearance from b2."""
    assert result.plan is not None
    for step in result.plan:
        v = step.values
        p = 0.5 if v["?p"] == "p1" else v["?p"]
        if v["?q"] != p + 0.1 * v["?g"] or abs(v["?q"] - p2) <= CLEARANCE:
            return False
        if step.name == "place":
            lo, hi = REGIONS[v["?r"]]
            if not lo <= p < hi:
                return False
    return True


def _solve(table, p2=0.2, replay=True):
    return lazy(_problem(p2), LazyConfig(replay=replay), time_limit=20.0, feasibility=table)


def _cold(p2=0.2):
    table = InMemoryFeasibility()
    result = _solve(table, p2)
    assert result.solved and _valid(result, p2)
    return result, list(table.items()), list(table.samples())


def test_the_prior_s_proven_samples_are_replayed_first():
    cold, phi, samples = _cold()
    assert any(s.in_plan for _, s in samples)  # the plan's outputs are kept, marked
    warm_table = InMemoryFeasibility(prior=phi, prior_samples=samples)
    warm = _solve(warm_table)
    assert warm.solved and _valid(warm, 0.2)
    assert warm.stats.samples_replayed == 4  # grasp, place pose, two IK solutions
    assert warm.stats.stream_evaluations < cold.stats.stream_evaluations
    assert [s.values for s in warm.plan or []] == [s.values for s in cold.plan or []]
    # Φ counts the replayed evaluations as attempts and successes
    ik_keys = [k for k, _ in samples if k.startswith("ik(")]
    assert all(warm_table.successes(k) > dict((k, s) for k, _, s in phi)[k] for k in ik_keys)


def test_without_replay_a_warm_run_samples_as_a_cold_one():
    cold, phi, samples = _cold()
    off = _solve(InMemoryFeasibility(prior=phi, prior_samples=samples), replay=False)
    assert off.stats.samples_replayed == 0
    assert off.stats.stream_evaluations == cold.stats.stream_evaluations
    again = _solve(InMemoryFeasibility())  # a cold run (replay on, nothing to replay)
    assert again.stats.samples_replayed == 0
    assert [s.values for s in again.plan or []] == [s.values for s in cold.plan or []]


def test_only_a_plan_s_samples_are_replayed():
    """Successes outside a returned plan (all a run that found none has) are kept, not replayed:
    the warm run samples as it would without them."""
    cold, phi, samples = _cold()
    unproven = [(k, Sample(s.inputs, s.outputs)) for k, s in samples]
    warm = _solve(InMemoryFeasibility(prior=phi, prior_samples=unproven))
    assert warm.stats.samples_replayed == 0
    assert warm.stats.stream_evaluations == cold.stats.stream_evaluations


def test_a_replayed_value_that_fails_a_downstream_test_falls_back_to_sampling():
    """b2 now stands where the prior's placement put the arm: the replayed place pose and its
    IK come out, the clearance test refutes them, and refinement samples a new placement."""
    cold, phi, samples = _cold()
    place = next(s for s in cold.plan or [] if s.name == "place")
    blocked = place.values["?q"]
    warm = _solve(InMemoryFeasibility(prior=phi, prior_samples=samples), p2=blocked)
    assert warm.solved and _valid(warm, blocked)
    assert warm.stats.samples_replayed >= 3  # the grasp, the pick IK, the place pose...
    new_place = next(s for s in warm.plan or [] if s.name == "place")
    assert new_place.values["?p"] != place.values["?p"]  # ...but not kept: sampled afresh


def test_a_sample_is_replayed_only_for_the_inputs_it_was_made_from():
    """b1 starts elsewhere: the keys are the same, the pick's inputs are not."""
    _, phi, samples = _cold()
    assert [s for k, s in samples if k.startswith("ik(b1,p1,")]  # the pick's IK was kept
    problem = replace(_problem(), values={"p1": 0.7, "p2": 0.2})
    events: list = []
    warm = lazy(
        problem,
        LazyConfig(),
        time_limit=20.0,
        feasibility=InMemoryFeasibility(prior=phi, prior_samples=samples),
        on_event=events.append,
    )
    assert warm.solved
    for step in warm.plan or []:
        if step.name == "pick":
            assert step.values["?q"] == 0.7 + 0.1 * step.values["?g"]
    replayed = [e for e in events if e.kind == "stream_evaluated" and e.replayed]
    # the grasps (input b1) and the placement (b1, blue) replay, never an IK on the new p1
    assert {e.stream for e in replayed} >= {"sample-grasp", "sample-pose"}
    assert not [e for e in replayed if e.stream == "ik" and e.inputs[1] == 0.7]
    assert len(replayed) == warm.stats.samples_replayed


def test_values_without_a_codec_are_not_kept_and_are_counted():
    class Opaque:
        pass

    table = InMemoryFeasibility()
    replay = SampleReplay(table, None, replay=True)
    replay.keep("s(a)", ("a",), None, (Opaque(),))
    replay.keep("s(a)", ("a",), None, (np.arange(3.0),))
    assert replay.refused == 1 and replay.kept == 1
    ((key, sample),) = table.samples()
    assert key == "s(a)" and '"a"' in sample.outputs  # the array, tagged
    long = ("x" * 20_000,)
    replay.keep("s(b)", ("b",), None, long)
    assert replay.refused == 2 and len(list(table.samples())) == 1


def test_samples_are_bounded_per_key_with_a_plan_s_first():
    shelf = SampleShelf()
    for i in range(SAMPLES_PER_KEY + 2):
        if shelf.has_room("k"):
            shelf.add("k", Sample(f"i{i}", f"o{i}"))
    # the first successes are kept (newer ahead)
    assert [s.inputs for s in shelf.get("k")] == [f"i{i}" for i in range(SAMPLES_PER_KEY)][::-1]
    assert not shelf.has_room("k")
    shelf.add("k", Sample("i2", "o2", in_plan=True))  # an earlier sample that made the plan
    shelf.add("k", Sample("ip", "op", in_plan=True))
    kept = shelf.get("k")
    assert len(kept) == SAMPLES_PER_KEY
    assert [(s.inputs, s.in_plan) for s in kept[:2]] == [("ip", True), ("i2", True)]
    merged = merge_samples([Sample("n", "n")], kept, limit=3)
    assert [s.inputs for s in merged] == ["ip", "i2", "n"]  # plan samples, then the newer
