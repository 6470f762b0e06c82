"""The tagged-JSON codec of stream values (``lazytamp.planner.values``): exact round trips, domain
hooks, and a clear refusal of anything else (never pickle)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from lazytamp.planner.values import DEFAULT_CODEC, UnsupportedValue, ValueCodec, ValueHook


@dataclass(frozen=True)
class Pose:
    xy: tuple[float, float]


@dataclass(frozen=True)
class Grasp:
    pose: Pose
    k: int


HOOKS = (
    ValueHook("pose", Pose, lambda p: p.xy, Pose),
    ValueHook("grasp", Grasp, lambda g: (g.pose, g.k), lambda d: Grasp(*d)),
)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize(
    "value",
    [
        None,
        True,
        0,
        -(2**70),
        0.1 + 0.2,  # every bit of a double
        5e-324,
        float("inf"),
        float("-inf"),
        float("nan"),
        "b1",
        "",
        (),
        (1, (2.5, "x"), [None, False]),
        [[1.0, 2.0], (3,)],
        np.arange(6, dtype=np.float32).reshape(2, 3) / 7,
        np.array([np.nan, np.inf, -0.0]),
        np.array([1, 2], dtype=np.int64),
        np.array([True, False]),
        np.float64(0.3),
        np.int32(7),
        (np.zeros(0), np.eye(2)),
    ],
)
def test_round_trip_is_exact(value):
    text = DEFAULT_CODEC.dumps(value)
    json.loads(text)  # standard JSON (no NaN literals)
    assert _same(value, DEFAULT_CODEC.loads(text))
    assert DEFAULT_CODEC.dumps(DEFAULT_CODEC.loads(text)) == text  # equal values, equal text


def test_domain_types_go_through_their_hooks():
    codec = ValueCodec(HOOKS)
    g = (Grasp(Pose((0.1, -2.0)), 3), [Pose((1.0, 1.0))])
    text = codec.dumps(g)
    assert '"grasp"' in text and '"pose"' in text
    assert codec.loads(text) == g
    with pytest.raises(UnsupportedValue, match="Grasp"):
        DEFAULT_CODEC.dumps(g)  # without the hook the type is refused, by name


@pytest.mark.parametrize(
    "value",
    [
        {"a": 1},
        {1, 2},
        object(),
        (1, {"nested": 2}),
        np.array(["a", "b"]),
        np.array([object()], dtype=object),
        np.array([1 + 2j]),
        b"bytes",
    ],
)
def test_other_types_are_refused(value):
    with pytest.raises(UnsupportedValue, match="no codec for a value of type"):
        DEFAULT_CODEC.dumps(value)


def test_a_subclass_is_not_its_base():
    class Sub(tuple):
        pass

    with pytest.raises(UnsupportedValue):
        DEFAULT_CODEC.dumps(Sub((1,)))


@pytest.mark.parametrize(
    "text", ['["?", 1]', '["x", "pose", ["t", []]]', "[]", '"plain"', '["a", "<f8", [2], "AA"]']
)
def test_text_it_did_not_write_is_a_value_error(text):
    with pytest.raises(ValueError):
        DEFAULT_CODEC.loads(text)


def test_a_hook_is_given_once():
    with pytest.raises(ValueError, match="twice"):
        ValueCodec([*HOOKS, ValueHook("pose", tuple, tuple, tuple)])
