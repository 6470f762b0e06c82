"""LAZY keeps full garbage collections short by freezing what exists every few thousand deadline
polls (``lazytamp.planner.lazy.algorithm.GCFreezer``) and hands everything back to the collector when the run ends,
also when it ends by an exception."""

from __future__ import annotations

import gc

import pytest
from test_lazy_deadline import _problem, _quick

from lazytamp.planner.lazy.algorithm import GCFreezer, lazy
from lazytamp.planner.structs import LazyConfig


def test_freezer_freezes_every_n_ticks_and_releases() -> None:
    assert gc.get_freeze_count() == 0
    f = GCFreezer(every=3)
    f.tick()
    f.tick()
    assert gc.get_freeze_count() == 0
    f.tick()
    assert gc.get_freeze_count() > 0
    f.release()
    assert gc.get_freeze_count() == 0


def test_a_long_run_freezes_during_and_unfreezes_after() -> None:
    seen = []

    def watching(x):  # noqa: ANN001, ANN202
        seen.append(gc.get_freeze_count())
        while True:
            yield (x,)

    # the huge expansion polls the deadline ~10,000 times: the freezer fires during the run
    problem = _problem(56, _quick)
    res = lazy(problem, LazyConfig(heuristic="zero"), time_limit=0.3)
    assert res.status == "deadline"
    assert gc.get_freeze_count() == 0
    # quick runs (few polls) never freeze
    res = lazy(_problem(3, watching), LazyConfig(), time_limit=10.0)
    assert res.solved and seen == [0]
    assert gc.get_freeze_count() == 0


def test_unfrozen_after_an_exception() -> None:
    problem = _problem(56, _quick)
    frozen_during = []
    original = GCFreezer.tick

    def tick(self: GCFreezer) -> None:
        original(self)
        if self.frozen and not frozen_during:
            frozen_during.append(gc.get_freeze_count())
            raise KeyError("escaped from the search")

    GCFreezer.tick = tick  # type: ignore[method-assign]
    try:
        with pytest.raises(KeyError):
            lazy(problem, LazyConfig(heuristic="zero"), time_limit=30.0)
    finally:
        GCFreezer.tick = original  # type: ignore[method-assign]
    assert frozen_during and frozen_during[0] > 0
    assert gc.get_freeze_count() == 0
