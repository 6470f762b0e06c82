"""The successor function T(s, a) and fast applicable-operator lookup.

Paper, Section "Background: PDDL and PDDLStream" (logical state transitions).
``SuccessorGenerator`` is a decision tree over precondition facts, as in Fast
Downward's successor generator, so that the applicable operators of a state are
found without scanning every operator: each operator's positive precondition is
sorted by a global fact order (facts shared by many operators first) and inserted
into a trie; a state walks only the branches whose fact it contains.  Negative
preconditions are checked on the (few) operators that reach a leaf.

``apply`` implements PDDL's semantics: the conditions of conditional effects are
evaluated in the pre-state, then deletes are applied before adds (a fact both
added and deleted ends up true), then derived facts are recomputed.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from lazytamp.planner.classical.axioms import AxiomEvaluator
from lazytamp.planner.classical.grounding import GroundOperator, GroundTask
from lazytamp.planner.classical.state import State, mask, state_from_facts
from lazytamp.planner.deadline import Poll, StopCheck


class CompiledOperator:
    """A ground operator with its precondition and effects as bitmasks."""

    __slots__ = ("op", "index", "pre", "neg", "add", "keep", "conds", "cost", "name")

    def __init__(self, op: GroundOperator, index: int) -> None:
        self.op = op
        self.index = index
        self.name = op.name
        self.pre = mask(op.pre)
        self.neg = mask(op.pre_neg)
        self.add = mask(op.add)
        self.keep = ~mask(op.delete)
        self.conds = tuple(
            (mask(c.cond), mask(c.cond_neg), mask(c.add), mask(c.delete)) for c in op.cond_effects
        )
        self.cost = op.cost


# While built, a trie node is (operators whose precondition ends here, {fact: child});
# frozen, it is (operators without, operators with negative preconditions, ((bit, child), ...)).
_BuildNode = tuple[list[CompiledOperator], dict[int, "_BuildNode"]]
_Node = tuple[
    tuple[CompiledOperator, ...], tuple[CompiledOperator, ...], tuple[tuple[int, "_Node"], ...]
]


class SuccessorGenerator:
    """Decision tree over precondition facts giving the operators applicable in a state."""

    def __init__(
        self, operators: list[CompiledOperator], should_stop: StopCheck | None = None
    ) -> None:
        """``should_stop`` (a deadline) is polled per few thousand operators (``Interrupted``)."""
        poll = self._poll = Poll(should_stop, 4096)
        freq: Counter[int] = Counter(f for o in operators for f in o.op.pre)
        poll.now()
        order = {f: (-n, f) for f, n in freq.items()}
        root: _BuildNode = ([], {})
        for o in operators:
            poll()
            node = root
            for f in sorted(o.op.pre, key=order.__getitem__):
                children = node[1]
                child = children.get(f)
                if child is None:
                    child = children[f] = ([], {})
                node = child
            node[0].append(o)
        self.root = self._freeze(root)

    def _freeze(self, node: _BuildNode) -> _Node:
        self._poll()
        ops, children = node
        no_neg = tuple(o for o in ops if not o.neg)
        with_neg = tuple(o for o in ops if o.neg)
        kids = tuple((1 << f, self._freeze(child)) for f, child in children.items())
        return (no_neg, with_neg, kids)

    def applicable(self, state: State) -> list[CompiledOperator]:
        """Operators whose positive and negative preconditions hold in ``state``."""
        result: list[CompiledOperator] = []
        stack = [self.root]
        pop, push, extend = stack.pop, stack.append, result.extend
        while stack:
            no_neg, with_neg, kids = pop()
            if no_neg:
                extend(no_neg)
            for o in with_neg:
                if not state & o.neg:
                    result.append(o)
            for bit, child in kids:
                if state & bit:
                    push(child)
        return result


def make_apply(task: GroundTask) -> Callable[[State, CompiledOperator], State]:
    """T(s, a) for ``task``: conditional effects from the pre-state, deletes before adds;
    then the derived predicates of the successor when the task has axioms."""

    def apply(state: State, o: CompiledOperator) -> State:
        if o.conds:
            add, keep = o.add, o.keep
            for cpre, cneg, cadd, cdel in o.conds:
                if state & cpre == cpre and not state & cneg:
                    add |= cadd
                    keep &= ~cdel
            return (state & keep) | add
        return (state & o.keep) | o.add

    if not task.axioms:
        return apply
    evaluate = AxiomEvaluator(task.axioms, sorted(task.derived), task.num_facts)

    def apply_derived(state: State, o: CompiledOperator) -> State:
        return evaluate(apply(state, o))

    return apply_derived


class Successors:
    """T for a grounded task: initial state, applicable operators, successor states."""

    def __init__(self, task: GroundTask, should_stop: StopCheck | None = None) -> None:
        """Building it polls ``should_stop`` (``lazytamp.planner.deadline.Interrupted``)."""
        self.task = task
        poll = Poll(should_stop, 4096)
        self.operators: list[CompiledOperator] = []
        for i, op in enumerate(task.operators):
            poll()
            self.operators.append(CompiledOperator(op, i))
        self.generator = SuccessorGenerator(self.operators, should_stop)
        self.apply = make_apply(task)
        self.evaluate = (
            AxiomEvaluator(task.axioms, sorted(task.derived), task.num_facts)
            if task.axioms
            else None
        )
        init = state_from_facts(task.init)
        self.initial_state: State = self.evaluate(init) if self.evaluate else init
        self.goal_mask = mask(task.goal)
        self.goal_neg_mask = mask(task.goal_neg)

    def is_goal(self, state: State) -> bool:
        g = self.goal_mask
        return state & g == g and not state & self.goal_neg_mask

    def successors(self, state: State) -> list[tuple[CompiledOperator, State]]:
        apply = self.apply
        return [(o, apply(state, o)) for o in self.generator.applicable(state)]
