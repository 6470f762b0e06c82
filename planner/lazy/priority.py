"""Priority functions for the skeleton search routines (lower is better; ``math.inf`` prunes).

Paper, Section "Skeleton Search Routines and their Priority Functions".

LAZY priorities (Section "Incorporating Feedback")
--------------------------------------------------
* ``LazyAStarPriority``: A*, f(n) = g(n) + h(n) with g(n) = Σ c(a_i | s_i) along the
  node's skeleton and c(a|s) = 1 / φ(a|s) (Section "Feedback in A* Priority"); h is
  ``SkeletonSpace.heuristic`` (h_add on the optimistic problem by default).  Before any
  feedback every φ is 1, so the costs are unit costs.  With PDDL action costs the unit cost
  is the action's own: c(a|s) = cost(a)/φ(a|s) for cost(a) >= 1 (``action_cost``, from
  ``lazytamp.planner.lazy.costs.ActionCosts.search_cost``); a cheaper action pays the unit
  rule's penalty on top of its cost, c(a|s) = cost(a) + (1/φ(a|s) - 1), so that feedback still
  steers away from an action whose cost is 0 in search (a cost function of objects not sampled
  yet, PDDLStream's optimistic value), where cost(a)/φ would stay 0 however often it failed.
* ``LevinTSPriority``: LevinTS, f(n) = d0(n) / π̄(n) (Eq. levints) with
  π̄(n) = Π π̄(a_i | s_i, G) (Eq. levin) and
  π̄(a|s, G) = π(a|s, G) φ(a|s) / Σ_a' π(a'|s, G) φ(a'|s) over the node's children
  (Section "Feedback in LevinTS Priority").  Computed in log space:
  log f = log d0 - Σ log π̄.

Note (a property of the paper's rule, not of this code): π̄ is renormalised over a node's
children, so an action that is its parent's only child keeps π̄ = 1 however often it
fails; LevinTS feedback then acts only where the failing action has siblings.  (In the
bottleneck domain, place-into-the-near-bin is the only child of "holding the block", so
uniform LevinTS keeps returning that skeleton; A* feedback does not have this limit.)

A fluent stream's φ is read under the key with the state's facts (``instance_keys``,
``lazytamp.planner.lazy.fluents``), in both.

Both cache per node (g, log π̄, and π̄ per expanded parent) and are told to forget
their caches after feedback (``invalidate``): the search tree itself is kept, only
the priorities change.  ``feedback=False`` keeps Φ out of the priority (c = 1, π̄ = π),
for the ablation.  ``LAZY_PRIORITIES`` is the registry of the two by name ("astar",
"levints"; ``LazyConfig.priority``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from lazytamp.planner.lazy.feasibility import Feasibility, action_stream_keys, phi_of_keys
from lazytamp.planner.policy import Policy, UniformPolicy
from lazytamp.planner.registry import Registry

# ---------------------------------------------------------------------------
# LAZY priorities


def feedback_cost(cost: float, phi: float) -> float:
    """c(a|s) of an action of cost ``cost`` and feasibility ``phi`` (module docstring):
    cost/φ for cost >= 1, else cost + (1/φ - 1); both are ``cost`` when φ = 1."""
    if cost >= 1.0:
        return cost / phi
    return cost + (1.0 / phi - 1.0)


def _path_sum(node: Any, cache: dict[int, float], term: Callable[[Any], float]) -> float:
    """Σ term(m) over the non-root nodes m on the path from the root to ``node``, memoised per
    node id in ``cache``: only the nodes below the deepest cached ancestor are visited."""
    path = []
    n = node
    while n is not None and n.node_id not in cache:
        path.append(n)
        n = n.parent
    total = cache[n.node_id] if n is not None else 0.0
    for m in reversed(path):
        if m.parent is not None:
            total += term(m)
        cache[m.node_id] = total
    return total


def _phi_keys(node: Any, instance_keys: Callable[[Any], Sequence[str]] | None) -> Sequence[str]:
    """The CG keys φ(a|s) reads for the action leading to ``node``: its instances' keys, read
    without building them (``action_stream_keys``), or ``instance_keys``'s (fluent streams' keys
    with the state's facts)."""
    return action_stream_keys(node) if instance_keys is None else instance_keys(node)


class LazyAStarPriority:
    """f(n) = g(n) + h(n), g = Σ cost(a)/φ(a|s) over the skeleton (cost(a) = 1 without action
    costs; Φ left out without feedback)."""

    def __init__(
        self,
        space: Any,
        table: Feasibility,
        *,
        feedback: bool = True,
        heuristic: Callable[[Any], float] | None = None,
        action_cost: Callable[[Any], float] | None = None,
        instance_keys: Callable[[Any], Sequence[str]] | None = None,
    ) -> None:
        self.space = space
        self.table = table
        self.feedback = feedback
        self.heuristic = heuristic if heuristic is not None else space.heuristic
        self.action_cost = action_cost  # None: every action costs 1
        # the CG keys φ(a|s) reads for the action leading to a node (None: its instances' keys;
        # fluent streams: keys with the state's facts, ``lazytamp.planner.lazy.fluents``)
        self.instance_keys = instance_keys
        self._g: dict[int, float] = {}
        # c(a|s) per node, and which nodes' costs read each stream-instance key: after
        # feedback only the costs of actions with an updated key are recomputed (an action
        # of the rearrangement domain has tens of per-object test instances).
        self._cost: dict[int, float] = {}
        self._readers: dict[str, list[int]] = {}
        # a warm start's proven keys (ever succeeded in the prior) break ties in f
        self._proven = table.prior_proven() if feedback else frozenset()
        self._uses_proven: dict[int, float] = {}

    @property
    def breaks_ties(self) -> bool:
        """Whether ``tie_break`` orders anything: only a warm start's prior proved keys."""
        return bool(self._proven)

    def keys(self, node: Any) -> Sequence[str]:
        """The CG keys φ(a|s) of ``node``'s action reads (``_phi_keys``)."""
        return _phi_keys(node, self.instance_keys)

    def _unproven_here(self, node: Any) -> float:
        proven = self._proven
        return float(sum(1 for key in self.keys(node) if key not in proven))

    def tie_break(self, node: Any) -> float:
        """The second key of A*'s order (lower first): the number of stream instances along the
        node's skeleton whose CG keys the warm start's prior never saw succeed.  Among nodes of
        equal f, those that stay on what earlier runs refined go first: the earlier solution's
        skeleton (no unproven instance at any depth) before any departure from it.  f itself,
        and so the paper's rule, is unchanged, and a cold run (no prior) keeps the first-in
        first-out order.  (Counting proven instances instead favours deep nodes of any branch
        with many per-object tests: on a Stacking problem it led the warm run off the earlier
        solution.)"""
        return _path_sum(node, self._uses_proven, self._unproven_here)

    def cost(self, node: Any) -> float:
        """c(a|s) = cost(a)/φ(a|s) of the action leading to ``node``."""
        if node.parent is None:  # the root: no action
            return 0.0
        # an action's own cost reads its bound arguments (``node.action``); unit costs do not
        if not self.feedback:
            return 1.0 if self.action_cost is None else self.action_cost(node.action)
        c = self._cost.get(node.node_id)
        if c is None:
            base = 1.0 if self.action_cost is None else self.action_cost(node.action)
            keys = self.keys(node)
            c = self._cost[node.node_id] = feedback_cost(base, phi_of_keys(keys, self.table))
            readers = self._readers
            for key in keys:
                ids = readers.get(key)
                if ids is None:
                    readers[key] = [node.node_id]
                else:
                    ids.append(node.node_id)
        return c

    def g(self, node: Any) -> float:
        return _path_sum(node, self._g, self.cost)

    def __call__(self, node: Any) -> float:
        h = self.heuristic(node)
        if h == math.inf:
            return math.inf
        return self.g(node) + h

    def invalidate(self, changed: Iterable[str] | None = None) -> None:
        """Forget cached values after Φ changed: the g values, and the action costs that read
        a key in ``changed`` (all costs when ``changed`` is None)."""
        self._g.clear()
        if changed is None:
            self._cost.clear()
            self._readers.clear()
            return
        costs, readers = self._cost, self._readers
        for key in changed:
            for node_id in readers.pop(key, ()):
                costs.pop(node_id, None)


class LevinTSPriority:
    """log f(n) = log d0(n) - log π̄(n), π̄(a|s) ∝ π(a|s) φ(a|s) over the parent's children."""

    def __init__(
        self,
        space: Any,
        table: Feasibility,
        policy: Policy | None = None,
        *,
        feedback: bool = True,
        instance_keys: Callable[[Any], Sequence[str]] | None = None,
    ) -> None:
        self.space = space
        self.table = table
        self.policy = policy if policy is not None else UniformPolicy()
        self.feedback = feedback
        self.instance_keys = instance_keys  # as LazyAStarPriority's
        self._log_pi: dict[int, float] = {}  # node_id -> log π̄(n)
        self._conditional: dict[int, dict[int, float]] = {}  # parent id -> child id -> π̄(a|s)

    def conditional(self, parent: Any) -> dict[int, float]:
        """π̄(a|s, G) for every child of ``parent``, by child node id; sums to 1 (or all 0)."""
        cached = self._conditional.get(parent.node_id)
        if cached is not None:
            return cached
        children = list(self.space.children(parent))
        probs = list(self.policy.probabilities(parent, children))
        if len(probs) != len(children):
            raise ValueError(f"policy gave {len(probs)} probabilities for {len(children)} children")
        if self.feedback:
            weights = [p * self.phi(c) for p, c in zip(probs, children, strict=True)]
        else:
            weights = probs
        z = math.fsum(weights)
        if z > 0.0:
            out = {c.node_id: w / z for c, w in zip(children, weights, strict=True)}
        else:
            out = {c.node_id: 0.0 for c in children}
        self._conditional[parent.node_id] = out
        return out

    def phi(self, child: Any) -> float:
        """φ(a|s) of the action leading to ``child``, from its stream-instance keys (the
        fluent streams' keys with the state's facts, ``instance_keys``)."""
        return phi_of_keys(_phi_keys(child, self.instance_keys), self.table)

    def log_pi(self, node: Any) -> float:
        """log π̄(n) = Σ log π̄(a_i | s_i, G) (Eq. levin in log space); -inf when some factor is 0."""
        return _path_sum(node, self._log_pi, self._log_conditional)

    def _log_conditional(self, node: Any) -> float:
        """log π̄(a|s, G) of the action leading to ``node`` (-inf for probability 0)."""
        p = self.conditional(node.parent).get(node.node_id, 0.0)
        return math.log(p) if p > 0.0 else -math.inf

    def __call__(self, node: Any) -> float:
        d0 = node.depth
        if d0 == 0:
            return -math.inf  # log 0: the root comes first
        lp = self.log_pi(node)
        if lp == -math.inf:
            return math.inf
        return math.log(d0) - lp

    def invalidate(self, changed: Iterable[str] | None = None) -> None:
        """Forget π̄ and the per-node products (called after Φ changed; π̄ renormalises over
        siblings, so every cached value is dropped whatever ``changed`` names)."""
        self._log_pi.clear()
        self._conditional.clear()


class LazyPriority(Protocol):
    """A LAZY priority: f on nodes, told to forget its cached values after Φ changed."""

    def __call__(self, node: Any) -> float: ...

    def invalidate(self, changed: Iterable[str] | None = None) -> None: ...


@dataclass(frozen=True)
class PriorityOptions:
    """The options a LAZY priority may read: feedback on or off, LevinTS's policy π (None:
    uniform), A*'s h (None: the space's)."""

    feedback: bool = True
    policy: Policy | None = None
    heuristic: Callable[[Any], float] | None = None
    action_cost: Callable[[Any], float] | None = None  # A*'s cost(a); None: unit costs
    # the φ keys of the action leading to a node (None: its stream instances' keys)
    instance_keys: Callable[[Any], Sequence[str]] | None = None


LazyPriorityFactory = Callable[[Any, Feasibility, PriorityOptions], LazyPriority]
"""Builds a LAZY priority over a space (the search tree) reading Φ from a table."""

LAZY_PRIORITIES: Registry[LazyPriorityFactory] = Registry("LAZY priority")


@LAZY_PRIORITIES.register("astar")
def astar_lazy_priority(space: Any, table: Feasibility, options: PriorityOptions) -> LazyPriority:
    """A* with the feedback costs c = 1/φ (the policy is not used)."""
    return LazyAStarPriority(
        space,
        table,
        feedback=options.feedback,
        heuristic=options.heuristic,
        action_cost=options.action_cost,
        instance_keys=options.instance_keys,
    )


@LAZY_PRIORITIES.register("levints")
def levints_lazy_priority(space: Any, table: Feasibility, options: PriorityOptions) -> LazyPriority:
    """LevinTS with π̄ ∝ π φ (the heuristic is not used)."""
    return LevinTSPriority(
        space,
        table,
        options.policy,
        feedback=options.feedback,
        instance_keys=options.instance_keys,
    )


def make_lazy_priority(
    name: str,
    space: Any,
    table: Feasibility,
    *,
    feedback: bool = True,
    policy: Policy | None = None,
    heuristic: Callable[[Any], float] | None = None,
    action_cost: Callable[[Any], float] | None = None,
    instance_keys: Callable[[Any], Sequence[str]] | None = None,
) -> LazyPriority:
    """The LAZY priority registered under ``name`` in ``LAZY_PRIORITIES`` ("astar" or
    "levints"); ``heuristic`` is A*'s h (default: the space's).  ValueError listing the
    registered names for an unknown one; ``action_cost`` is A*'s cost(a) (default: 1)."""
    options = PriorityOptions(
        feedback=feedback,
        policy=policy,
        heuristic=heuristic,
        action_cost=action_cost,
        instance_keys=instance_keys,
    )
    return LAZY_PRIORITIES.get(name)(space, table, options)
