"""PDDLStream's Python entry point: ``PDDLProblem``, its goal formulas, the sampler wrappers and
``solve``, so that a PDDLStream user's script runs on LAZY unchanged but for its imports.

Paper, Section "Background: PDDL and PDDLStream": a PDDLStream problem is the domain (P, A, Ψ)
(``domain_pddl``; ``stream_pddl``, one stream file's text or a list of them) with the stream
map from stream names to samplers, and the problem (I, G) (``init``, ``goal``) over objects
that are arbitrary Python values.  ``solve`` runs Algorithm 1 (``lazytamp.planner.lazy.
algorithm.lazy``) on it.

As in PDDLStream:

* facts are tuples ``(predicate, value, ...)``; ``("=", (f, value, ...), number)`` states a
  function's value; goals combine facts with ``And`` / ``Or`` / ``Not`` / ``Imply`` /
  ``Exists`` / ``ForAll`` / ``Equal`` (tuples headed by the connective, variables ``"?x"``);
* ``constant_map`` gives the Python value of each domain constant it names;
* the stream map holds, per stream, a sampler of ``from_gen_fn`` / ``from_list_gen_fn`` /
  ``from_fn`` / ``from_test`` / ``from_list_fn`` / ``from_gen`` / ... (a bare callable is a
  list generator function, as PDDLStream's ``from_list_gen_fn`` is the identity), and per
  stream-file ``:function`` the Python function computing it (action costs:
  ``lazytamp.planner.lazy.costs``); names are case-insensitive;
* ``solve`` returns ``Solution(plan, cost, evaluations)``: the plan as ``Action(name, args)``
  with the user's Python values (sampled ones included), its cost, and the facts it rests on
  (the initial facts and those its stream evaluations certified), or ``(None, inf, init)``.

Objects are named internally: a string that is a PDDL name keeps it (lower-cased) where no
other value has it, a constant its constant's name, anything else ``@v<k>`` in order of first
use; equal values (numpy arrays included: ``lazytamp.planner.samplers.freeze_value``) are one
object.  Bad input is a ``PDDLStreamError`` (a ``ValueError``) naming what is wrong; bad PDDL
text a ``PDDLError`` naming ``domain_pddl`` / ``stream_pddl`` with line and column.
"""

from __future__ import annotations

import math
import re
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

from lazytamp.planner.events import EventCallback
from lazytamp.planner.pddl import model as m
from lazytamp.planner.pddl.parser import merge_streams, parse_domain, parse_streams
from lazytamp.planner.samplers import (
    Sampler,
    StreamMap,
    freeze_value,
    from_constant,
    from_fn,
    from_gen,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
    negate_test,
)
from lazytamp.planner.structs import LazyConfig, LazyResult, PDDLStreamProblem

__all__ = [
    "Action",
    "And",
    "Equal",
    "Exists",
    "ForAll",
    "Imply",
    "Not",
    "Or",
    "PDDLProblem",
    "PDDLStreamError",
    "Solution",
    "from_constant",
    "from_fn",
    "from_gen",
    "from_gen_fn",
    "from_list_fn",
    "from_list_gen_fn",
    "from_sampler",
    "from_test",
    "negate_test",
    "print_solution",
    "solve",
    "to_problem",
]

PDDLText = str | Path


class PDDLStreamError(ValueError):
    """A PDDLStream problem that cannot be solved as given; the message names what is wrong."""


class PDDLProblem(NamedTuple):
    """PDDLStream's problem tuple: ``domain_pddl`` and ``stream_pddl`` are PDDL text (or a
    ``Path`` to a file; ``stream_pddl`` also a list of them, or None for no streams)."""

    domain_pddl: PDDLText
    constant_map: Mapping[str, Any]
    stream_pddl: PDDLText | Sequence[PDDLText] | None
    stream_map: Mapping[str, Any]
    init: Sequence[Sequence[Any]]
    goal: Any


class Action(NamedTuple):
    """One step of a plan: the action's name and its arguments' Python values."""

    name: str
    args: tuple[Any, ...]


@dataclass(frozen=True)
class Solution:
    """``plan, cost, evaluations = solve(...)``; ``result`` is LAZY's own (status, stats,
    message)."""

    plan: list[Action] | None
    cost: float
    evaluations: list[tuple[Any, ...]]
    result: LazyResult | None = field(default=None, compare=False, repr=False)

    def __iter__(self) -> Iterator[Any]:
        return iter((self.plan, self.cost, self.evaluations))

    def __len__(self) -> int:
        return 3


# ---------------------------------------------------------------------------
# Goal formulas, as PDDLStream writes them (tuples headed by the connective)


def And(*parts: Any) -> tuple[Any, ...]:
    return ("and", *parts)


def Or(*parts: Any) -> tuple[Any, ...]:
    return ("or", *parts)


def Not(part: Any) -> tuple[Any, ...]:
    return ("not", part)


def Imply(antecedent: Any, consequent: Any) -> tuple[Any, ...]:
    return ("imply", antecedent, consequent)


def Exists(variables: Sequence[str], body: Any) -> tuple[Any, ...]:
    return ("exists", tuple(variables), body)


def ForAll(variables: Sequence[str], body: Any) -> tuple[Any, ...]:
    return ("forall", tuple(variables), body)


def Equal(left: Any, right: Any) -> tuple[Any, ...]:
    return ("=", left, right)


# ---------------------------------------------------------------------------
# Python values <-> object names

_PDDL_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


class Names:
    """The object name of each Python value of a problem, and the value of each name."""

    def __init__(self) -> None:
        self.values: dict[str, Any] = {}
        self._by_value: dict[Any, str] = {}
        self._count = 0

    def add(self, name: str, value: Any) -> str:
        key = _key(value)
        known = self._by_value.get(key)
        if known is not None:
            return known
        self._by_value[key] = name
        self.values[name] = value
        return name

    def constant(self, name: str, value: Any) -> None:
        """A domain constant's value (two constants may share one: both keep it)."""
        self.values[name] = value
        self._by_value.setdefault(_key(value), name)

    def name(self, value: Any) -> str:
        """The name of ``value``, given on first use."""
        known = self._by_value.get(_key(value))
        if known is not None:
            return known
        if isinstance(value, str) and _PDDL_NAME.match(value) and value.lower() not in self.values:
            return self.add(value.lower(), value)
        self._count += 1
        return self.add(f"@v{self._count - 1}", value)


def _key(value: Any) -> Any:
    return (type(value).__name__, freeze_value(value))


# ---------------------------------------------------------------------------
# Building the planner's problem


def _text(source: PDDLText, what: str) -> tuple[str, str]:
    """PDDL text and the file name its errors give."""
    if isinstance(source, Path):
        try:
            return source.read_text(encoding="utf-8"), str(source)
        except (OSError, UnicodeDecodeError) as exc:
            raise PDDLStreamError(f"{what}: cannot read {source}: {exc}") from None
    if not isinstance(source, str):
        raise PDDLStreamError(f"{what} is PDDL text (a str) or a Path, got {type(source).__name__}")
    return source, what


def _stream_sources(stream_pddl: Any) -> list[tuple[str, str]]:
    if stream_pddl is None:
        return []
    if isinstance(stream_pddl, (str, Path)):
        return [_text(stream_pddl, "stream_pddl")]
    if isinstance(stream_pddl, (list, tuple)):
        return [_text(s, f"stream_pddl[{i}]") for i, s in enumerate(stream_pddl)]
    raise PDDLStreamError(
        f"stream_pddl is PDDL text, a Path or a list of them, got {type(stream_pddl).__name__}"
    )


def _fact(fact: Any, names: Names, what: str, variables: frozenset[str] = frozenset()) -> m.Atom:
    """One fact tuple ``(predicate, value, ...)`` as an atom over object names (variables
    ``"?x"`` of an enclosing quantifier kept)."""
    if not isinstance(fact, (tuple, list)) or not fact or not isinstance(fact[0], str):
        raise PDDLStreamError(f"{what}: expected a fact (predicate, value, ...), got {_show(fact)}")
    args = []
    for v in fact[1:]:
        if isinstance(v, str) and v.startswith("?"):
            if v.lower() not in variables:
                raise PDDLStreamError(f"{what} {_show(fact)}: variable {v!r} is not quantified")
            args.append(v.lower())
        else:
            args.append(names.name(v))
    return m.Atom(fact[0].lower(), tuple(args))


def _show(fact: Any) -> str:
    text = repr(tuple(fact)) if isinstance(fact, list) else repr(fact)
    return text if len(text) <= 100 else text[:97] + "..."


_CONNECTIVES = ("and", "or", "not", "imply", "exists", "forall")


def goal_condition(goal: Any, names: Names, variables: frozenset[str] = frozenset()) -> m.Condition:
    """A PDDLStream goal formula as a condition over object names."""
    if isinstance(goal, (tuple, list)) and goal and isinstance(goal[0], (tuple, list)):
        goal = ("and", *goal)  # a list of facts: their conjunction
    if not isinstance(goal, (tuple, list)) or not goal or not isinstance(goal[0], str):
        raise PDDLStreamError(f"goal: expected a fact or a formula, got {_show(goal)}")
    head = goal[0].lower()
    if head not in _CONNECTIVES:
        return _fact(goal, names, "goal", variables)
    if head in ("and", "or"):
        parts = tuple(goal_condition(p, names, variables) for p in goal[1:])
        return m.And(parts) if head == "and" else m.Or(parts)
    if head == "not" and len(goal) == 2:
        return m.Not(goal_condition(goal[1], names, variables))
    if head == "imply" and len(goal) == 3:
        ante, cons = (goal_condition(p, names, variables) for p in goal[1:])
        return m.Imply(ante, cons)
    if head in ("exists", "forall") and len(goal) == 3 and isinstance(goal[1], (tuple, list)):
        bound = [v for v in goal[1] if isinstance(v, str) and v.startswith("?")]
        if len(bound) != len(goal[1]):
            raise PDDLStreamError(f"goal {_show(goal)}: quantified variables are '?x' strings")
        params = tuple(m.Parameter(v.lower()) for v in bound)
        body = goal_condition(goal[2], names, variables | {v.lower() for v in bound})
        return m.Exists(params, body) if head == "exists" else m.Forall(params, body)
    raise PDDLStreamError(f"goal: malformed {head!r} formula {_show(goal)}")


def _initial_state(
    init: Sequence[Any], names: Names
) -> tuple[set[m.Atom], dict[tuple[str, tuple[str, ...]], float]]:
    atoms: set[m.Atom] = set()
    numeric: dict[tuple[str, tuple[str, ...]], float] = {}
    if not isinstance(init, (list, tuple, set, frozenset)):
        raise PDDLStreamError(f"init is a list of facts, got {type(init).__name__}")
    for i, fact in enumerate(init):
        what = f"init[{i}]"
        if isinstance(fact, (tuple, list)) and fact and fact[0] == "=":
            if len(fact) != 3 or not isinstance(fact[1], (tuple, list)) or not fact[1]:
                raise PDDLStreamError(f"{what}: expected ('=', (function, value, ...), number)")
            head = _fact(fact[1], names, what)
            try:
                numeric[(head.predicate, head.args)] = float(fact[2])
            except (TypeError, ValueError):
                raise PDDLStreamError(f"{what} {_show(fact)}: the value is not a number") from None
            continue
        atoms.add(_fact(fact, names, what))
    return atoms, numeric


def _sampler(name: str, value: Any) -> Sampler:
    if isinstance(value, Sampler):
        return value
    if callable(value):  # PDDLStream: a bare callable is a list generator function
        return from_list_gen_fn(value)
    raise PDDLStreamError(
        f"stream_map[{name!r}] is not a sampler (from_gen_fn, from_fn, from_test, ...) nor a"
        f" function, got {type(value).__name__}"
    )


def _split_stream_map(
    stream_map: Mapping[str, Any], streams: m.StreamFile
) -> tuple[StreamMap, dict[str, Callable[..., Any]]]:
    """The samplers of the streams and the Python functions of the ``:function``s."""
    if not isinstance(stream_map, Mapping):
        raise PDDLStreamError(f"stream_map is a dict, got {type(stream_map).__name__}")
    lowered: dict[str, Any] = {}
    for key, value in stream_map.items():
        if not isinstance(key, str):
            raise PDDLStreamError(f"stream_map keys are stream names, got {key!r}")
        if key.lower() in lowered:
            raise PDDLStreamError(f"stream_map names {key.lower()!r} twice (names ignore case)")
        lowered[key.lower()] = value
    samplers = {
        s.name: _sampler(s.name, lowered[s.name]) for s in streams.streams if s.name in lowered
    }
    functions: dict[str, Callable[..., Any]] = {}
    for f in streams.functions:
        fn = lowered.get(f.head.predicate)
        if fn is None:
            continue  # its values may come from init; ActionCosts names what is missing
        if not callable(fn):
            raise PDDLStreamError(
                f"stream_map[{f.head.predicate!r}] (the :function at {f.loc}) is not a function"
            )
        functions[f.head.predicate] = fn
    return samplers, functions


def to_problem(problem: PDDLProblem, *, unit_costs: bool = False) -> PDDLStreamProblem:
    """The planner's ``PDDLStreamProblem`` of a PDDLStream problem tuple (module docstring)."""
    if not isinstance(problem, tuple) or len(problem) != 6:
        raise PDDLStreamError(
            "expected PDDLProblem(domain_pddl, constant_map, stream_pddl, stream_map, init, goal)"
        )
    domain_pddl, constant_map, stream_pddl, stream_map, init, goal = problem
    domain = parse_domain(*_text(domain_pddl, "domain_pddl"))
    files = [parse_streams(text, file, domain) for text, file in _stream_sources(stream_pddl)]
    streams = merge_streams(files)
    names = Names()
    if not isinstance(constant_map, Mapping):
        raise PDDLStreamError(f"constant_map is a dict, got {type(constant_map).__name__}")
    for const, value in constant_map.items():
        if not isinstance(const, str) or const.lower() not in domain.constants:
            raise PDDLStreamError(
                f"constant_map: {const!r} is not a constant of the domain (its :constants: "
                f"{', '.join(domain.constants) or 'none'})"
            )
        names.constant(const.lower(), value)
    for const in domain.constants:
        if const not in names.values:
            names.constant(const, const)
    atoms, numeric = _initial_state(init, names)
    condition = goal_condition(goal, names)
    samplers, functions = _split_stream_map(stream_map, streams)
    return PDDLStreamProblem(
        domain,
        streams,
        samplers,
        frozenset(atoms),
        condition,
        values=dict(names.values),
        name=domain.name,
        functions=functions,
        numeric=numeric,
        unit_costs=unit_costs,
        known_values=True,  # PDDLStream's semantics: what the user wrote (PDDLStreamProblem)
    )


# ---------------------------------------------------------------------------
# Solving

# PDDLStream's options of solve() that LAZY has no use for: accepted and ignored
IGNORED_OPTIONS = frozenset(
    {
        "algorithm",
        "constraints",
        "stream_info",
        "replan_actions",
        "success_cost",
        "max_iterations",
        "max_memory",
        "initial_complexity",
        "complexity_step",
        "max_complexity",
        "search_sample_ratio",
        "planner",
        "max_planner_time",
        "effort_weight",
        "debug",
        "visualize",
    }
)


def solve(
    problem: PDDLProblem,
    *,
    max_time: float = 60.0,
    unit_costs: bool = False,
    max_skeletons: int | None = None,
    config: LazyConfig | None = None,
    seed: int = 0,
    verbose: bool = False,
    on_event: EventCallback | None = None,
    cancel: threading.Event | None = None,
    **pddlstream_options: Any,
) -> Solution:
    """Solve a PDDLStream problem with LAZY (``config``: A* with h_add by default) within
    ``max_time`` seconds; PDDLStream's other options (``IGNORED_OPTIONS``) are accepted and
    ignored.  See the module docstring for what it returns."""
    from lazytamp.planner.lazy.algorithm import lazy  # the search loads numba: on first solve

    unknown = sorted(set(pddlstream_options) - IGNORED_OPTIONS)
    if unknown:
        raise TypeError(f"solve() got unexpected keyword argument(s): {', '.join(unknown)}")
    if not (isinstance(max_time, (int, float)) and max_time > 0):
        raise PDDLStreamError(f"max_time must be a positive number of seconds, got {max_time!r}")
    pproblem = to_problem(problem, unit_costs=unit_costs)
    cfg = config if config is not None else LazyConfig()
    if max_skeletons is not None:
        cfg = replace(cfg, max_skeletons=max_skeletons)
    limit = float(max_time) if math.isfinite(max_time) else 1e9
    try:
        result = lazy(pproblem, cfg, time_limit=limit, seed=seed, cancel=cancel, on_event=on_event)
    except ValueError as exc:
        raise PDDLStreamError(str(exc)) from None
    solution = solution_of(pproblem, result)
    if verbose:
        print(f"lazytamp: {result.status}: {result.message}")
    return solution


def solution_of(problem: PDDLStreamProblem, result: LazyResult) -> Solution:
    """``result`` in PDDLStream's shapes, names replaced by the user's Python values."""
    bindings = result.bindings or {}

    def value(name: str) -> Any:
        return bindings[name] if name in bindings else problem.value(name)

    def fact(atom: m.Atom) -> tuple[Any, ...]:
        return (atom.predicate, *(value(a) for a in atom.args))

    evaluations = [fact(a) for a in sorted(problem.init, key=str)]
    if result.plan is None:
        return Solution(None, math.inf, evaluations, result)
    plan = [Action(a.name, tuple(a.values.values())) for a in result.plan]
    seen = set(problem.init)
    for atom in result.certified:
        if atom not in seen:
            seen.add(atom)
            evaluations.append(fact(atom))
    cost = result.cost if result.cost is not None else float(len(plan))
    return Solution(plan, cost, evaluations, result)


def print_solution(solution: Solution) -> None:
    """PDDLStream's summary of a solution: each action with its arguments, and the cost."""
    plan, cost, evaluations = solution
    solved = plan is not None
    print(f"Solved: {solved}")
    print(f"Cost: {cost:.3f}")
    print(f"Length: {len(plan) if solved else math.inf}")
    print(f"Evaluations: {len(evaluations)}")
    for i, action in enumerate(plan or [], 1):
        print(f"{i}) {action.name} {' '.join(map(str, action.args))}")
