"""The line world's samplers and the geometric replay, independent of the planner."""

from __future__ import annotations

import numpy as np

from lazytamp.domains.continuous_tamp.scene import problem, world_of
from lazytamp.domains.continuous_tamp.world import CARRY, GRASP, Q0, replay, stream_map
from lazytamp.domains.registry import get_domain

PLUGIN = get_domain("continuous_tamp")


def _world(name: str):
    return world_of(PLUGIN.check(problem(name)))


def _mirror_plan(carry: float = CARRY) -> list:
    above, there = (-2.0, carry), (2.0, carry)
    return [
        ("move", ("r0", Q0, (Q0, above), above)),
        ("pick", ("r0", "a", (-2.0, 0.0), GRASP, above)),
        ("move", ("r0", above, (above, there), there)),
        ("place", ("r0", "a", (2.0, 0.0), GRASP, there)),
        ("move", ("r0", there, (there, Q0), Q0)),
    ]


def test_the_replay_accepts_a_valid_plan_and_names_the_first_violation():
    world = _world("mirror")
    assert replay(world, _mirror_plan()) is None
    # the same plan as JSON gives it: lists for tuples
    as_json = [
        (n, [list(a) if isinstance(a, tuple) else a for a in args]) for n, args in _mirror_plan()
    ]
    assert replay(world, as_json) is None
    assert replay(world, _mirror_plan()[:-1]).startswith("goal: ")  # r0 not back at start
    moved = _mirror_plan()
    moved[2] = ("move", ("r0", (0.0, 0.0), ((0.0, 0.0), (2.0, CARRY)), (2.0, CARRY)))
    assert replay(world, moved).startswith("step 2: move: robot r0 cannot move")
    assert "IK conf" in replay(world, _mirror_plan(carry=4.0))
    twice = _mirror_plan()
    twice.insert(1, twice[0])
    assert replay(world, twice).startswith("step 1: move")  # a move after a move


def test_a_place_onto_another_block_and_cooking_off_the_stove_are_refused():
    blocked = _world("blocked")  # b sits at 7.5: placing a at 8 collides
    plan = [
        ("move", ("r0", Q0, (Q0, (0.0, 5.0)), (0.0, 5.0))),
        ("pick", ("r0", "a", (0.0, 0.0), GRASP, (0.0, 5.0))),
        ("move", ("r0", (0.0, 5.0), ((0.0, 5.0), (8.0, 5.0)), (8.0, 5.0))),
        ("place", ("r0", "a", (8.0, 0.0), GRASP, (8.0, 5.0))),
    ]
    assert replay(blocked, plan) == "step 3: place: a at (8.0, 0.0) collides with b"
    cook = world_of(PLUGIN.check(problem("cook")))
    assert replay(cook, [("cook", ("a", "stove"))]) == "step 0: cook: a is not on the stove"


def test_samplers_sample_inside_regions_and_test_overlap_by_width():
    world = world_of(PLUGIN.check(problem("tight")))
    sm = stream_map(world, np.random.default_rng(0))
    inst = sm["s-region"].instance(("a", "red"))
    samples = [inst.next().outputs[0][0] for _ in range(50)]
    assert all(world.inside("a", p[0], "red") and p[1] == 0.0 for p in samples)
    assert len({p[0] for p in samples}) == 50  # continuous draws
    assert sm["s-ik"].instance(("a", (6.0, 0.0), GRASP)).next().outputs == [((6.0, CARRY),)]
    assert sm["t-cfree"].instance(("a", (0.0, 0.0), "b", (2.0, 0.0))).next().outputs == []
    assert world.collide("a", 0.0, "b", 2.0) and not world.collide("a", 0.0, "b", 2.01)
    assert not world.collide("a", 0.0, "a", 0.0)
    assert world.inside("a", 6.0, "red") and not world.inside("a", 9.5, "red")
    wide = world_of(
        PLUGIN.check(
            problem("tight").model_copy(
                update={
                    "scene": {
                        **problem("tight").scene,
                        "blocks": [{"name": "a", "x": 0.0, "width": 4.0}, {"name": "b", "x": -5.0}],
                    }
                }
            )
        )
    )
    assert wide.collide("a", 0.0, "b", 2.9) and not wide.inside("a", 6.0, "red")
