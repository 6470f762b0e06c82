"""``solve_document``: a learned policy's code is imported before the run's time limit starts."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

import lazytamp.domains.solve as solve
from lazytamp.planner.structs import LazyConfig, LazyResult

ROOT = Path(__file__).resolve().parents[2]


def _document() -> dict[str, Any]:
    return json.loads((ROOT / "examples" / "pickplace2d.json").read_text())


def _recording(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, Any, float]]:
    """Replace the policy import (a 0.2 s stand-in for torch's) and Algorithm 1 by recorders."""
    calls: list[tuple[str, Any, float]] = []

    def import_policy(name: str | None) -> None:
        time.sleep(0.2)
        calls.append(("import", name, time.perf_counter()))

    def lazy(problem: Any, config: LazyConfig, **kw: Any) -> LazyResult:
        calls.append(("lazy", config.policy, kw["started"]))
        return LazyResult("deadline", None, message="stub")

    monkeypatch.setattr(solve, "import_policy", import_policy)
    monkeypatch.setattr(solve, "lazy", lazy)
    return calls


def test_the_policy_is_imported_before_the_time_limit_starts(monkeypatch):
    calls = _recording(monkeypatch)
    config = LazyConfig(priority="levints", search="beam", beam_width=1, policy="gat")
    result, solution = solve.solve_document(_document(), config, seed=0, time_limit=5.0)
    assert result.status == "deadline" and solution is None
    assert [c[:2] for c in calls] == [("import", "gat"), ("lazy", "gat")]
    imported, started = calls[0][2], calls[1][2]
    assert started >= imported  # the 0.2 s import is not on the run's clock


def test_astar_imports_no_policy(monkeypatch):
    calls = _recording(monkeypatch)
    solve.solve_document(_document(), LazyConfig(), seed=0, time_limit=5.0)
    assert [c[0] for c in calls] == ["lazy"]


def test_an_unknown_policy_is_refused_by_name_before_anything_runs():
    config = LazyConfig(priority="levints", policy="nonesuch")
    with pytest.raises(ValueError, match="unknown policy 'nonesuch'.*uniform"):
        solve.solve_document(_document(), config, seed=0, time_limit=5.0)
