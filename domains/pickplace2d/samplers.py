"""Numpy samplers of the 2-D pick-and-place streams (stream.pddl), seeded per problem build.

One ``numpy.random.Generator`` drives every sampler of a problem; refinement evaluates
streams in a deterministic order, so a seed fixes every sample.
"""

from __future__ import annotations

import numpy as np

from lazytamp.domains.pickplace2d.scene import Scene, conf_free, reachable, transit
from lazytamp.domains.toy2d import (
    Conf2,
    grasp_conf,
    grasp_sampler,
    place_sampler,
    pose_test,
)
from lazytamp.planner.samplers import StreamMap, from_fn, from_gen_fn, from_test


def stream_map(scene: Scene, rng: np.random.Generator) -> StreamMap:
    blocks = {b.name: b for b in scene.blocks}
    regions = {r.name: (r.lo, r.hi) for r in scene.regions}
    gripper = scene.gripper

    def inverse_kinematics(b: str, p: float, g: float) -> tuple[Conf2] | None:
        q = grasp_conf(blocks[b].height, p, g)
        return (q,) if reachable(gripper, q) else None

    def plan_motion(q1: Conf2, q2: Conf2) -> tuple[tuple[tuple[float, ...], ...]]:
        return (transit(q1, q2, scene.travel_height),)

    def test_cfree_conf(q: Conf2, o: str, p: float) -> bool:
        ob = blocks[o]
        return conf_free(gripper, q, ob.width, ob.height, p)

    return {
        "sample-grasp": from_gen_fn(grasp_sampler(blocks, rng)),
        "sample-place": from_gen_fn(place_sampler(blocks, regions, rng)),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "plan-motion": from_fn(plan_motion),
        "test-cfree-conf": from_test(test_cfree_conf),
        "test-cfree-pose": from_test(pose_test(blocks)),
    }
