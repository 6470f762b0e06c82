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


def test_pddlstreams_other_wrappers():
    from lazytamp.planner.samplers import (
        from_constant,
        from_gen,
        from_list_fn,
        from_sampler,
        from_test,
        negate_test,
    )

    draws = iter([(1,), None, (3,)])
    inst = from_sampler(lambda x: next(draws)).instance((0,))
    assert [inst.next().outputs for _ in range(3)] == [[(1,)], [], [(3,)]]
    twice = from_sampler(lambda x: (x,), max_attempts=2).instance((4,))
    assert [twice.next().outputs for _ in range(2)] == [[(4,)], [(4,)]] and twice.next().exhausted
    shared = from_gen([(7,), (8,)]).instance(("ignored",))
    assert [shared.next().outputs for _ in range(3)] == [[(7,)], [(8,)], []]
    assert from_constant((5, 6)).instance(()).next().outputs == [(5, 6)]
    once = from_list_fn(lambda x: [(x,), (x + 1,)]).instance((1,))
    assert once.next().outputs == [(1,), (2,)] and once.next().exhausted
    odd = from_test(negate_test(lambda x: x % 2 == 0))
    assert odd.instance((3,)).next().success and not odd.instance((4,)).next().success


def test_a_fluent_sampler_gets_the_fluents_keyword():
    seen = []
    test = from_fn(lambda x, fluents: seen.append(fluents) or (x,))
    assert test.instance((1,), [("at", 2)]).next().outputs == [(1,)]
    assert seen == [[("at", 2)]]
    with_default = from_fn(lambda x, fluents=(): (len(fluents),))
    assert with_default.instance((1,)).next().outputs == [(0,)]  # not a fluent stream: no keyword
