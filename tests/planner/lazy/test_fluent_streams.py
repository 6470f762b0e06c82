"""Fluent streams (``:fluents``): the sampler receives, as PDDLStream's ``fluents=[...]``, the
facts of the state its action is refined in, on concrete values; Φ counts it under a CG key
that includes those facts, so feedback tells apart the same stream instance in two states."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.pddlstream import PDDLProblem, from_test, solution_of, to_problem
from lazytamp.planner.samplers import SamplerPool, from_gen_fn
from lazytamp.planner.structs import LazyConfig

DOMAIN = """(define (domain unstack)
  (:requirements :strips)
  (:predicates (Block ?b) (AtPose ?b ?p) (Holding ?b) (HandEmpty) (Clear ?b) (Done ?b))
  (:action pick
    :parameters (?b ?p)
    :precondition (and (Block ?b) (AtPose ?b ?p) (HandEmpty) (Clear ?b))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action stow
    :parameters (?b)
    :precondition (Holding ?b)
    :effect (and (Done ?b) (HandEmpty) (not (Holding ?b)))))
"""

STREAMS = """(define (stream unstack)
  (:stream test-clear
    :inputs (?b) :domain (Block ?b) :fluents (AtPose) :certified (Clear ?b)))
"""


class Pose:
    def __init__(self, z: float) -> None:
        self.z = z

    def __repr__(self) -> str:
        return f"Pose({self.z})"


@pytest.mark.parametrize("priority", ["astar", "levints"])
def test_a_fluent_stream_sees_the_state_it_is_refined_in(priority):
    top, bottom = Pose(1.0), Pose(0.0)
    seen: list[tuple[str, frozenset[tuple[Any, ...]]]] = []

    def clear(block: str, fluents: list[tuple[Any, ...]]) -> bool:
        """A block is clear when no block stands higher than it in the current state."""
        seen.append((block, frozenset(fluents)))
        mine = [p for _, b, p in fluents if b == block]
        return bool(mine) and all(p.z <= mine[0].z for _, _, p in fluents)

    init = [
        ("Block", "top"),
        ("Block", "bottom"),
        ("AtPose", "top", top),
        ("AtPose", "bottom", bottom),
        ("HandEmpty",),
    ]
    goal = ("Done", "bottom")
    problem = to_problem(
        PDDLProblem(DOMAIN, {}, STREAMS, {"test-clear": from_test(clear)}, init, goal)
    )
    table = InMemoryFeasibility()
    # the first skeleton picks the bottom block at once and fails; feedback under the key with
    # the state's facts turns the search to unstacking first (A*'s g, LevinTS's π̄ alike)
    config = LazyConfig(priority=priority, max_skeletons=5)
    result = lazy(problem, config, time_limit=20, feasibility=table)
    plan, _, _ = solution_of(problem, result)
    assert plan is not None, result.message
    assert [(a.name, a.args[0]) for a in plan] == [
        ("pick", "top"),
        ("stow", "top"),
        ("pick", "bottom"),
        ("stow", "bottom"),
    ]
    both = frozenset({("atpose", "top", top), ("atpose", "bottom", bottom)})
    alone = frozenset({("atpose", "bottom", bottom)})
    assert ("bottom", both) in seen  # the first skeleton: bottom under top, not clear
    assert ("bottom", alone) in seen  # the solution: top stowed away
    keys = {key: (tries, wins) for key, tries, wins in table.items()}
    bottom_keys = sorted((k for k in keys if k.startswith("test-clear(bottom,")), key=len)
    assert bottom_keys == [  # one stream instance, two states, two keys
        "test-clear(bottom,atpose(bottom,@v1))",
        "test-clear(bottom,atpose(bottom,@v1),atpose(top,@v0))",
    ]
    free, under = bottom_keys
    assert keys[under][1] == 0 and keys[free][1] >= 1


def test_a_fluent_sampler_instance_per_state():
    calls: list[tuple[Any, ...]] = []

    def gen(x: int, fluents: list[tuple[Any, ...]]) -> Iterator[tuple[int]]:
        calls.append((x, tuple(fluents)))
        yield (x + len(fluents),)

    pool = SamplerPool({"s": from_gen_fn(gen)})
    assert pool.get("s", (1,), [("at", 2)]).next().outputs == [(2,)]
    assert pool.get("s", (1,), [("at", 2), ("at", 3)]).next().outputs == [(3,)]
    assert pool.get("s", (1,), [("at", 2)]).next().exhausted  # the same instance as the first
    assert calls == [(1, (("at", 2),)), (1, (("at", 2), ("at", 3)))]


def test_a_fluent_sampler_without_the_keyword_is_named():
    init = [("Block", "top"), ("AtPose", "top", Pose(0.0)), ("HandEmpty",)]
    stream_map = {"test-clear": from_test(lambda block: True)}
    problem = to_problem(PDDLProblem(DOMAIN, {}, STREAMS, stream_map, init, ("Done", "top")))
    result = lazy(problem, LazyConfig(), time_limit=10)
    assert result.status == "sampler_error"
    assert "unexpected keyword argument 'fluents'" in result.message
    assert "a stream with :fluents: its sampler is called with fluents=[...]" in result.message
