"""Events: plain serialisable data, and no event objects at all without a listener."""

from __future__ import annotations

import json

import numpy as np
from test_lazy import GRAPH, _problem

import lazytamp.planner.events as events_mod
import lazytamp.planner.lazy.algorithm as lazy_mod
import lazytamp.planner.lazy.refine as refine_mod
from lazytamp.planner.events import Emitter, StreamEvaluated, to_jsonable
from lazytamp.planner.lazy.algorithm import ExpansionRelay, lazy_on_space
from lazytamp.planner.structs import LazyConfig
from tests.planner.lazy_fake_space import FakeSpace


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


def test_stream_values_stay_raw_until_to_dict_and_rows_round_trip():
    import dataclasses
    import pickle

    from lazytamp.planner.events import EVENT_TYPES, Event, SkeletonFound, event_row, row_to_dict

    q = np.array([0.5, 1.5])
    e = StreamEvaluated(
        skeleton_id=2, stream="ik", cg_key="ik(p)", inputs=(q, "b1"), outputs=((1, 2),)
    )
    assert e.inputs[0] is q  # nothing converted while the planner runs
    d = e.to_dict()
    assert d["inputs"] == [[0.5, 1.5], "b1"] and d["outputs"] == [[1, 2]]
    assert d["kind"] == "stream_evaluated" and d["t"] == e.t
    # the compact row pickles and decodes to the same dict
    assert row_to_dict(pickle.loads(pickle.dumps(event_row(e)))) == d
    # to_dict copies lists as dataclasses.asdict did, and equals asdict + kind for every type
    sk = SkeletonFound(
        skeleton_id=0, node_id=3, actions=["(a)"], cg=[{"stream": "s", "inputs": []}]
    )
    sd = sk.to_dict()
    sd["actions"].append("x")
    sd["cg"][0]["inputs"].append(1)
    assert sk.actions == ["(a)"] and sk.cg == [{"stream": "s", "inputs": []}]
    for kind, cls in EVENT_TYPES.items():
        fields = {f.name for f in dataclasses.fields(cls)} - {"t"}
        sample = cls(
            **{name: [] if name in ("actions", "cg", "inputs", "outputs") else 1 for name in fields}
        )
        assert sample.to_dict() == {**dataclasses.asdict(sample), "kind": kind}, kind

    @dataclasses.dataclass(slots=True)
    class Custom(Event):  # an event type defined elsewhere: its field names travel in the row
        kind = "custom"
        n: int

    row = event_row(Custom(n=4, t=1.0))
    assert row_to_dict(row) == {"t": 1.0, "n": 4, "kind": "custom"}
