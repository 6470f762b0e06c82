"""Grounding is deterministic: a digest of the whole ``GroundTask`` (facts in id order,
initial state, goal, operators, axioms, strata, static facts) for hand-made domains that
use every feature of the normaliser (quantifiers, implications, conditional effects,
derived predicates, a complex goal, costs) and for small IPC tasks.  A change to the
grounder that renumbers facts or reorders operators changes the search trees, so it
must show up here."""

from __future__ import annotations

import hashlib

import pytest

from lazytamp.planner.classical.grounding import GroundTask, ground
from tests.planner import hand_domains as hd
from tests.planner.classical.benchmarks import load_benchmark

COMPLEX_GOAL_PROBLEM = hd.DERIVED_PROBLEM.replace(
    "(:goal (and (above a c) (not (above b a))))", "(:goal (or (above a c) (not (clear b))))"
)

HAND = {
    "derived": (hd.DERIVED_DOMAIN, hd.DERIVED_PROBLEM),
    "complex-goal": (hd.DERIVED_DOMAIN, COMPLEX_GOAL_PROBLEM),
    "briefcase": (hd.BRIEFCASE_DOMAIN, hd.BRIEFCASE_PROBLEM),
    "roads": (hd.ROADS_DOMAIN, hd.ROADS_PROBLEM),
    "quant": (hd.QUANT_DOMAIN, hd.QUANT_PROBLEM),
}

BENCHMARKS = [
    ("blocks", "task05"),
    ("depot", "task01"),
    ("elevators", "task01"),
    ("gripper", "task02"),
    ("logistics", "task01"),
    ("miconic", "task03"),
]


def digest(task: GroundTask) -> str:
    parts = [
        task.name,
        [str(f) for f in task.facts],
        sorted(task.init),
        task.goal,
        task.goal_neg,
        task.operators,
        task.axioms,
        sorted(task.derived),
        task.num_strata,
        sorted(str(a) for a in task.static_facts),
        task.use_costs,
    ]
    assert all(task.fact_index[f] == i for i, f in enumerate(task.facts))
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:16]


HAND_DIGESTS = {
    "briefcase": "e55d6dbb9ecaa5df",
    "complex-goal": "f1b47041a135c5b4",
    "derived": "a0ac278e715c502f",
    "quant": "7a4ee11df0fa53ba",
    "roads": "309f802ef099bdde",
}
BENCHMARK_DIGESTS = {
    ("blocks", "task05"): "0b2b73061aff135c",
    ("depot", "task01"): "f7e3e04d1646f45d",
    ("elevators", "task01"): "028072a9c5b48cd5",
    ("gripper", "task02"): "d8a9517b5fb7bcf5",
    ("logistics", "task01"): "95bfa9af60e91a6e",
    ("miconic", "task03"): "bed509d59d01b230",
}


@pytest.mark.parametrize("name", sorted(HAND))
def test_hand_domain_grounding_is_unchanged(name):
    task = ground(*hd.load(*HAND[name]))
    assert digest(task) == HAND_DIGESTS[name]


@pytest.mark.shared
@pytest.mark.parametrize(("domain", "task"), BENCHMARKS)
def test_benchmark_grounding_is_unchanged(domain, task):
    assert digest(ground(*load_benchmark(domain, task))) == BENCHMARK_DIGESTS[(domain, task)]
