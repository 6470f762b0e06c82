"""Action costs: what ``(increase (total-cost) X)`` makes an action cost, in search and in a plan.

Paper, Section "Feedback in A* Priority": A*'s cost of an action is c(a|s) = 1/φ(a|s), the
feasibility estimate replacing the action's unit cost.  A domain with PDDL action costs
(``:action-costs``; PDDLStream's cost functions such as ``(Dist ?q1 ?q2)``, evaluated by the
Python function the stream map gives for the stream file's ``(:function (Dist ?q1 ?q2) ...)``)
replaces that unit cost by the action's own cost: c(a|s) = cost(a)/φ(a|s), the same rule when
every action costs 1 (``lazytamp.planner.lazy.priority.LazyAStarPriority``).

* A domain with no cost effect at all, or a problem with ``unit_costs``, costs 1 per action: the
  paper's unit costs, unchanged.  Otherwise an action without a cost effect costs 0 (as in
  PDDL's ``:action-costs``).
* ``(increase (total-cost) 5)`` costs 5; ``(increase (total-cost) (f ?x ?y))`` costs the
  problem's initial value ``(= (f a b) v)`` when it states one, else the Python function ``f``
  on the concrete values of the arguments (called once per distinct arguments).
* In search an argument may still be an optimistic object ("#o<k>", not sampled yet): then
  the function's value is unknown and it costs 0 (PDDLStream's optimistic value of a function),
  a lower bound; the solution's reported cost evaluates the function on the bound values.

A function that raises, or returns something other than a non-negative finite number, is a
``CostError`` naming the function and its arguments.

Only g reads these costs: h (h_add on the optimistic relaxed problem,
``lazytamp.planner.lazy.optimistic``) still counts actions, so with costs far below 1 A* leans
on h and with costs far above 1 on g.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from lazytamp.planner.lazy.cg import is_optimistic
from lazytamp.planner.pddl.model import FunctionTerm, NumericConstant, NumericExpr
from lazytamp.planner.samplers import freeze_value
from lazytamp.planner.structs import BoundAction, PDDLStreamProblem


class CostError(ValueError):
    """A cost function that cannot be evaluated: missing, raising, or not a number >= 0."""


class NamedAction(Protocol):
    """What a search cost reads of a skeleton's action: its schema's name and its arguments."""

    @property
    def name(self) -> str: ...

    @property
    def args(self) -> tuple[str, ...]: ...


@dataclass
class ActionCosts:
    """The cost of each action of one problem (module docstring); ``unit``: every action costs 1."""

    problem: PDDLStreamProblem
    unit: bool
    # action name -> (parameter names, its cost expression or None)
    schemas: dict[str, tuple[tuple[str, ...], NumericExpr | None]]
    _cache: dict[tuple[str, Any], float] = field(default_factory=dict)

    @classmethod
    def of(cls, problem: PDDLStreamProblem) -> ActionCosts:
        """The costs of ``problem``; a ``CostError`` when an action's cost function has neither a
        Python function nor initial values."""
        actions = problem.domain.actions
        schemas = {a.name: (tuple(p.name for p in a.parameters), a.cost) for a in actions}
        unit = problem.unit_costs or all(a.cost is None for a in actions)
        costs = cls(problem, unit, schemas)
        if not unit:
            costs.check_functions()
        return costs

    def check_functions(self) -> None:
        known = {name for name, _ in self.problem.numeric}
        for action in self.problem.domain.actions:
            expr = action.cost
            if isinstance(expr, FunctionTerm):
                name = expr.name
                if name not in self.problem.functions and name not in known:
                    where = f" at {expr.loc}" if expr.loc else ""
                    raise CostError(
                        f"action {action.name!r} costs ({name} ...){where}, but no Python "
                        f"function computes {name!r}: give it in the stream map under {name!r} "
                        f"(for the stream file's (:function ({name} ...) ...)) or its values in "
                        "the initial state"
                    )

    def _term(self, name: str, args: Sequence[str]) -> float | tuple[FunctionTerm, tuple[str, ...]]:
        """An action's cost where it needs no function (unit costs, none, a constant), else its
        function term with the term's arguments named as in the action."""
        if self.unit:
            return 1.0
        entry = self.schemas.get(name)
        if entry is None:  # the skeleton search's goal action (``skeleton.GOAL_ACTION``)
            return 0.0
        params, expr = entry
        if expr is None:
            return 0.0
        if isinstance(expr, NumericConstant):
            return float(expr.value)
        binding = dict(zip(params, args, strict=True))
        return expr, tuple(binding.get(a, a) for a in expr.args)

    def search_cost(self, action: NamedAction) -> float:
        """cost(a) of a skeleton's action; 0 for a function of a not-yet-sampled object."""
        term = self._term(action.name, action.args)
        if isinstance(term, float):
            return term
        expr, names = term
        if any(is_optimistic(n) for n in names):
            return 0.0
        value = self.problem.value
        return self.evaluate(expr, names, tuple(value(n) for n in names))

    def plan_cost(self, plan: Sequence[BoundAction]) -> float:
        """The solution's cost: its actions' costs on the bound values."""
        return math.fsum(self.bound_cost(a) for a in plan)

    def bound_cost(self, action: BoundAction) -> float:
        term = self._term(action.name, action.args)
        if isinstance(term, float):
            return term
        expr, names = term
        values = _bound_values(expr.args, action.values, self.problem)
        return self.evaluate(expr, names, values)

    def evaluate(
        self, expr: FunctionTerm, names: tuple[str, ...], values: tuple[Any, ...]
    ) -> float:
        """``expr``'s function on concrete arguments: an initial value, else the Python
        function's (memoised per function and values)."""
        known = self.problem.numeric.get((expr.name, names))
        if known is not None:
            return known
        key = (expr.name, freeze_value(values))
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        fn = self.problem.functions.get(expr.name)
        shown = f"{expr.name}({', '.join(_short(v) for v in values)})"
        if fn is None:
            raise CostError(f"cost function {shown}: no initial value and no Python function")
        try:
            raw = fn(*values)
        except Exception as exc:  # noqa: BLE001 - a user's function: named, not a traceback
            raise CostError(f"cost function {shown} raised {type(exc).__name__}: {exc}") from None
        cost = _number(raw)
        if cost is None:
            raise CostError(f"cost function {shown} returned {_short(raw)}; expected a number >= 0")
        self._cache[key] = cost
        return cost


def _bound_values(
    args: tuple[str, ...], values: Mapping[str, Any], problem: PDDLStreamProblem
) -> tuple[Any, ...]:
    """The concrete values of a cost term's arguments: a parameter's bound value, a constant's."""
    return tuple(values[a] if a in values else problem.value(a) for a in args)


def _number(raw: Any) -> float | None:
    """``raw`` as a finite float >= 0, or None."""
    if isinstance(raw, bool):
        return None
    try:
        value = float(raw)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) and value >= 0.0 else None


def _short(value: Any, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
