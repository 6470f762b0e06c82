"""A user's sampler bug (it raises, or returns no output tuple of its stream's arity) ends LAZY's
run with status "sampler_error" and a message naming the stream and the error, unless
``LazyConfig.max_sampler_errors`` tolerates it."""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.samplers import from_fn, from_gen_fn
from lazytamp.planner.structs import LazyConfig
from tests.planner.pickplace_problem import make_problem


def _with(stream: str, sampler):
    problem = make_problem(1, locked=())
    problem.stream_map[stream] = sampler
    return problem


def _raising(b, r):
    raise ValueError(f"no placement of {b} on {r}")


def test_a_raising_sampler_is_named_in_the_result_at_once():
    res = lazy(_with("sample-pose", from_fn(_raising)), time_limit=20.0)
    assert res.status == "sampler_error" and not res.solved
    assert "'sample-pose'" in res.message
    assert "ValueError: no placement of b1 on blue" in res.message
    assert res.stats.skeletons == 1 and res.stats.total_seconds < 10.0


def test_sampler_errors_tolerated_up_to_the_limit_then_the_run_stops():
    calls = []

    def counted(b, r):
        calls.append(r)
        raise RuntimeError("boom")

    cfg = LazyConfig(max_sampler_errors=2, n_max=10)
    res = lazy(_with("sample-pose", from_fn(counted)), cfg, time_limit=20.0)
    assert res.status == "sampler_error" and len(calls) == 3
    assert "stopped after 3 sampler errors (max_sampler_errors=2)" in res.message
    assert "RuntimeError: boom" in res.message


def test_unbounded_tolerance_keeps_searching_but_still_names_the_first_error():
    cfg = LazyConfig(max_sampler_errors=None, max_skeletons=2, n_max=2)
    res = lazy(_with("sample-pose", from_fn(_raising)), cfg, time_limit=20.0)
    assert res.status in ("max_skeletons", "no_skeleton")
    assert "sampler error(s), the first: the sampler of stream 'sample-pose'" in res.message


@pytest.mark.parametrize(
    ("sampler", "expected"),
    [
        (from_fn(lambda b, p, g: ("q", "extra")), "returned 2 values, expected 1 (:outputs (?q))"),
        (from_fn(lambda b, p, g: "q"), "returned a str 'q', not a tuple of output values"),
        (from_gen_fn(lambda b, p, g: iter([3.5])), "returned a float 3.5, not a tuple"),
    ],
)
def test_a_sampler_of_the_wrong_output_arity_is_named(sampler, expected):
    res = lazy(_with("ik", sampler), time_limit=20.0)
    assert res.status == "sampler_error"
    assert "the sampler of stream 'ik'" in res.message and expected in res.message
