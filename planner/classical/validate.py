"""An independent plan checker on the LIFTED model: is an IPC plan valid for a problem?

Applies an IPC plan ``["(action arg ...)", ...]`` step by step from the problem's
initial state: substitutes the action schema's parameters, evaluates the
precondition formula directly (quantifiers over the typed objects, equality,
imply, ...), applies the effects (conditional ones evaluated in the pre-state,
deletes before adds) and recomputes derived predicates by a naive stratified
fixpoint.  It shares no code with the grounder, the successor function or the search
(``grounding``, ``successors``, ``lazytamp.planner.search``): only the model's data types, so
it checks the classical planner independently (the tests and ``bench/classical.py`` use it).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from lazytamp.planner.pddl.model import (
    And,
    Atom,
    Axiom,
    Condition,
    Domain,
    Exists,
    Forall,
    FunctionTerm,
    Imply,
    Not,
    NumericConstant,
    Or,
    Problem,
)

Fact = tuple[str, tuple[str, ...]]


@dataclass
class CheckResult:
    valid: bool
    message: str
    cost: float = 0.0
    final_state: frozenset[Fact] = frozenset()


def _objects(domain: Domain, problem: Problem) -> dict[str, str]:
    objs = dict(domain.constants)
    objs.update(problem.objects)
    return objs


def _is_a(domain: Domain, typ: str, target: str) -> bool:
    targets = target[len("(either ") : -1].split() if target.startswith("(either ") else [target]
    t: str | None = typ
    while t is not None:
        if t in targets or "object" in targets:
            return True
        t = domain.types.get(t)
    return False


class _World:
    def __init__(self, domain: Domain, problem: Problem) -> None:
        self.domain = domain
        self.problem = problem
        self.objects = _objects(domain, problem)

    def of_type(self, typ: str) -> list[str]:
        return [o for o, t in self.objects.items() if _is_a(self.domain, t, typ)]

    def holds(self, c: Condition, state: frozenset[Fact] | set[Fact], b: dict[str, str]) -> bool:
        if isinstance(c, Atom):
            args = tuple(b.get(a, a) for a in c.args)
            if c.predicate == "=":
                return args[0] == args[1]
            return (c.predicate, args) in state
        if isinstance(c, Not):
            return not self.holds(c.part, state, b)
        if isinstance(c, And):
            return all(self.holds(p, state, b) for p in c.parts)
        if isinstance(c, Or):
            return any(self.holds(p, state, b) for p in c.parts)
        if isinstance(c, Imply):
            return not self.holds(c.antecedent, state, b) or self.holds(c.consequent, state, b)
        if isinstance(c, Exists | Forall):
            combos = itertools.product(*(self.of_type(p.type) for p in c.parameters))
            test = any if isinstance(c, Exists) else all
            return test(
                self.holds(
                    c.body,
                    state,
                    {**b, **{p.name: o for p, o in zip(c.parameters, combo, strict=True)}},
                )
                for combo in combos
            )
        raise TypeError(c)

    def strata(self) -> list[list[Axiom]]:
        derived = {ax.predicate for ax in self.domain.axioms}
        level = {p: 0 for p in derived}

        def deps(c: Condition, neg: bool, out: list[tuple[str, bool]]) -> None:
            if isinstance(c, Atom):
                if c.predicate in derived:
                    out.append((c.predicate, neg))
            elif isinstance(c, Not):
                deps(c.part, not neg, out)
            elif isinstance(c, And | Or):
                for p in c.parts:
                    deps(p, neg, out)
            elif isinstance(c, Imply):
                deps(c.antecedent, not neg, out)
                deps(c.consequent, neg, out)
            elif isinstance(c, Exists | Forall):
                deps(c.body, neg, out)

        for _ in range(len(derived) + 1):
            for ax in self.domain.axioms:
                found: list[tuple[str, bool]] = []
                deps(ax.condition, False, found)
                for q, neg in found:
                    level[ax.predicate] = max(level[ax.predicate], level[q] + (1 if neg else 0))
        groups: dict[int, list[Axiom]] = {}
        for ax in self.domain.axioms:
            groups.setdefault(level[ax.predicate], []).append(ax)
        return [groups[k] for k in sorted(groups)]

    def close(self, basic: set[Fact]) -> frozenset[Fact]:
        """Basic facts plus every derived fact (naive fixpoint, stratum by stratum)."""
        state = set(basic)
        for axioms in self.strata():
            changed = True
            while changed:
                changed = False
                for ax in axioms:
                    for combo in itertools.product(*(self.of_type(p.type) for p in ax.parameters)):
                        fact = (ax.predicate, combo)
                        if fact in state:
                            continue
                        b = {p.name: o for p, o in zip(ax.parameters, combo, strict=True)}
                        if self.holds(ax.condition, state, b):
                            state.add(fact)
                            changed = True
        return frozenset(state)


def check_plan(domain: Domain, problem: Problem, plan: list[str]) -> CheckResult:
    """Whether ``plan`` is executable from the initial state and reaches the goal."""
    world = _World(domain, problem)
    derived = {ax.predicate for ax in domain.axioms}
    basic = {(a.predicate, a.args) for a in problem.init}
    state = world.close(basic)
    total = 0.0
    for step, text in enumerate(plan):
        parts = text.strip().strip("()").split()
        if not parts:
            return CheckResult(False, f"step {step}: empty action")
        name, args = parts[0].lower(), tuple(a.lower() for a in parts[1:])
        try:
            schema = domain.action(name)
        except KeyError:
            return CheckResult(False, f"step {step}: unknown action {name}")
        if len(args) != len(schema.parameters):
            return CheckResult(False, f"step {step}: {text}: wrong number of arguments")
        for p, a in zip(schema.parameters, args, strict=True):
            if a not in world.objects or not _is_a(domain, world.objects[a], p.type):
                return CheckResult(False, f"step {step}: {text}: {a} is not of type {p.type}")
        b = {p.name: a for p, a in zip(schema.parameters, args, strict=True)}
        if not world.holds(schema.precondition, state, b):
            return CheckResult(False, f"step {step}: {text}: precondition does not hold")
        adds: set[Fact] = set()
        dels: set[Fact] = set()
        for eff in schema.effects:
            for combo in itertools.product(*(world.of_type(p.type) for p in eff.parameters)):
                eb = {**b, **{p.name: o for p, o in zip(eff.parameters, combo, strict=True)}}
                if world.holds(eff.condition, state, eb):
                    fact = (eff.atom.predicate, tuple(eb.get(a, a) for a in eff.atom.args))
                    (dels if eff.negated else adds).add(fact)
        new_basic = {f for f in state if f[0] not in derived}
        state = world.close((new_basic - dels) | adds)
        if problem.metric is not None:
            c = schema.cost
            if isinstance(c, NumericConstant):
                total += c.value
            elif isinstance(c, FunctionTerm):
                total += problem.init_numeric[(c.name, tuple(b.get(a, a) for a in c.args))]
        else:
            total += 1
    if not world.holds(problem.goal, state, {}):
        return CheckResult(False, "goal not reached", total, state)
    return CheckResult(True, "valid", total, state)
