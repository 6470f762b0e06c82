"""Events: plain serialisable data, and no event objects at all without a listener."""

from __future__ import annotations

import json

import numpy as np
from lazy_fake_space import FakeSpace
from test_lazy import GRAPH, _problem

import planner.events as events_mod
import planner.lazy as lazy_mod
import planner.refine as refine_mod
from planner.events import Emitter, StreamEvaluated, to_jsonable
from planner.lazy import ExpansionRelay, LazyConfig, lazy_on_space


def test_to_jsonable_renders_numpy_and_nested_values():
    v = {"q": np.array([1.0, 2.5]), "t": ((1, 2), (3, np.float64(4.5))), "x": np.int64(3)}
    assert to_jsonable(v) == {"q": [1.0, 2.5], "t": [[1, 2], [3, 4.5]], "x": 3}
    assert to_jsonable(float("inf")) == "inf"
    e = StreamEvaluated(skeleton_id=0, stream="s", cg_key="s()", inputs=[], outputs=None)
    d = json.loads(json.dumps(e.to_dict()))
    assert d["kind"] == "stream_evaluated" and d["outputs"] is None


def test_no_listener_builds_no_event(monkeypatch):
    built = []
    for mod in (lazy_mod, refine_mod):
        for name in dir(mod):
            obj = getattr(mod, name)
            if isinstance(obj, type) and issubclass(obj, events_mod.Event):

                def make(*a, _cls=obj, **k):
                    built.append(_cls.kind)
                    return _cls(*a, **k)

                monkeypatch.setattr(mod, name, make)
    space = FakeSpace(GRAPH, "s0", {"goal"}, h={"s0": 1.0, "m": 1.0})
    res = lazy_on_space(space, _problem(), LazyConfig(n_max=2), time_limit=2.0)
    assert res.solved and built == []
    relay = ExpansionRelay()
    space = FakeSpace(GRAPH, "s0", {"goal"}, h={"s0": 1.0, "m": 1.0}, on_expand=relay)
    got = []
    res = lazy_on_space(
        space, _problem(), LazyConfig(n_max=2), time_limit=2.0, on_event=got.append, relay=relay
    )
    assert res.solved and len(built) == len(got) > 0


def test_emitter_inactive_without_callback():
    assert not Emitter().active and Emitter(print).active
