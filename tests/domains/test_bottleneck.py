"""The bottleneck domain: feedback is necessary (paper, Section "Incorporating Feedback")."""

from __future__ import annotations

import threading
import time

import pytest

from lazytamp.domains.registry import get_domain
from lazytamp.domains.solve import DocumentError, load
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.structs import LazyConfig

PLUGIN = get_domain("bottleneck")
BUDGET = 3.0  # seconds, the same for both configurations


@pytest.mark.parametrize("index", [0, 2])
def test_feedback_switches_skeleton_and_solves_without_feedback_it_does_not(index):
    doc = PLUGIN.generate("bottleneck", "test", 3, seed=0)[index]
    events = []
    res = lazy(
        PLUGIN.build(PLUGIN.check(doc), seed=0),
        LazyConfig(),
        time_limit=BUDGET,
        seed=0,
        on_event=events.append,
    )
    assert res.status == "solved", res.message
    skeletons = [e.actions for e in events if e.kind == "skeleton_found"]
    assert len(skeletons) >= 2 and len(skeletons[0]) == 2  # pick, place near: the obvious one
    assert "near" in skeletons[0][1]
    failed = next(e for e in events if e.kind == "refinement_failed")
    assert failed.skeleton_id == 0 and failed.action_index == 1 and "near" in failed.action
    assert [a.name for a in res.plan] == ["open-lid", "pick", "place"]
    assert res.plan[-1].values["?r"] == "far"
    assert PLUGIN.violations(PLUGIN.check(doc), res) == []

    t0 = time.perf_counter()
    nofb = lazy(
        PLUGIN.build(PLUGIN.check(doc), seed=0),
        LazyConfig(feedback=False),
        time_limit=BUDGET,
        seed=0,
    )
    assert nofb.status == "deadline" and nofb.plan is None
    assert nofb.stats.skeletons > 100  # the same skeleton, refined again and again
    assert time.perf_counter() - t0 < BUDGET + 0.5


def test_cancel_from_another_thread_within_half_a_second():
    doc = PLUGIN.generate("bottleneck", "test", 1, seed=0)[0]
    problem = PLUGIN.build(PLUGIN.check(doc), seed=0)
    cancel = threading.Event()
    out = {}
    th = threading.Thread(
        target=lambda: out.update(
            res=lazy(problem, LazyConfig(feedback=False), time_limit=60.0, cancel=cancel)
        )
    )
    th.start()
    time.sleep(0.4)
    t0 = time.perf_counter()
    cancel.set()
    th.join(5.0)
    assert not th.is_alive() and time.perf_counter() - t0 < 0.5
    assert out["res"].status == "cancelled"


def test_deadline_is_honoured():
    doc = PLUGIN.generate("bottleneck", "test", 1, seed=0)[0]
    t0 = time.perf_counter()
    res = lazy(PLUGIN.build(PLUGIN.check(doc)), LazyConfig(feedback=False), time_limit=0.3)
    assert res.status == "deadline" and time.perf_counter() - t0 < 0.6


def test_the_near_bin_gap_is_real_but_tiny():
    doc = PLUGIN.generate("bottleneck", "test", 1, seed=0)[0]
    scene = doc.scene
    near = scene["bins"][0]
    (a0, a1), (b0, b1) = near["clutter"]
    width = scene["blocks"][0]["width"]
    assert b0 - a1 == pytest.approx(width + 1e-9, abs=1e-12)


def test_bad_documents_name_the_field():
    data = PLUGIN.generate("bottleneck", "test", 1, seed=0)[0].model_dump()
    data["scene"]["bins"][0]["lo"] = 9.0
    with pytest.raises(DocumentError, match=r"scene\.bins\.0"):
        load(data)
    data = PLUGIN.generate("bottleneck", "test", 1, seed=0)[0].model_dump()
    data["goal"] = [["on", "b1", "near"]]
    with pytest.raises(DocumentError, match=r"goal\.0: expected \['stored'"):
        load(data)
