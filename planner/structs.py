"""The planner's shared data types: its input, its configuration and its output.

* ``PDDLStreamProblem``: a PDDLStream problem instance (paper, Section "Background: PDDL and
  PDDLStream"): the domain (P, A, Ψ) and stream declarations, the stream map from stream names
  to samplers, the initial facts I over named initial objects, and the goal G.  ``values`` maps
  each initial object name to its Python value (a pose, a configuration, ...); purely symbolic
  objects map to themselves.  ``functions`` are the Python functions of the stream file's
  ``:function`` declarations (by name: the cost functions of ``(increase (total-cost) (f
  ...))``), ``numeric`` the initial values ``(= (f o ...) v)``; ``unit_costs`` makes every action
  cost 1 whatever its cost effect (``lazytamp.planner.lazy.costs``).  ``known_values`` (on for
  PDDLStream-format problems, off by default) lets a parameter that only stream-certified
  preconditions constrain bind to an existing object, as PDDLStream's semantics do (Section "Lazy
  Stream Instantiation in Skeleton Search"; the field's comment says what it changes and why).
* ``LazyConfig``: a configuration of LAZY (Algorithm 1): the skeleton search routine (best-first
  or Beam_W, appendix; or "policy_only", the experiments' ablation that refines the one skeleton
  of a greedy policy rollout for the whole run), the priority (A* or LevinTS, Section "Skeleton Search Routines and their
  Priority Functions"), the heuristic, feedback on or off, N_max (Algorithm "Skeleton
  Refinement").
* ``LazyResult``, ``LazyStats``, ``BoundAction``: a run's outcome and its solution, each action
  of the skeleton with its parameters bound to concrete values.

This module imports nothing heavier than the PDDL model, so the server and the domains can use
these types without loading the search (and numba).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from lazytamp.planner.pddl.model import Atom, Condition, Domain, StreamFile
from lazytamp.planner.samplers import StreamMap

if TYPE_CHECKING:
    from lazytamp.planner.policy.graph import StateEncoder
    from lazytamp.planner.values import ValueCodec


@dataclass
class PDDLStreamProblem:
    domain: Domain
    streams: StreamFile
    stream_map: StreamMap
    init: frozenset[Atom]
    goal: Condition
    values: dict[str, Any] = field(default_factory=dict)
    name: str = "problem"
    # the learned policy's state encoder (the domain's graph encoding; None: the domain has none)
    encoder: StateEncoder | None = None
    functions: dict[str, Callable[..., Any]] = field(default_factory=dict)
    numeric: dict[tuple[str, tuple[str, ...]], float] = field(default_factory=dict)
    unit_costs: bool = False
    # Known-value binding: PDDLStream's semantics of the stream-certified preconditions, on for
    # what a user writes in PDDLStream's format (``lazytamp.planner.pddlstream.to_problem``).
    # On, an action parameter that only certified preconditions constrain may be any existing
    # object (initial, or an earlier output of the skeleton) the node's facts or a stream plan
    # certify them for, not only a fresh stream output, and a stream input absent from the goal
    # atom may be an existing object of the instance's domain facts or another instance's
    # output (``lazytamp.planner.lazy.streams._KnownSearch``): "move to the start conf",
    # "move to the IK conf, then pick", "place at a given pose".  Off (the project's domains,
    # whose streams are written for goal-directed binding), such a parameter is always a fresh
    # output and an input is a goal argument or bound by facts at hand: fewer children, and
    # stream plans memoised across nodes (known-value plans that matched facts are not).
    known_values: bool = False
    # how the domain's values are written as JSON (Φ's samples, lazytamp.planner.lazy.replay);
    # None: the codec without domain hooks (numbers, strings, tuples, arrays)
    codec: ValueCodec | None = None
    # streams whose instances a refinement pass evaluates only after their action's other
    # instances succeeded (PDDLStream's deferred evaluation, for expensive streams that rarely
    # fail such as motion planners; ``lazytamp.planner.lazy.refine.refinement_steps``)
    deferred: frozenset[str] = frozenset()

    def value(self, name: str) -> Any:
        return self.values.get(name, name)


# "sampler_error": more sampler errors (a sampler raised, or returned no tuple of the stream's
# arity) than LazyConfig.max_sampler_errors tolerates; the message names the stream and the error
LazyStatus = Literal[
    "solved", "no_skeleton", "deadline", "cancelled", "max_skeletons", "sampler_error"
]


@dataclass(frozen=True)
class LazyConfig:
    # "policy_only": the ablation "policy-only" (Section "Results and Discussion"): one greedy rollout of
    # LevinTS's π̄ (Beam_1) gives the skeleton, refined again and again for the rest of the run
    search: Literal["bfs", "beam", "policy_only"] = "bfs"
    beam_width: int = 1
    priority: Literal["astar", "levints"] = "astar"
    heuristic: Literal["hadd", "hmax", "hff", "goalcount", "zero"] = "hadd"
    feedback: bool = True
    n_max: int = 10  # refinement passes per skeleton (Algorithm "Skeleton Refinement")
    max_skeletons: int | None = None
    policy: str | None = None  # LevinTS policy: None = uniform
    model: str | None = None  # a learned policy's checkpoint: a name ("default") or a file path
    # LevinTS: ε of the policy's mix with the uniform policy, (1 - ε) π + ε / |children|
    # (lazytamp.planner.policy.MixedPolicy); 0: the policy as it is
    policy_mix: float = 0.0
    # A*: where the feedback costs c = 1/φ go: "unit" = in g only, h on unit costs (the paper's
    # rule); "feedback" = in g and in h's relaxed operators (lazytamp.planner.lazy.optimistic.
    # FeedbackCostHeuristic; with h_add / h_max / h_ff on the optimistic problem, else as unit)
    heuristic_costs: Literal["unit", "feedback"] = "feedback"
    # sampler errors (a sampler raised, or returned a bare value / a tuple of the wrong arity)
    # tolerated, each a failed evaluation, before the run stops with "sampler_error" naming the
    # first; 0: stop at the first; None: never stop for them (the message still names the first)
    max_sampler_errors: int | None = 0
    # a warm start's refinement first replays, per stream instance, the outputs its CG key had in
    # the plans its prior Φ kept, then samples (lazytamp.planner.lazy.replay); a cold run has none
    replay: bool = True
    # refinement keeps its partial groundings of skeleton prefixes from one refinement to the
    # next (lazytamp.planner.lazy.refine.PartialGroundings); False: each refinement's only
    keep_groundings: bool = True
    # Beam_W: a pass that ends without a goal after dropping open nodes is followed by passes of
    # Beam_2W, Beam_4W, ... (lazytamp.planner.search.beam.widening_beam_search); False: the run
    # ends "no_skeleton" when the Beam_W pass does (the paper's)
    beam_widening: bool = True


@dataclass(frozen=True)
class BoundAction:
    """One step of a solution: the action name, its arguments as in the skeleton, and concrete values."""

    name: str
    args: tuple[str, ...]  # object names (initial objects by name, sampled ones as "#o<k>")
    values: dict[str, Any]  # parameter name ("?g") -> concrete Python value


@dataclass
class LazyStats:
    expansions: int = 0
    generated: int = 0
    skeletons: int = 0
    stream_evaluations: int = 0
    search_seconds: float = 0.0
    refine_seconds: float = 0.0
    total_seconds: float = 0.0
    # Φ's samples (lazytamp.planner.lazy.replay): evaluations answered by a prior's sample
    # (counted in stream_evaluations), successful outputs kept for later runs, and those not
    # kept (no codec for a value, or too long)
    samples_replayed: int = 0
    samples_kept: int = 0
    samples_refused: int = 0


@dataclass
class LazyResult:
    status: LazyStatus
    plan: list[BoundAction] | None
    stats: LazyStats = field(default_factory=LazyStats)
    message: str = ""
    # a solution's cost: the sum of its actions' costs on the bound values (its length when
    # the domain has no action costs)
    cost: float | None = None
    # a solution's optimistic objects ("#o<k>") -> their sampled values
    bindings: dict[str, Any] | None = None
    # the facts a solution's stream instances certify, over object names ("#o<k>" for sampled)
    certified: tuple[Atom, ...] = ()

    @property
    def solved(self) -> bool:
        return self.status == "solved"
