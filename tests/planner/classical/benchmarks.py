"""The IPC STRIPS benchmark tasks (pyperplan's copy, kept beside the repository in
``shared/benchmarks/classical``): a task's domain and problem, or a skip when absent."""

from __future__ import annotations

from pathlib import Path

import pytest

from lazytamp.planner.pddl import load_domain, load_problem
from lazytamp.planner.pddl.model import Domain, Problem

CLASSICAL = Path(__file__).resolve().parents[3] / ".." / "shared" / "benchmarks" / "classical"
DOMAINS = ["blocks", "depot", "elevators", "gripper", "logistics", "miconic"]


def load_benchmark(domain: str, task: str) -> tuple[Domain, Problem]:
    """Task ``task`` ("task01") of benchmark ``domain`` with its domain file (the folder's
    ``domain.pddl`` or the task's own ``domainNN.pddl``); the test is skipped when absent."""
    if not CLASSICAL.is_dir():
        pytest.skip(f"benchmarks not available: {CLASSICAL} is absent")
    folder = CLASSICAL / domain
    dfile = folder / "domain.pddl"
    if not dfile.exists():
        dfile = folder / f"domain{task[-2:]}.pddl"
    d = load_domain(dfile)
    return d, load_problem(folder / f"{task}.pddl", d)
