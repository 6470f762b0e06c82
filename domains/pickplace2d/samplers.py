"""Numpy samplers of the 2-D pick-and-place streams (stream.pddl), seeded per problem build.

One ``numpy.random.Generator`` drives every sampler of a problem; refinement evaluates
streams in a deterministic order, so a seed fixes every sample.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from lazytamp.domains.pickplace2d.scene import (
    GRASP_RANGE,
    Scene,
    conf_free,
    grasp_conf,
    pose_free,
    reachable,
    transit,
)
from lazytamp.planner.samplers import StreamMap, from_fn, from_gen_fn, from_test


def stream_map(scene: Scene, rng: np.random.Generator) -> StreamMap:
    blocks = {b.name: b for b in scene.blocks}
    regions = {r.name: r for r in scene.regions}
    gripper = scene.gripper

    def sample_grasp(b: str) -> Iterator[tuple[float]]:
        h = blocks[b].height
        lo, hi = GRASP_RANGE[0] * h, GRASP_RANGE[1] * h
        while True:
            yield (float(rng.uniform(lo, hi)),)

    def sample_place(b: str, r: str) -> Iterator[tuple[float]]:
        w = blocks[b].width
        reg = regions[r]
        lo, hi = reg.lo + w / 2, reg.hi - w / 2
        if lo > hi:
            return  # the block does not fit: exhausted
        while True:
            yield (float(rng.uniform(lo, hi)),)

    def inverse_kinematics(b: str, p: float, g: float) -> tuple[tuple[float, float]] | None:
        q = grasp_conf(blocks[b].height, p, g)
        return (q,) if reachable(gripper, q) else None

    def plan_motion(q1: tuple[float, float], q2: tuple[float, float]) -> tuple[tuple]:
        return (transit(q1, q2, scene.travel_height),)

    def test_cfree_conf(q: tuple[float, float], o: str, p: float) -> bool:
        ob = blocks[o]
        return conf_free(gripper, q, ob.width, ob.height, p)

    def test_cfree_pose(b: str, p: float, o: str, p2: float) -> bool:
        return pose_free(blocks[b].width, p, blocks[o].width, p2)

    return {
        "sample-grasp": from_gen_fn(sample_grasp),
        "sample-place": from_gen_fn(sample_place),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "plan-motion": from_fn(plan_motion),
        "test-cfree-conf": from_test(test_cfree_conf),
        "test-cfree-pose": from_test(test_cfree_pose),
    }
