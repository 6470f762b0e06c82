"""Parse every domain and task of the IPC STRIPS benchmark set (pyperplan's copy, kept
beside the repository; skipped when absent): each init fact over declared objects with the
declared arity, known facts of a few domains, and the largest task parsed fast."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from lazytamp.planner.pddl import load_domain, load_problem
from lazytamp.planner.pddl.model import Atom, Domain

SHARED = Path(__file__).resolve().parents[3] / ".." / "shared"
CLASSICAL = SHARED / "benchmarks" / "classical"

pytestmark = [
    pytest.mark.shared,
    pytest.mark.skipif(
        not CLASSICAL.is_dir(), reason=f"benchmarks not available: {CLASSICAL} is absent"
    ),
]


def _tasks() -> list[tuple[Path, Path]]:
    if not CLASSICAL.is_dir():
        return []
    out = []
    for folder in sorted(p for p in CLASSICAL.iterdir() if p.is_dir()):
        for task in sorted(folder.glob("task*.pddl")):
            own = folder / f"domain{task.stem[4:]}.pddl"
            out.append((own if own.exists() else folder / "domain.pddl", task))
    return out


TASKS = _tasks()
_DOMAINS: dict[Path, Domain] = {}


def _domain(path: Path) -> Domain:
    if path not in _DOMAINS:
        _DOMAINS[path] = load_domain(path)
    return _DOMAINS[path]


def test_every_folder_has_tasks() -> None:
    folders = {t.parent.name for _, t in TASKS}
    assert {"blocks", "depot", "elevators", "gripper", "logistics", "miconic"} <= folders
    assert len(TASKS) > 100


@pytest.mark.parametrize(
    ("domain_file", "task_file"), TASKS, ids=[f"{t.parent.name}/{t.stem}" for _, t in TASKS]
)
def test_parse_task(domain_file: Path, task_file: Path) -> None:
    domain = _domain(domain_file)
    problem = load_problem(task_file, domain)
    assert problem.domain_name == domain.name
    assert problem.init and problem.objects
    # Every init fact is ground over declared objects / constants with the declared arity.
    known = set(problem.objects) | set(domain.constants)
    for fact in problem.init:
        assert domain.predicates[fact.predicate].arity == len(fact.args)
        assert set(fact.args) <= known
    assert problem.source == str(task_file)


def test_spot_checks() -> None:
    blocks = _domain(CLASSICAL / "blocks" / "domain.pddl")
    assert blocks.name == "blocks"
    assert [a.name for a in blocks.actions] == ["pick-up", "put-down", "stack", "unstack"]
    stack = blocks.action("stack")
    assert [p.name for p in stack.parameters] == ["?x", "?y"]
    assert {(e.atom.predicate, e.negated) for e in stack.effects} == {
        ("holding", True),
        ("clear", True),
        ("clear", False),
        ("handempty", False),
        ("on", False),
    }
    gripper = _domain(CLASSICAL / "gripper" / "domain.pddl")
    task = load_problem(CLASSICAL / "gripper" / "task01.pddl", gripper)
    assert len(task.objects) == 8 and len(task.init) == 15
    assert Atom("at-robby", ("rooma",)) in task.init
    elevators = _domain(CLASSICAL / "elevators" / "domain.pddl")
    assert elevators.types["slow-elevator"] == "elevator"
    assert elevators.types["elevator"] == "object"
    assert elevators.action("move-up-slow").parameters[0].type == "slow-elevator"
    miconic = _domain(CLASSICAL / "miconic" / "domain.pddl")
    assert len(miconic.actions) == 4


def test_largest_task_parses_fast() -> None:
    largest = max((t for _, t in TASKS), key=lambda t: t.stat().st_size)
    dom = next(d for d, t in TASKS if t == largest)
    domain = _domain(dom)
    start = time.perf_counter()
    problem = load_problem(largest, domain)
    elapsed = time.perf_counter() - start
    assert len(problem.init) > 1000
    # Generous bound (2 shared CPU cores); measured around 15 ms.
    assert elapsed < 1.0, f"parsing {largest} took {elapsed:.3f} s"
