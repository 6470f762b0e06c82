"""The rearrangement domain's value hooks (Φ's samples as tagged JSON) and a warm start that
replays a cold run's samples: fewer evaluations, a plan the replay validator accepts."""

from __future__ import annotations

import numpy as np
import pytest

from lazytamp.domains.rearrangement.collision import Held
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.domains.rearrangement.scene import Pose
from lazytamp.domains.rearrangement.streams import Conf, Grasp, Segment, Trajectory
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.structs import LazyConfig
from tests.domains.rearrangement.test_rearrangement_end_to_end import smallest


def test_stream_values_round_trip_through_the_plugin_s_codec():
    codec = PLUGIN.value_codec()
    pose = Pose((0.1, -0.2, 0.3), (0.0, 0.0, 0.38268343236508984, 0.9238795325112867))
    grasp = Grasp(pose, 2)
    conf = Conf(tuple(float(x) for x in np.linspace(-1, 1, 7)))
    assert codec.loads(codec.dumps((pose, grasp, conf))) == (pose, grasp, conf)
    path = [np.linspace(0, 1, 7) * k for k in range(3)]
    traj = Trajectory(
        [
            Segment("transfer", "b1", "closed", path, Held("b1", pose)),
            Segment("retreat", None, "open", path[:2]),
        ]
    )
    back = codec.loads(codec.dumps((traj,)))[0]
    assert [s.to_json() for s in back.segments] == traj.to_json()
    assert back.segments[0].held == Held("b1", pose) and back.segments[1].held is None
    assert all(isinstance(q, np.ndarray) for q in back.segments[0].path)


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_a_warm_start_replays_the_cold_run_s_samples_and_its_plan_validates():
    doc = PLUGIN.check(smallest("clutter"))
    cold_table = InMemoryFeasibility()
    cold = lazy(PLUGIN.build(doc, seed=0), LazyConfig(), time_limit=30, feasibility=cold_table)
    assert cold.solved and cold.stats.samples_refused == 0
    warm_table = InMemoryFeasibility(
        prior=list(cold_table.items()), prior_samples=list(cold_table.samples())
    )
    warm = lazy(PLUGIN.build(doc, seed=0), LazyConfig(), time_limit=30, feasibility=warm_table)
    assert warm.solved and warm.stats.samples_replayed > 0
    assert warm.stats.stream_evaluations < cold.stats.stream_evaluations
    verdict = PLUGIN.validate(doc, PLUGIN.solution_to_json(doc, warm))
    assert verdict.valid, verdict.violation
