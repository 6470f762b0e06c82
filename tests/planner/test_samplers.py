"""Sampler protocol (PDDLStream constructors) and the per-(stream, inputs) sampler pool."""

from __future__ import annotations

import numpy as np
import pytest

from lazytamp.planner.samplers import (
    SamplerPool,
    freeze_value,
    from_fn,
    from_gen_fn,
    from_list_gen_fn,
)


def test_list_gen_outputs_are_handed_out_one_per_evaluation():
    def gen(x):
        yield [(x, 1), (x, 2)]
        yield []
        yield [(x, 3)]

    pool = SamplerPool({"s": from_list_gen_fn(gen)})
    inst = pool.get("s", ("a",))
    outs = [inst.next() for _ in range(5)]
    assert [o.outputs for o in outs] == [[("a", 1)], [("a", 2)], [], [("a", 3)], []]
    assert outs[-1].exhausted


def test_pool_shares_instances_by_value_including_numpy_arrays():
    def gen(q):
        for i in range(3):
            yield (float(q[0]) + i,)

    pool = SamplerPool({"s": from_gen_fn(gen)})
    a = pool.get("s", (np.array([1.0, 2.0]),))
    b = pool.get("s", (np.array([1.0, 2.0]),))
    c = pool.get("s", (np.array([1.0, 3.0]),))
    assert a is b and a is not c and len(pool) == 2
    assert a.next().outputs == [(1.0,)] and b.next().outputs == [(2.0,)]
    assert freeze_value([np.zeros(2), {"k": [1]}]) == freeze_value([np.zeros(2), {"k": [1]}])


def test_unknown_stream_and_raising_sampler():
    pool = SamplerPool({"f": from_fn(lambda: 1 / 0)})
    with pytest.raises(KeyError, match="no sampler for stream 'g'"):
        pool.get("g", ())
    out = pool.get("f", ()).next()
    assert not out.success and out.error.startswith("ZeroDivisionError")
