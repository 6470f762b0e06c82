"""Derived predicates: evaluation of the ground axioms in a state (stratified fixpoint).

Paper, Section "Background: PDDL and PDDLStream" (derived predicates of the PDDL
domain).  Grounding (``lazytamp.planner.classical.grounding``) stratifies the derived
predicates so that a rule only negates facts of strictly lower strata (it raises ``PDDLError``
when that is impossible).  Here, stratum after stratum, the rules whose negative
body is false are propagated to a least fixpoint with per-rule counters of
unsatisfied positive conditions (as in Fast Downward's axiom evaluator).  Derived
facts are false unless derived (negation as failure).
"""

from __future__ import annotations

from collections.abc import Sequence

from lazytamp.planner.classical.grounding import GroundAxiom
from lazytamp.planner.classical.state import State, mask


class AxiomEvaluator:
    """Adds the derived facts implied by a state's basic facts."""

    def __init__(self, axioms: Sequence[GroundAxiom], derived: Sequence[int], num_facts: int):
        self.derived_mask = mask(derived)
        self.basic_mask = ((1 << num_facts) - 1) & ~self.derived_mask
        strata: dict[int, list[GroundAxiom]] = {}
        for ax in axioms:
            strata.setdefault(ax.stratum, []).append(ax)
        self.layers = []
        for k in sorted(strata):
            rules = strata[k]
            heads = {ax.head for ax in rules}
            # per rule: (head bit, mask of facts fixed before this stratum, negative mask,
            # facts of this stratum still to become true)
            compiled = []
            waiting: dict[int, list[int]] = {}
            for r, ax in enumerate(rules):
                same = tuple(dict.fromkeys(f for f in ax.pos if f in heads))
                fixed = mask(f for f in ax.pos if f not in heads)
                compiled.append((ax.head, fixed, mask(ax.neg), len(same)))
                for f in same:
                    waiting.setdefault(f, []).append(r)
            self.layers.append((compiled, waiting))

    def __call__(self, state: State) -> State:
        """``state`` with its derived facts recomputed from its basic facts."""
        s = state & self.basic_mask
        for compiled, waiting in self.layers:
            counters = [0] * len(compiled)
            queue: list[int] = []
            for r, (head, fixed, neg, nsame) in enumerate(compiled):
                if s & fixed == fixed and not s & neg:
                    if nsame == 0:
                        if not (s >> head) & 1:
                            s |= 1 << head
                            queue.append(head)
                    else:
                        counters[r] = nsame
                else:
                    counters[r] = -1  # never fires in this state
            while queue:
                f = queue.pop()
                for r in waiting.get(f, ()):
                    c = counters[r]
                    if c > 0:
                        c -= 1
                        counters[r] = c
                        if c == 0:
                            head = compiled[r][0]
                            if not (s >> head) & 1:
                                s |= 1 << head
                                queue.append(head)
        return s
