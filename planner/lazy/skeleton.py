"""The LAZY skeleton search space: successor function T with lazy stream instantiation.

Paper, Section "Lazy Bi-Level Search" (Algorithm 1 searches one tree of action
skeletons) and Section "Lazy Stream Instantiation in Skeleton Search": a node is an
action skeleton from the initial state; expanding it grounds every action schema on
the objects bound by the node's facts, gives fresh *optimistic* objects to the
parameters that only stream-certified preconditions constrain, and asks the stream
planner (``lazytamp.planner.lazy.streams``) which stream instances would certify those
preconditions.  An action with no stream plan is not a child.  Each node keeps the
computation graph (CG) of its skeleton; ``GroundAction.streams`` is ``a.streams``.

Expansion of a node, per action schema (everything precompiled per schema):

1. join the positive fluent / static-initial / derived precondition atoms against
   the node's fact base (state, ``problem.init``, facts certified in the CG, derived
   facts): this binds every parameter they mention;
2. check the other conditions whose variables are bound (equality, negation,
   disjunction, quantifiers, derived predicates);
3. collect the stream-certified atoms as goals, including the consequents of
   universal preconditions ``(forall (?o ?p) (imply (and (AtPose ?o ?p) ...) (CFree ?q ?o ?p)))``
   expanded over the matching facts of the state (one test per other object);
4. stream-plan them (with ``PDDLStreamProblem.known_values`` a stream-only parameter may also
   be an existing object, the plan's ``bound``: it keeps that object's CG key); name the plan's
   outputs ``#o<k>`` (a per-space counter, so names are deterministic), check the conditions that mention the fresh objects, and apply
   the effects (conditional effects evaluated in the parent's facts).

Limits: parameter types are not checked (a PDDLStreamProblem carries no object types;
parameters are bound by the atoms they occur in, as PDDLStream domains are written);
stream-certified predicates may appear only as positive preconditions, as consequents
of the universal pattern above or as positive atoms of its antecedent's conjunction (matched
against the node's facts, as PDDLStream's ``(and (Pose ?b2 ?p2) (AtPose ?b2 ?p2))``), and
negated, as PDDLStream's negated tests (``lazytamp.planner.lazy.negated``): a ``(not (P ...))``
precondition conjunct plans the negated test ``~<test>``; a derived precondition whose body
negates a certified atom is inlined (its conjuncts planned as the action's; one variant of the
action per axiom where several define it), and its negation ``(not (D ...))`` becomes the
universal pattern over the body's other conjuncts (a disjunction of tests where the body
negates several); a goal that negates a certified atom, directly or so, is the precondition of
a last action ``GOAL_ACTION`` (the search's goal is then the fact it adds); anything else is a
``PDDLError`` naming the action (or the goal); a fluent test's certified facts are not kept in
the fact base (each action plans its own instance, evaluated in its state);
action costs are ignored here (LAZY's A* uses c = 1/φ).

Deadline: ``should_stop`` (given to the constructor or set as the attribute by LAZY) is polled
while the optimistic relaxed task is built and once per action binding of an expansion; when it
returns True, ``lazytamp.planner.deadline.Interrupted`` is raised and the node stays unexpanded (its
partial children are dropped; names already handed out are not reused, so a space interrupted
once should not be searched again for reproducible results).

Children are memoised: the tree persists across the iterations of Algorithm 1 and a
node is expanded at most once (``expansions`` counts real expansions).  The state
key replaces optimistic objects by their CG keys, so two skeletons that reach the
same facts over structurally identical objects share a closed-list entry.

Speed (expansion is LAZY's hot path; behaviour is pinned by
tests/planner/lazy/test_skeleton_golden.py): joins, universal-precondition antecedents and
bound checks are compiled to straight-line code over per-node fact indexes
(``lazytamp.planner.lazy.lifted.compile_join`` and friends; all generated code goes through
``lazytamp.planner.codegen``, CG keys inlined from ``lazytamp.planner.lazy.cg``); stream plans
are memoised up to a renaming of objects (``StreamPlanner.plan_slots``, trace-verified), so
the conf that changes at every step costs nothing; per (plan, action) a ``_Recipe`` turns
the slot plan into CG keys, names, ``a.streams`` and certified facts (generated code once it
is used often); state keys and relaxed fact ids are memoised per fact.  A generated child
is kept small and cheap: it holds its recipe, the plan's slot objects and their CG keys and
its first fresh name (``_ActionSpec``), not its ``a.streams``, certified facts or instance keys,
which are rebuilt from those when read (``SkeletonNode.action``, ``stream_keys``,
``new_certified``; the priorities read the keys only); the sibling test computes the
per-object test keys only when the rest of a signature matches (``_Sibling``); a node's
certified facts are rebuilt from its path when its fact base is built.  With h_add most of
the remaining time is the relaxed-planning kernel (bench/skeleton_expansion.py).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from itertools import count, product

from lazytamp.planner.codegen import define, define_all, fact_src, function_src, list_src, tuple_src
from lazytamp.planner.deadline import Interrupted, Poll
from lazytamp.planner.lazy.cg import (
    KEY_SCOPE,
    NEGATED_PREFIX,
    ComputationGraph,
    StreamInstance,
    instance_key,
    instance_key_src,
    is_optimistic,
    negated_stream,
    output_key,
    output_key_src,
)
from lazytamp.planner.lazy.lifted import (
    CheckFn,
    CNode,
    DerivedEvaluator,
    ForallGoalsFn,
    IndexCache,
    JoinFn,
    compile_check,
    compile_condition,
    compile_forall_goals,
    compile_join,
    holds,
    node_vars,
    solve,
    substitute,
)
from lazytamp.planner.lazy.negated import (
    NegatedDerived,
    flatten_conjuncts,
    negated_derived,
    negated_schema,
    negated_test,
    negates_certified,
)
from lazytamp.planner.lazy.optimistic import OptimisticHeuristic
from lazytamp.planner.lazy.streams import GoalAtom, SlotPlan, StreamPlanner
from lazytamp.planner.pddl.model import (
    ActionSchema,
    And,
    Atom,
    Condition,
    EffectLiteral,
    Exists,
    Forall,
    Imply,
    Not,
    Or,
    Parameter,
    PDDLError,
    StreamSchema,
)
from lazytamp.planner.structs import PDDLStreamProblem

# the last action of a skeleton whose goal negates a certified atom (``SkeletonSpace.goal_action``;
# not a PDDL name, so no domain's action has it) and the fact it adds, the search's goal then
GOAL_ACTION = "#goal"
REACHED = "#reached"

Fact = tuple[str, tuple[str, ...]]  # (predicate, args)
Binding = dict[str, str]  # action parameter -> object
KB = dict[str, dict[tuple[str, ...], None]]  # fact base: predicate -> {args: None}, ordered
_GoalsFn = Callable[[Binding], list[GoalAtom]]
_EffectsFn = Callable[[Binding], tuple[list[Fact], list[Fact]]]
# a recipe's ``head``, ``ikeys`` and ``build`` (``_Recipe``)
_HeadFn = Callable[[list[str], Binding, dict[str, str]], tuple[tuple[object, ...], tuple[str, ...]]]
_IKeysFn = Callable[[list[str]], tuple[str, ...]]
_BuildFn = Callable[
    [list[str], tuple[str, ...]], tuple[tuple[StreamInstance, ...], tuple[Fact, ...]]
]


@dataclass(frozen=True)
class GroundAction:
    """An action of a skeleton: every parameter bound to an initial or an optimistic object."""

    name: str
    args: tuple[str, ...]
    parameters: tuple[str, ...]
    streams: tuple[StreamInstance, ...]  # a.streams: the instances this action introduced, CG order

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"

    def binding(self) -> dict[str, str]:
        return dict(zip(self.parameters, self.args, strict=True))


@dataclass(frozen=True, slots=True)
class _ActionSpec:
    """What ``SkeletonNode.action`` is built from: the ground action's name, arguments and
    parameters, the child's recipe, the plan's slot objects and their CG keys (both shared by
    the siblings of one binding), the number of the first fresh name (``#o<first>``, then one
    per output in CG order) and the space's key interning (one string per CG key).

    The CG keys of the instances are recomputed from the slot keys when read: most are per-object
    test keys that nest the keys of the whole path, a few hundred characters each, mostly
    distinct, and keeping them made up most of a generated child's memory."""

    name: str
    args: tuple[str, ...]
    parameters: tuple[str, ...]
    recipe: _Recipe
    objs: list[str]
    okeys: list[str]
    first: int
    intern: Callable[[str, str], str]

    @property
    def nvec(self) -> list[str]:
        """The slot objects followed by the fresh names (``_Recipe``'s vector)."""
        n = self.recipe.n_out
        if not n:
            return self.objs
        return self.objs + [f"#o{k}" for k in range(self.first, self.first + n)]

    def inst_keys(self) -> tuple[str, ...]:
        """The CG keys of the instances (CG order)."""
        return self.recipe.ikeys(self.okeys)


class SkeletonNode:
    """A node of the skeleton search tree (an action skeleton from the initial state)."""

    __slots__ = (
        "node_id",
        "parent",
        "_action",
        "_spec",
        "depth",
        "_facts",
        "_delta",
        "_cg",
        "_kb",
        "_certified",
        "_children",
        "_key",
        "_goal",
        "_state",
        "_universe",
        "_dup",
    )

    def __init__(
        self,
        node_id: int,
        parent: SkeletonNode | None,
        action: GroundAction | None,
        facts: frozenset[Fact],
        cg: ComputationGraph | None = None,
        spec: _ActionSpec | None = None,
    ) -> None:
        self.node_id = node_id
        self.parent = parent
        self._action = action
        # a generated child's action before its ``streams`` are built (``action``): most
        # children are never expanded, and their CG keys (``stream_keys``) are all search reads
        self._spec = spec
        self.depth: int = 0 if parent is None else parent.depth + 1
        self._facts: frozenset[Fact] | None = facts  # fluent facts as (predicate, args)
        self._delta: tuple[tuple[Fact, ...], tuple[Fact, ...]] | None = None  # (adds, deletes)
        self._cg = cg
        self._kb: KB | None = None
        # ``new_certified``, kept once the node's fact base was built (``SkeletonSpace._cert``)
        self._certified: tuple[Fact, ...] | None = None
        self._children: list[SkeletonNode] | None = None
        self._key: Hashable | None = None
        self._goal: bool | None = None
        self._state: frozenset[Atom] | None = None
        self._universe: tuple[str, ...] | None = None
        # some object of this node's path shares its CG key with an earlier one of the path
        # (``SkeletonSpace.duplicate_ids``): its state key must tell them apart
        self._dup: bool = False if parent is None else parent._dup

    @property
    def facts(self) -> frozenset[Fact]:
        """Fluent facts as (predicate, args).  A generated node whose state key and h are known
        drops them (``SkeletonSpace.heuristic``) and rebuilds them here from its parent's facts
        and its action's (adds, deletes) if it is ever expanded: most nodes never are."""
        f = self._facts
        if f is None:
            delta, parent = self._delta, self.parent
            assert delta is not None and parent is not None  # only a child's facts are dropped
            adds, dels = delta
            s = set(parent.facts)
            s.difference_update(dels)
            s.update(adds)
            f = self._facts = frozenset(s)
        return f

    @property
    def state(self) -> frozenset[Atom]:
        """Fluent facts (args may be optimistic objects)."""
        if self._state is None:
            self._state = frozenset(Atom(p, a) for p, a in self.facts)
        return self._state

    @property
    def action(self) -> GroundAction | None:
        """The action leading to this node (None at the root).  A generated child keeps only
        its recipe, slot objects and their CG keys (``_ActionSpec``); its ``a.streams`` are
        built from them on first use (the instances ``_Recipe.build`` gives), then kept."""
        a = self._action
        if a is None and self._spec is not None:
            sp = self._spec
            iks = sp.inst_keys()
            iks = tuple(map(sp.intern, iks, iks))
            a = self._action = GroundAction(
                sp.name, sp.args, sp.parameters, sp.recipe.build(sp.nvec, iks)[0]
            )
        return a

    @property
    def stream_keys(self) -> tuple[str, ...]:
        """The CG keys of ``action.streams`` (CG order) without building the instances."""
        a = self._action
        if a is None and self._spec is not None:
            return self._spec.inst_keys()
        return () if a is None else tuple([inst.key for inst in a.streams])

    @property
    def new_objects(self) -> tuple[str, ...]:
        """The optimistic objects ``action.streams`` produce (CG order)."""
        sp = self._spec
        if sp is not None:
            n = sp.recipe.n_out
            return tuple([f"#o{k}" for k in range(sp.first, sp.first + n)])
        a = self._action
        return () if a is None else tuple([o for inst in a.streams for o in inst.outputs])

    @property
    def new_certified(self) -> tuple[Fact, ...]:
        """The facts certified by ``action.streams`` (what the CG adds to the node's facts).

        Built on demand from the child's recipe (its ``certs`` template over the slot objects and
        fresh names), the same tuple the expansion computed: storing it for every generated node
        cost about a fifth of a large search tree's memory."""
        sp = self._spec
        if sp is None:
            return ()
        return sp.recipe.certified(sp.nvec)

    @property
    def cg(self) -> ComputationGraph:
        """All stream instances of the skeleton so far (built on first use, then kept)."""
        if self._cg is None:
            assert self.parent is not None and self.action is not None
            self._cg = self.parent.cg.extend(self.action.streams)
        return self._cg

    def skeleton(self) -> list[GroundAction]:
        out: list[GroundAction] = []
        n: SkeletonNode | None = self
        while n is not None and n.action is not None:
            out.append(n.action)
            n = n.parent
        out.reverse()
        return out

    @property
    def expanded(self) -> bool:
        return self._children is not None

    def __repr__(self) -> str:
        act = str(self.action) if self.action else "root"
        return f"SkeletonNode({self.node_id}, depth={self.depth}, {act})"


@dataclass
class _Forall:
    variables: tuple[str, ...]
    antecedent: CNode
    consequents: tuple[GoalAtom, ...]
    goals_fn: ForallGoalsFn | None = None  # compiled; None: solve


@dataclass
class _Effect:
    negated: bool
    predicate: str
    args: tuple[str, ...]
    condition: CNode | None  # None: unconditional
    parameters: tuple[str, ...]


@dataclass
class _CompiledAction:
    name: str
    parameters: tuple[str, ...]
    join: CNode
    unconstrained: tuple[str, ...]  # parameters in no positive atom: range over the universe
    stream_params: tuple[str, ...]  # parameters only stream-certified atoms mention
    early: tuple[CNode, ...]
    late: tuple[CNode, ...]
    stream_atoms: tuple[GoalAtom, ...]
    foralls: tuple[_Forall, ...]
    effects: tuple[_Effect, ...]
    needs_after_kb: bool
    goals_fn: _GoalsFn  # the stream atoms, substituted (generated)
    join_fn: JoinFn | None = None  # compiled join; None: solve
    early_fns: tuple[CheckFn | None, ...] = ()
    effects_fn: _EffectsFn | None = None  # None: _effects
    variant: str = ""  # the recipes' memo key: the name, ``name#i`` for the i-th other variant
    # certified predicates not kept (``_Recipe``): the space's set, complete once all are compiled
    transient: AbstractSet[str] = frozenset()


class SkeletonSpace:
    """LAZY's search space (a ``lazytamp.planner.search.SearchSpace[SkeletonNode]``)."""

    def __init__(
        self,
        problem: PDDLStreamProblem,
        heuristic: str = "hadd",
        on_expand: Callable[[SkeletonNode, list[SkeletonNode]], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        self.problem = problem
        self.on_expand = on_expand
        self.should_stop = should_stop  # deadline / cancel (module docstring); None: never
        domain = problem.domain
        self.certified_predicates = problem.streams.certified_predicates
        self.fluent_predicates = domain.fluent_predicates
        self.derived_predicates = domain.derived_predicates
        clash = self.certified_predicates & self.fluent_predicates
        if clash:
            raise PDDLError(
                f"stream-certified predicates must not be fluent: {', '.join(sorted(clash))}",
                problem.streams.streams[0].loc if problem.streams.streams else None,
            )
        self.derived = DerivedEvaluator(domain.axioms)

        # Fact bases map predicate -> {args: None}: dicts, not sets, so that iteration (and
        # with it child order and optimistic names) is the same in every run.
        init_fluent: set[Fact] = set()
        base: dict[str, dict[tuple[str, ...], None]] = {}
        objects: dict[str, None] = {}
        poll = Poll(should_stop, 4096)  # a huge initial state or goal: the deadline holds

        def by_name(atom: Atom) -> str:
            poll()
            return str(atom)

        for atom in sorted(problem.init, key=by_name):
            for a in atom.args:
                objects.setdefault(a, None)
            if atom.predicate in self.fluent_predicates:
                init_fluent.add((atom.predicate, atom.args))
            elif atom.predicate in self.derived_predicates:
                raise PDDLError(f"initial fact {atom} is on a derived predicate", atom.loc)
            else:
                base.setdefault(atom.predicate, {})[atom.args] = None
        for c in domain.constants:
            objects.setdefault(c, None)
        for c in _constants(problem.goal):
            objects.setdefault(c, None)
        self.objects: tuple[str, ...] = tuple(objects)
        self._base = base
        self._init_cert = {p: s for p, s in self._base.items() if p in self.certified_predicates}
        poll.now()
        self.goal = compile_condition(problem.goal)
        poll.now()
        # the negated tests (``lazytamp.planner.lazy.negated``) the actions' preconditions use
        self.negated_tests: dict[str, StreamSchema] = {}
        self._fresh = count()  # renames the variables of inlined derived predicates' bodies
        # derived predicates whose bodies negate a certified atom: inlined or rewritten where a
        # precondition conjunct uses them, a located error anywhere else
        self._negating = frozenset(
            ax.predicate
            for ax in domain.axioms
            if negates_certified(ax.condition, self.certified_predicates)
        )
        # the facts of a fluent test (``:fluents``), positive or negated, hold in the state it is
        # evaluated in only: not kept in the fact base, so every action plans its own instance
        # (evaluated in that action's state), never closed by an earlier action's
        self._transient: set[str] = set(
            p
            for s in problem.streams.streams
            if s.fluents and s.is_test and not s.rule
            for a in s.certified
            for p in (a.predicate, negated_stream(a.predicate))
        )
        schemas = list(domain.actions)
        # a goal that negates a certified atom, directly or through a derived predicate, is
        # the precondition of a last action (GOAL_ACTION), whose streams refinement evaluates
        self.goal_action = negates_certified(problem.goal, self.certified_predicates) or bool(
            _predicates(problem.goal) & self._negating
        )
        if self.goal_action:
            schemas.append(_goal_schema(problem.goal, self._fresh))
            self.goal = compile_condition(Atom(REACHED, ()))
        # the ground fluent atoms of the goal's conjunction: a state that lacks one is no goal,
        # told without building its fact base (``is_goal``; most goal tests are of generated
        # nodes that are never expanded)
        self._goal_facts: frozenset[Fact] = frozenset(
            () if self.goal_action else _required_facts(problem.goal, self.fluent_predicates)
        )
        self.actions = tuple(v for a in schemas for v in self._compile(a))
        self.planner = StreamPlanner(
            problem.streams.streams + tuple(self.negated_tests.values()),
            known=problem.known_values,
        )
        poll.now()

        # Optimistic objects: name -> CG key, and -> optimistic placeholder of the relaxed problem.
        self.object_keys: dict[str, str] = {}
        self.object_origin: dict[str, str] = {}
        self._next_object = 0
        self._next_node = 0
        self.expansions = 0
        self.generated = 0
        self._h_cache: dict[Hashable, float] = {}
        # Two optimistic objects of one skeleton may share a CG key (two samples of a stream on
        # the same inputs): Φ shares its counts between them (Section "Computation Graph Keys"),
        # but they are distinct objects of the skeleton's states.  The k-th (k >= 1) object of
        # a path whose CG key an earlier object of the path has is entered here with
        # ``duplicate_key(key, k)``: sibling signatures read it, and a node whose path has one
        # gets a state key that tells apart the same-key objects its facts mention.
        self.duplicate_ids: dict[str, str] = {}
        # fact -> the fact with optimistic objects replaced by CG keys (an object's key never
        # changes once given, so this is computed once per distinct fact)
        self._fact_keys = _FactKeys(self.object_keys)
        # CG key -> the one string object for it (``_make_child``): ``dict.setdefault(k, k)``
        interned: dict[str, str] = {}
        self._intern: Callable[[str, str], str] = interned.setdefault
        # the one "plan" of an action without stream-certified goals (its recipes, per action
        # name, belong to this space's domain)
        self._no_streams = (SlotPlan((), 0),)

        self.heuristic_name = heuristic
        self._heuristic = None
        if heuristic != "zero":
            self._heuristic = OptimisticHeuristic(problem, heuristic, should_stop)
            # fact -> id of its relaxed fact (optimistic objects replaced by their placeholders)
            self._fact_ids = _RelaxedIds(self.object_origin, self._heuristic.fact_ids)

        self._root = SkeletonNode(
            self._new_node_id(), None, None, frozenset(init_fluent), ComputationGraph()
        )

    # ------------------------------------------------------------------ compile

    def _compile(self, schema: ActionSchema) -> list[_CompiledAction]:
        """The action's compiled variants: one per choice of an axiom for each derived
        precondition atom defined by several axioms whose bodies negate certified atoms
        (``_variants``), a single one otherwise."""
        variants = self._variants(schema)
        return [
            self._compile_variant(
                schema, parts, inlined, schema.name if i == 0 else f"{schema.name}#{i}"
            )
            for i, (parts, inlined) in enumerate(variants)
        ]

    def _compile_variant(
        self, schema: ActionSchema, parts: list[Condition], inlined: list[str], variant: str
    ) -> _CompiledAction:
        """One variant of an action: ``parts`` its precondition's conjuncts with the derived
        bodies inlined, ``inlined`` their existential variables, ``variant`` its name for the
        recipes' memo (``_make_child``)."""
        certified = self.certified_predicates
        context = _context(schema)
        params = tuple(p.name for p in schema.parameters)
        join_atoms: list[CNode] = []
        stream_atoms: list[GoalAtom] = []
        foralls: list[tuple[tuple[str, ...], Condition, tuple[GoalAtom, ...]]] = []
        others: list[Condition] = []
        derived: list[int] = []  # indexes in ``foralls`` of rewritten (not (derived ...))
        negated_atoms: list[Not] = []  # the negated tests' atoms
        for part in parts:
            if isinstance(part, Atom):
                if part.predicate in certified:
                    stream_atoms.append((part.predicate, part.args))
                elif part.predicate == "=":
                    others.append(part)
                else:
                    join_atoms.append(("atom", part.predicate, part.args))
                continue
            negated = self._negated_part(part, schema)
            if negated is not None:
                if isinstance(negated, tuple):  # a negated test: planned, and false where known
                    assert isinstance(part, Not)  # what _negated_part reads as a negated test
                    stream_atoms.append(negated)
                    negated_atoms.append(part)
                    if negated[0] not in self._transient:
                        # false where P is known; a fluent test's P known in another state of
                        # the skeleton says nothing of this one
                        others.append(part)
                else:
                    derived.extend(range(len(foralls), len(foralls) + len(negated.patterns)))
                    foralls.extend(negated.patterns)
                    others.extend(negated.conditions)
                continue
            pattern = _stream_forall(part, certified)
            if pattern is not None:
                foralls.append(pattern)
                continue
            bad = _predicates(part) & (certified | self._negating)
            if bad:
                raise PDDLError(
                    f"{context}: stream-certified predicate(s) {', '.join(sorted(bad))} "
                    "may appear only as positive preconditions, as negated precondition atoms "
                    "(negated tests) or as consequents of "
                    "(forall (...) (imply (and ...) (certified ...)))",
                    getattr(part, "loc", None) or schema.loc,
                )
            others.append(part)
        bound: set[str] = set()
        for a in join_atoms:
            bound.update(t for t in a[2] if t[:1] == "?")
        loose = [v for v in inlined if v not in bound]
        if loose:
            raise PDDLError(
                f"{context}: variable(s) {', '.join(loose)} of an inlined derived "
                "predicate's body are bound by no positive atom (not supported yet)",
                schema.loc,
            )
        in_stream: set[str] = set()
        for pred, args in stream_atoms:
            if not pred.startswith(NEGATED_PREFIX):  # a negated test binds no variable
                in_stream.update(t for t in args if t[:1] == "?")
        for variables, _ante, cons in foralls:
            for _, args in cons:
                in_stream.update(t for t in args if t[:1] == "?" and t not in variables)
        for n in negated_atoms:
            assert isinstance(n.part, Atom)
            free = [t for t in n.part.args if t[:1] == "?" and t not in bound | in_stream]
            if free:
                raise PDDLError(
                    f"{context}: variable(s) {', '.join(free)} of the negated test "
                    f"(not {n.part}) are bound by no positive precondition",
                    n.part.loc or n.loc or schema.loc,
                )
        stream_params = tuple(p for p in params if p in in_stream and p not in bound)
        unconstrained = tuple(p for p in params if p not in bound and p not in in_stream)
        sp = set(stream_params)
        early: list[CNode] = []
        late: list[CNode] = []
        for cond in others:
            node = compile_condition(cond)
            (late if node_vars(node) & sp else early).append(node)
        cforalls: list[_Forall] = []
        for i, (variables, ante, cons) in enumerate(foralls):
            if i in derived:
                ante = _assume_outer(ante, variables, sp)
            ante_node = compile_condition(ante)
            if node_vars(ante_node) & sp:
                raise PDDLError(
                    f"{context}: the antecedent of a universal precondition mentions "
                    f"stream-only parameter(s) {', '.join(sorted(node_vars(ante_node) & sp))}",
                    schema.loc,
                )
            outer = tuple(sorted(node_vars(ante_node) - set(variables)))
            cforalls.append(
                _Forall(
                    variables,
                    ante_node,
                    cons,
                    compile_forall_goals(variables, ante_node, cons, outer),
                )
            )
        effects: list[_Effect] = []
        needs_after = bool(late)
        for e in schema.effects:
            effect_cond = compile_condition(e.condition)
            trivial = effect_cond == ("true",)
            if not trivial or e.parameters:
                needs_after = True
            effects.append(
                _Effect(
                    e.negated,
                    e.atom.predicate,
                    e.atom.args,
                    None if trivial else effect_cond,
                    tuple(p.name for p in e.parameters),
                )
            )
        join = compile_condition(And(tuple(Atom(a[1], a[2]) for a in join_atoms)))
        return _CompiledAction(
            schema.name,
            params,
            join,
            unconstrained,
            stream_params,
            tuple(early),
            tuple(late),
            tuple(stream_atoms),
            tuple(cforalls),
            tuple(effects),
            needs_after,
            join_fn=compile_join(join),
            early_fns=tuple(compile_check(c, tuple(sorted(node_vars(c)))) for c in early),
            goals_fn=_goals_fn(tuple(stream_atoms)),
            effects_fn=_effects_fn(tuple(effects)),
            variant=variant,
            transient=self._transient,
        )

    def _variants(self, schema: ActionSchema) -> list[tuple[list[Condition], list[str]]]:
        """The action's precondition conjuncts with each derived atom whose body negates a
        certified atom inlined (its body's conjuncts, existential variables renamed apart), so
        that its negated tests are planned like the action's own, with those variables; one
        list per choice of an axiom where such an atom is defined by several (a disjunction:
        each variant plans one disjunct, the search chooses among them)."""
        out: list[tuple[list[Condition], list[str]]] = []
        # (conjuncts done, conjuncts to do, existential variables): depth-first, in order
        todo: list[tuple[list[Condition], list[Condition], list[str]]] = [
            ([], list(_conjuncts(schema.precondition)), [])
        ]
        steps = 0
        while todo:
            done, rest, variables = todo.pop()
            while rest:
                part = rest.pop(0)
                if not (isinstance(part, Atom) and part.predicate in self._negating):
                    done.append(part)
                    continue
                steps += 1
                if steps > _MAX_INLINED:
                    raise PDDLError(
                        f"{_context(schema)}: inlining {part.predicate}, whose body negates a "
                        f"stream-certified atom, went past {_MAX_INLINED} bodies (a recursive "
                        "derived predicate, or too many disjuncts)",
                        part.loc or schema.loc,
                    )
                bodies = self._inlined(part, schema)
                for body, names in reversed(bodies[1:]):
                    todo.append((list(done), body + rest, variables + names))
                body, names = bodies[0]
                rest = body + rest
                variables = variables + names
            out.append((done, variables))
        return out

    def _inlined(self, atom: Atom, schema: ActionSchema) -> list[tuple[list[Condition], list[str]]]:
        """Per axiom of the derived ``atom`` (whose bodies negate certified atoms), its body's
        conjuncts under ``atom``'s arguments and their renamed existential variables."""
        axioms = [ax for ax in self.problem.domain.axioms if ax.predicate == atom.predicate]
        out: list[tuple[list[Condition], list[str]]] = []
        for ax in axioms:
            sub = {p.name: a for p, a in zip(ax.parameters, atom.args, strict=True)}
            variables: list[str] = []
            body = list(flatten_conjuncts(ax.condition, sub, variables, self._fresh))
            for c in body:
                if not isinstance(c, (Atom, Not)) and _predicates(c) & self.certified_predicates:
                    raise PDDLError(
                        f"{_context(schema)}: the body of derived predicate {ax.predicate} "
                        "mentions stream-certified predicates outside positive and negated atoms "
                        "of its conjunction (not supported yet)",
                        ax.loc or schema.loc,
                    )
            out.append((body, variables))
        return out

    def _negated_part(
        self, part: Condition, schema: ActionSchema
    ) -> GoalAtom | NegatedDerived | None:
        """A precondition conjunct ``(not (P ...))`` over a certified P: the negated test's goal
        ``~P``; ``(not (D ...))`` over a derived D whose body negates a certified atom: its
        universal preconditions and plain conditions (``lazytamp.planner.lazy.negated``; the
        disjunctions of tests they plan are entered in ``negated_tests``); None otherwise."""
        if not (isinstance(part, Not) and isinstance(part.part, Atom)):
            return None
        atom = part.part
        streams = self.problem.streams.streams
        context = _context(schema)
        where = atom.loc or part.loc or schema.loc
        if atom.predicate in self.certified_predicates:
            test = negated_test(streams, atom.predicate, where, context)
            schema_ = self.negated_tests.setdefault(test.name, negated_schema(test))
            pred = negated_stream(atom.predicate)
            assert any(a.predicate == pred for a in schema_.certified)
            return (pred, atom.args)
        if atom.predicate not in self._negating:
            return None
        found = negated_derived(
            atom,
            self.problem.domain.axioms,
            self.certified_predicates,
            streams,
            context,
            self._fresh,
        )
        if found is not None:
            for s in found.streams:
                self.negated_tests.setdefault(s.name, s)
                if s.fluents:  # a disjunction over a fluent test: its facts are as transient
                    self._transient.update(a.predicate for a in s.certified)
        return found

    # ------------------------------------------------------------- SearchSpace

    def root(self) -> SkeletonNode:
        return self._root

    def children(self, node: SkeletonNode) -> list[SkeletonNode]:
        """The node's children, computed once (memoised: the tree persists across iterations)."""
        if node._children is None:
            kids = self._expand(node)
            node._children = kids
            node._kb = None  # no longer needed: children carry their own facts
            self.expansions += 1
            self.generated += len(kids)
            if self.on_expand is not None:
                self.on_expand(node, kids)
        return node._children

    def is_goal(self, node: SkeletonNode) -> bool:
        if node._goal is None:
            if self._goal_facts and not self._has_goal_facts(node):
                node._goal = False
            else:
                node._goal = holds(self.goal, {}, self._kb(node), self._universe_of(node))
        return node._goal

    def _has_goal_facts(self, node: SkeletonNode) -> bool:
        """Whether the node's fluent facts include the goal's ground atoms; a node whose facts
        were dropped is read through its parent's facts and its delta, not rebuilt."""
        need, facts = self._goal_facts, node._facts
        if facts is not None:
            return need <= facts
        assert node._delta is not None and node.parent is not None
        adds, dels = node._delta
        parent = node.parent.facts
        return all(g in adds or (g in parent and g not in dels) for g in need)

    def state_key(self, node: SkeletonNode) -> Hashable:
        """Fluent facts with optimistic objects replaced by their CG keys (canonical across skeletons)."""
        if node._key is None:
            # a sorted tuple of the distinct key facts: equal iff the sets are equal, and a
            # fifth of a frozenset's memory (one is kept per generated node)
            if node._dup:
                node._key = self._distinct_key(node.facts)
            else:
                node._key = tuple(sorted(set(map(self._fact_keys.__getitem__, node.facts))))
        return node._key

    def _distinct_key(self, facts: frozenset[Fact]) -> Hashable:
        """The state key of ``facts`` when they may mention two optimistic objects with one CG
        key: those are told apart by creation order (``duplicate_key``), so two skeletons'
        states are still equal when they differ by a renaming of their sampled objects."""
        keys = self.object_keys
        groups: dict[str, list[str]] = {}
        for o in {a for _p, args in facts for a in args if a in keys}:
            groups.setdefault(keys[o], []).append(o)
        rename = {
            o: duplicate_key(k, i)
            for k, objs in groups.items()
            if len(objs) > 1
            for i, o in enumerate(sorted(objs, key=_object_number))
            if i
        }
        if not rename:
            return tuple(sorted(set(map(self._fact_keys.__getitem__, facts))))
        return tuple(
            sorted(
                {(p, tuple([rename.get(a) or keys.get(a, a) for a in args])) for p, args in facts}
            )
        )

    def heuristic(self, node: SkeletonNode) -> float:
        """h on the optimistic problem (``lazytamp.planner.lazy.optimistic``), memoised per state key."""
        if self._heuristic is None:
            if node._key is not None:
                self.release_facts(node)
            return 0.0
        key = self.state_key(node)
        h = self._h_cache.get(key)
        if h is None:
            h = self._h_cache[key] = self._heuristic.evaluate_ids(self.relaxed_ids(node))
        self.release_facts(node)
        return h

    def release_facts(self, node: SkeletonNode) -> None:
        """Drop a generated node's facts once its key and h are known: most generated nodes are
        never expanded, and one that is rebuilds them from its delta (``SkeletonNode.facts``)."""
        if node._delta is not None and node._children is None:
            node._facts = None

    @property
    def optimistic(self) -> OptimisticHeuristic | None:
        """The heuristic's optimistic relaxed problem (None with heuristic "zero")."""
        return self._heuristic

    def relaxed_ids(self, node: SkeletonNode) -> list[int]:
        """Ids of the node's facts in the optimistic relaxed problem (optimistic objects
        replaced by their placeholders; facts the relaxed problem lacks left out)."""
        ids = self._fact_ids
        return [i for i in map(ids.__getitem__, node.facts) if i is not None]

    def key_of(self, obj: str) -> str:
        """CG key of any object of this space (initial objects are their own key)."""
        return self.object_keys.get(obj, obj)

    # ---------------------------------------------------------------- internals

    def _new_node_id(self) -> int:
        i = self._next_node
        self._next_node += 1
        return i

    def _cert(self, node: SkeletonNode) -> dict[str, dict[tuple[str, ...], None]]:
        """Stream-certified facts at the node: problem.init's plus those certified in its CG,
        in path order (what the joins iterate, so child order depends on it).

        Built when the node's fact base is (goal test, expansion) from the path's certified
        facts, which the nodes of the path keep (they were expanded; most generated nodes are
        not): a copy of the whole set per expanded node was a tenth of a large tree's memory."""
        path: list[SkeletonNode] = []
        n = node
        while n.parent is not None:
            path.append(n)
            n = n.parent
        cert = dict(self._init_cert)  # rows are copied before the first new row of their predicate
        fresh: set[str] = set()
        for m in reversed(path):
            certified = m._certified
            if certified is None:
                certified = m._certified = m.new_certified
            for pred, args in certified:
                if pred in fresh:
                    cert[pred][args] = None
                else:
                    rows = cert[pred] = dict(cert.get(pred, ()))
                    rows[args] = None
                    fresh.add(pred)
        return cert

    def _kb(self, node: SkeletonNode) -> KB:
        if node._kb is None:
            kb: KB = dict(self._base)
            kb.update(self._cert(node))
            fluent: dict[str, dict[tuple[str, ...], None]] = {}
            for p, a in sorted(node.facts):
                fluent.setdefault(p, {})[a] = None
            kb.update(fluent)
            if self.derived.strata:
                for p in self.derived_predicates:
                    kb[p] = {}
                self.derived.evaluate(kb, self._universe_of(node))
            node._kb = kb
        return node._kb

    def _universe_of(self, node: SkeletonNode) -> tuple[str, ...]:
        """Initial objects and the optimistic objects of the node's CG (for quantifiers)."""
        if node._universe is None:
            if node.parent is None:
                node._universe = self.objects
            else:
                node._universe = self._universe_of(node.parent) + node.new_objects
        return node._universe

    def _expand(self, node: SkeletonNode) -> list[SkeletonNode]:
        if self.goal_action and (REACHED, ()) in node.facts:
            return []  # the goal action ends a skeleton
        kb = self._kb(node)
        universe = self._universe_of(node)
        keys = self.object_keys
        children: list[SkeletonNode] = []
        seen: dict[Hashable, list[_Sibling]] = {}  # accepted children by signature head
        path_keys: dict[str, int] | None = None  # CG key -> objects of the path with it
        plan_slots = self.planner.plan_slots
        cache: IndexCache = {}  # fact indexes of kb for the compiled joins
        stop = self.should_stop
        for ac in self.actions:
            for binding in self._bindings(ac, kb, universe, cache):
                if stop is not None and stop():
                    raise Interrupted(f"expanding node {node.node_id}")
                goals = ac.goals_fn(binding)
                for fa in ac.foralls:
                    if fa.goals_fn is not None:
                        fa.goals_fn(binding, kb, cache, goals)
                        continue
                    inner = {k: v for k, v in binding.items() if k not in fa.variables}
                    for fb in solve(fa.antecedent, inner, kb, universe):
                        for p, a in fa.consequents:
                            goals.append((p, substitute(a, fb)))
                if goals:
                    objs, plans = plan_slots(goals, ac.stream_params, kb, universe)
                    if not plans:
                        continue
                else:
                    objs, plans = [], self._no_streams
                okeys = list(map(keys.get, objs, objs))
                for plan in plans:
                    if path_keys is None and plan.instances:
                        path_keys = _key_counts(universe, keys)
                    child = self._make_child(
                        node, ac, binding, plan, objs, okeys, kb, universe, seen, path_keys
                    )
                    if child is not None:
                        children.append(child)
        return children

    def _bindings(
        self, ac: _CompiledAction, kb: KB, universe: tuple[str, ...], cache: IndexCache
    ) -> Iterator[Binding]:
        if ac.join_fn is not None and not ac.unconstrained:
            # A compiled join binds every parameter its atoms mention, once per combination
            # of rows, and the rows are determined by the binding: no duplicates to drop.
            checks = tuple(zip(ac.early, ac.early_fns, strict=True))
            stop = self.should_stop
            rows = 0
            for b in ac.join_fn(kb, cache):
                rows += 1
                if not rows & 255 and stop is not None and stop():  # a huge join: the deadline
                    raise Interrupted("joining the preconditions of " + ac.name)
                for cond, fn in checks:
                    if not (fn(b, kb, cache) if fn is not None else holds(cond, b, kb, universe)):
                        break
                else:
                    yield b
            return
        seen: set[tuple[str | None, ...]] = set()
        params = ac.parameters
        joined = (
            ac.join_fn(kb, cache) if ac.join_fn is not None else solve(ac.join, {}, kb, universe)
        )
        stop = self.should_stop
        for rows, b in enumerate(joined, 1):
            if not rows & 255 and stop is not None and stop():
                raise Interrupted("joining the preconditions of " + ac.name)
            variants: Iterator[Binding]
            if ac.unconstrained:
                free = [p for p in ac.unconstrained if p not in b]

                def _variants(b: Binding = b, free: list[str] = free) -> Iterator[Binding]:
                    for vals in product(universe, repeat=len(free)):
                        nb = dict(b)
                        nb.update(zip(free, vals, strict=True))
                        yield nb

                variants = _variants()
            else:
                variants = iter((b,))
            for nb in variants:
                sig = tuple(nb.get(p) for p in params)
                if sig in seen:
                    continue
                seen.add(sig)
                ok = True
                for cond, fn in zip(ac.early, ac.early_fns, strict=True):
                    if not (fn(nb, kb, cache) if fn is not None else holds(cond, nb, kb, universe)):
                        ok = False
                        break
                if ok:
                    yield nb

    def _make_child(
        self,
        node: SkeletonNode,
        ac: _CompiledAction,
        binding: Binding,
        plan: SlotPlan,
        objs: list[str],
        okeys: list[str],
        kb: KB,
        universe: tuple[str, ...],
        seen: dict[Hashable, list[_Sibling]],
        path_keys: dict[str, int] | None = None,
    ) -> SkeletonNode | None:
        recipe = plan.recipes.get(ac.variant)
        if recipe is None:
            recipe = plan.recipes[ac.variant] = _recipe(ac, plan)
        if recipe.__class__ is not _Recipe:
            return None  # _NO_CHILD: a stream-only parameter no instance produces
        # Structural CG keys of the plan's outputs, before any name is given.  A sibling with the
        # same signature (action, parameter keys, sorted instance keys, duplicate marks) is not a
        # child; the instance keys are computed only when the rest of the signature matches an
        # earlier sibling's (most are per-object tests).
        keys = self.object_keys
        base, out_keys = recipe.head(okeys, binding, keys)
        dup = self.duplicate_ids
        marks: tuple[str, ...] | None = None
        if dup:
            marks = tuple([dup.get(o, "") for o in objs]) + tuple(
                [dup.get(v, "") for v in binding.values()]
            )
            if not any(marks):
                marks = None
        head = (base, marks)
        same_head = seen.get(head)
        mine: tuple[str, ...] | None = None
        if same_head is not None:
            mine = tuple(sorted(recipe.ikeys(okeys)))
            for sib in same_head:
                if sib.sorted_keys() == mine:
                    return None
        # One string per distinct CG key in the whole tree: keys are structural, so the same
        # object recurs in many nodes.  The instance keys are not kept (``_ActionSpec``).
        intern = self._intern
        if out_keys:
            out_keys = tuple(map(intern, out_keys, out_keys))
        # Name the fresh objects (deterministic counter), in CG order.
        n_out = recipe.n_out
        first_name = self._next_object
        self._next_object += n_out
        new_names = [f"#o{k}" for k in range(first_name, first_name + n_out)]
        nvec = objs + new_names if n_out else objs
        full = binding.copy()
        for p, i in recipe.stream_params:
            full[p] = nvec[i]
        after = kb
        if ac.needs_after_kb and recipe.certs:
            new_cert = recipe.certified(nvec)
            after = dict(kb)
            for p, _a in new_cert:
                after[p] = dict(after.get(p, ()))
            for p, a in new_cert:
                after[p][a] = None
        if ac.late:
            child_universe = universe + tuple(new_names)
            for cond in ac.late:
                if not holds(cond, full, after, child_universe):
                    # names were consumed; give them back so numbering stays dense
                    self._next_object -= n_out
                    return None
        sib = _Sibling(recipe, okeys, mine)
        if same_head is None:
            seen[head] = [sib]
        else:
            same_head.append(sib)
        if n_out:
            keys.update(zip(new_names, out_keys, strict=True))
            if path_keys or len(set(out_keys)) < n_out:
                self._name_duplicates(new_names, out_keys, path_keys or {})
            if self._heuristic is not None:
                ph = self._heuristic.placeholder
                origin = self.object_origin
                insts = recipe.insts
                for nm, (j, idx) in zip(new_names, recipe.outputs, strict=True):
                    name, ins, _k, _first = insts[j]
                    pl = ph(name, tuple([nvec[i] for i in ins]), idx)
                    origin[nm] = intern(pl, pl)  # few distinct placeholders
        if ac.effects_fn is not None:
            adds, dels = ac.effects_fn(full)
        else:
            adds, dels = self._effects(ac, full, after, universe, new_names)
        facts = set(node.facts)
        facts.difference_update(dels)
        facts.update(adds)
        args = tuple([full[p] for p in ac.parameters])
        spec = _ActionSpec(ac.name, args, ac.parameters, recipe, objs, okeys, first_name, intern)
        child = SkeletonNode(self._new_node_id(), node, None, frozenset(facts), None, spec)
        child._delta = (tuple(adds), tuple(dels))
        if n_out and not child._dup and self.duplicate_ids:
            child._dup = any([nm in self.duplicate_ids for nm in new_names])
        return child

    def _name_duplicates(
        self, names: list[str], out_keys: tuple[str, ...], path_keys: dict[str, int]
    ) -> None:
        """Enter in ``duplicate_ids`` each new object whose CG key an object of its path (or an
        earlier new object) already has, with its occurrence index."""
        seen: dict[str, int] = {}
        dup = self.duplicate_ids
        for name, key in zip(names, out_keys, strict=True):
            k = path_keys.get(key, 0) + seen.get(key, 0)
            seen[key] = seen.get(key, 0) + 1
            if k:
                dup[name] = duplicate_key(key, k)

    def _effects(
        self,
        ac: _CompiledAction,
        binding: Binding,
        kb: KB,
        parent_universe: tuple[str, ...],
        new_names: list[str],
    ) -> tuple[list[Fact], list[Fact]]:
        adds: list[Fact] = []
        dels: list[Fact] = []
        universe: tuple[str, ...] | None = None
        for e in ac.effects:
            target = dels if e.negated else adds
            if e.condition is None and not e.parameters:
                target.append((e.predicate, substitute(e.args, binding)))
                continue
            if universe is None:
                universe = parent_universe + tuple(new_names)
            inner = {k: v for k, v in binding.items() if k not in e.parameters}
            cond = e.condition if e.condition is not None else ("true",)
            for b in solve(cond, inner, kb, universe):
                free = [p for p in e.parameters if p not in b]
                if free:
                    for vals in product(universe, repeat=len(free)):
                        nb = dict(b)
                        nb.update(zip(free, vals, strict=True))
                        target.append((e.predicate, substitute(e.args, nb)))
                else:
                    target.append((e.predicate, substitute(e.args, b)))
        return adds, dels


def _goals_fn(atoms: tuple[GoalAtom, ...]) -> _GoalsFn:
    """``binding -> [(p, substitute(args, binding)) for p, args in atoms]``, generated."""
    items = [fact_src(p, _substituted_srcs(args)) for p, args in atoms]
    src = function_src("def goals(b):", [f"    return {list_src(items)}"])
    return define(src, "goals")


def _substituted_srcs(args: tuple[str, ...]) -> list[str]:
    """Expressions of ``substitute(args, b)``: a variable is read from the binding ``b``."""
    return [f"b.get({t!r}, {t!r})" if t[:1] == "?" else repr(t) for t in args]


def duplicate_key(key: str, k: int) -> str:
    """The state identity of the k-th (k >= 1) object of a path whose CG key is ``key``."""
    return f"{key}~{k}"


def _key_counts(universe: tuple[str, ...], cg_keys: dict[str, str]) -> dict[str, int]:
    """CG key -> how many optimistic objects of ``universe`` (a node's path) have it."""
    counts: dict[str, int] = {}
    for o in universe:
        key = cg_keys.get(o)
        if key is not None:
            counts[key] = counts.get(key, 0) + 1
    return counts


def _object_number(name: str) -> int:
    """k of the optimistic object ``#o<k>`` (creation order)."""
    return int(name[2:])


class _FactKeys(dict[Fact, Fact]):
    """Memo fact -> fact over CG keys (``SkeletonSpace.state_key``)."""

    __slots__ = ("cg_keys",)

    def __init__(self, cg_keys: dict[str, str]) -> None:
        super().__init__()
        self.cg_keys = cg_keys  # optimistic object -> CG key

    def __missing__(self, fact: Fact) -> Fact:
        keys = self.cg_keys
        p, args = fact
        out = self[fact] = (p, tuple([keys.get(a, a) for a in args]))
        return out


class _RelaxedIds(dict[Fact, int | None]):
    """Memo fact -> id of the fact over optimistic placeholders in the relaxed task, or None
    (``SkeletonSpace.heuristic``); an object's placeholder never changes once given."""

    __slots__ = ("origin", "ids")

    def __init__(self, origin: dict[str, str], ids: dict[Fact, int]) -> None:
        super().__init__()
        self.origin = origin
        self.ids = ids

    def __missing__(self, fact: Fact) -> int | None:
        origin = self.origin
        p, args = fact
        out = self[fact] = self.ids.get((p, tuple([origin.get(a, a) for a in args])))
        return out


class _Sibling:
    """An accepted child of an expansion, for the sibling test (``_make_child``): its sorted
    instance keys, computed from its recipe and slot keys when first compared."""

    __slots__ = ("recipe", "okeys", "keys")

    def __init__(self, recipe: _Recipe, okeys: list[str], keys: tuple[str, ...] | None) -> None:
        self.recipe = recipe
        self.okeys = okeys
        self.keys = keys

    def sorted_keys(self) -> tuple[str, ...]:
        if self.keys is None:
            self.keys = tuple(sorted(self.recipe.ikeys(self.okeys)))
        return self.keys


_NO_CHILD = object()  # recipe marker: the plan leaves a stream-only parameter unproduced


class _Recipe:
    """How to build a child of one action from one slot plan (built once per plan, action).

    ``head(kv, b, objkeys)`` takes the CG keys of the plan's slot objects and the binding and
    returns ``((action, parameter keys), output keys)``: it computes the keys of the instances
    with outputs only.  ``ikeys(kv)`` returns the keys of all instances (CG order), the
    per-object tests included; a child's sibling signature is ``head + (sorted(ikeys),)``.
    ``build(nv, iks)`` takes the slot objects followed by the fresh names (CG order) and returns
    ``(a.streams, certified facts)``.  All work on index templates (vector = slots, then outputs
    in CG order).  A recipe used ``_COMPILE_AFTER`` times replaces ``head`` and ``ikeys`` by
    generated straight-line code doing the same.
    """

    __slots__ = (
        "head",
        "ikeys",
        "build",
        "stream_params",
        "n_out",
        "outputs",
        "uses",
        "name",
        "n_slots",
        "insts",
        "certs",
        "params",
    )

    def __init__(self, ac: _CompiledAction, plan: SlotPlan) -> None:
        n_slots = self.n_slots = plan.n_slots
        index: dict[str, int] = {}
        n = n_slots
        for inst in plan.instances:
            for o in inst.outputs:
                index[o] = n
                n += 1
        self.n_out = n - n_slots

        def pos(t: int | str) -> int:
            return t if isinstance(t, int) else index[t]

        self.name = ac.name
        stream_params = set(ac.stream_params)
        # known-value planning: stream-only parameters bound to existing objects (their slots)
        index.update((v, t) for v, t in plan.bound if isinstance(t, int))
        # (parameter, position in the vector; -1: from the binding)
        self.params = tuple(
            (p, index[p] if p in stream_params else -1)  # KeyError: no instance produces it
            for p in ac.parameters
        )
        self.stream_params = tuple((p, i) for p, i in self.params if i >= 0)
        insts = []
        certs = []
        self.outputs: list[tuple[int, int]] = []  # (instance, output index) in CG order
        first = n_slots
        for j, inst in enumerate(plan.instances):
            k = len(inst.outputs)
            insts.append((inst.stream.name, tuple(pos(t) for t in inst.inputs), k, first))
            self.outputs.extend((j, idx) for idx in range(k))
            first += k
            for pred, args in inst.certified:
                if pred not in ac.transient:
                    certs.append((pred, tuple(pos(t) for t in args)))
        self.insts = tuple(insts)
        self.certs = tuple(certs)
        self.uses = 0
        self.head: _HeadFn = self._head
        self.ikeys: _IKeysFn = self._ikeys
        self.build: _BuildFn = self._build

    def _use(self) -> None:
        self.uses += 1
        if self.uses >= _COMPILE_AFTER:
            self._compile()

    def _head(
        self, kv: list[str], b: Binding, objkeys: dict[str, str]
    ) -> tuple[tuple[object, ...], tuple[str, ...]]:
        self._use()
        kv = list(kv)
        for name, ins, k, _first in self.insts:
            if k:
                ik = instance_key(name, [kv[i] for i in ins])
                for idx in range(k):
                    kv.append(output_key(ik, idx))
        params = tuple([objkeys.get(b[p], b[p]) if i < 0 else kv[i] for p, i in self.params])
        return (self.name, params), tuple(kv[self.n_slots :])

    def _ikeys(self, kv: list[str]) -> tuple[str, ...]:
        self._use()
        kv = list(kv)
        iks = []
        for name, ins, k, _first in self.insts:
            ik = instance_key(name, [kv[i] for i in ins])
            iks.append(ik)
            for idx in range(k):
                kv.append(output_key(ik, idx))
        return tuple(iks)

    def _build(
        self, nv: list[str], iks: tuple[str, ...]
    ) -> tuple[tuple[StreamInstance, ...], tuple[Fact, ...]]:
        insts = tuple(
            [
                StreamInstance(name, tuple([nv[i] for i in ins]), tuple(nv[first : first + k]), ik)
                for (name, ins, k, first), ik in zip(self.insts, iks, strict=True)
            ]
        )
        return insts, self.certified(nv)

    def certified(self, nv: list[str]) -> tuple[Fact, ...]:
        """The facts the instances certify, over the slot objects and fresh names ``nv``."""
        return tuple([(pred, tuple([nv[i] for i in args])) for pred, args in self.certs])

    def _compile(self) -> None:
        """Replace ``head`` and ``ikeys`` by generated straight-line code doing the same; the CG keys are
        inlined from ``lazytamp.planner.lazy.cg``'s templates.  ``build`` stays interpreted: it
        runs only for the children whose ``action`` is read (``SkeletonNode.action``)."""
        n_slots = self.n_slots

        def kref(i: int) -> str:  # a key: of a slot object, or of an output computed above
            return f"kv[{i}]" if i < n_slots else f"o{i - n_slots}"

        h_lines = []  # head: the instances with outputs only
        k_lines = []  # ikeys: every instance
        out = 0
        for j, (name, ins, k, _first) in enumerate(self.insts):
            line = f"    i{j} = {instance_key_src(name, [kref(i) for i in ins])}"
            k_lines.append(line)
            if k:
                h_lines.append(line)
            for idx in range(k):
                line = f"    o{out} = {output_key_src(f'i{j}', idx)}"
                h_lines.append(line)
                k_lines.append(line)
                out += 1
        params = [f"objkeys.get(b[{p!r}], b[{p!r}])" if i < 0 else kref(i) for p, i in self.params]
        h_lines.append(
            f"    return ({self.name!r}, {tuple_src(params)}), "
            f"{tuple_src([f'o{i}' for i in range(out)])}"
        )
        k_lines.append(f"    return {tuple_src([f'i{j}' for j in range(len(self.insts))])}")
        src = function_src("def head(kv, b, objkeys):", h_lines)
        src += function_src("def ikeys(kv):", k_lines)
        self.head, self.ikeys = define_all(src, ("head", "ikeys"), dict(KEY_SCOPE))


_COMPILE_AFTER = 16  # uses of a recipe before it is compiled to straight-line code


def _recipe(ac: _CompiledAction, plan: SlotPlan) -> object:
    try:
        return _Recipe(ac, plan)
    except KeyError:
        return _NO_CHILD  # a stream-only parameter no instance produces


def _effects_fn(
    effects: tuple[_Effect, ...],
) -> _EffectsFn | None:
    """``binding -> (adds, deletes)`` for unconditional effects without parameters, generated;
    None when some effect is conditional or quantified (``_effects`` handles those)."""
    adds: list[str] = []
    dels: list[str] = []
    for e in effects:
        if e.condition is not None or e.parameters:
            return None
        (dels if e.negated else adds).append(fact_src(e.predicate, _substituted_srcs(e.args)))
    src = function_src("def effects(b):", [f"    return {list_src(adds)}, {list_src(dels)}"])
    return define(src, "effects")


_MAX_INLINED = 1024  # derived bodies inlined into one action's variants (``_variants``)


def _goal_schema(goal: Condition, fresh: Iterator[int]) -> ActionSchema:
    """The last action of a skeleton whose goal negates a certified atom: the goal is its
    precondition (its top-level existential variables, renamed apart, are the action's
    parameters), planned like any action's, and it adds ``REACHED`` (the search's goal)."""
    variables: list[str] = []
    parts = tuple(flatten_conjuncts(goal, {}, variables, fresh))
    return ActionSchema(
        GOAL_ACTION,
        tuple(Parameter(v) for v in variables),
        And(parts),
        (EffectLiteral(Atom(REACHED, ())),),
        None,
        getattr(goal, "loc", None),
    )


def _context(schema: ActionSchema) -> str:
    """How an error names where a precondition stands: the action, or the goal."""
    return "the goal" if schema.name == GOAL_ACTION else f"action {schema.name}"


def _conjuncts(cond: Condition) -> Iterator[Condition]:
    if isinstance(cond, And):
        for p in cond.parts:
            yield from _conjuncts(p)
    else:
        yield cond


def _stream_forall(
    cond: Condition, certified: frozenset[str]
) -> tuple[tuple[str, ...], Condition, tuple[GoalAtom, ...]] | None:
    """Recognise ``(forall (vars) (imply ANTECEDENT (and CERTIFIED-ATOMS...)))``."""
    if not isinstance(cond, Forall) or not isinstance(cond.body, Imply):
        return None
    cons = list(_conjuncts(cond.body.consequent))
    atoms = [c for c in cons if isinstance(c, Atom) and c.predicate in certified]
    if not cons or len(atoms) != len(cons):
        return None
    # certified facts may restrict the antecedent as positive atoms of its conjunction (PDDLStream's
    # (imply (and (Pose ?b2 ?p2) (AtPose ?b2 ?p2)) ...)): they are matched against the node's fact
    # base, which holds the initial facts and those certified in its CG
    ante = list(_conjuncts(cond.body.antecedent))
    if any(not isinstance(a, Atom) and _predicates(a) & certified for a in ante):
        return None
    return (
        tuple(p.name for p in cond.parameters),
        cond.body.antecedent,
        tuple((c.predicate, c.args) for c in atoms),
    )


def _assume_outer(ante: Condition, variables: tuple[str, ...], stream: set[str]) -> Condition:
    """A rewritten ``(not (derived ...))``'s antecedent without the conjuncts that mention a
    stream-only parameter and no quantified variable (``(Pose ?p)`` of the placed pose): they
    are assumed to hold, so the tests are required whenever the rest matches (never fewer
    than the derived predicate needs)."""
    keep = [
        c
        for c in _conjuncts(ante)
        if not (_variables(c) & stream and not _variables(c) & set(variables))
    ]
    return And(tuple(keep))


def _variables(cond: Condition) -> set[str]:
    return node_vars(compile_condition(cond))


def _predicates(cond: Condition) -> set[str]:
    if isinstance(cond, Atom):
        return {cond.predicate}
    if isinstance(cond, Not):
        return _predicates(cond.part)
    if isinstance(cond, (And, Or)):
        out: set[str] = set()
        for p in cond.parts:
            out |= _predicates(p)
        return out
    if isinstance(cond, Imply):
        return _predicates(cond.antecedent) | _predicates(cond.consequent)
    if isinstance(cond, (Exists, Forall)):
        return _predicates(cond.body)
    return set()


def _required_facts(cond: Condition, fluent: AbstractSet[str]) -> Iterator[Fact]:
    """The ground atoms of fluent predicates that ``cond`` requires through conjunctions alone
    (an atom under a negation, disjunction, implication or quantifier is not required)."""
    if isinstance(cond, Atom):
        if cond.predicate in fluent and all(a[:1] != "?" for a in cond.args):
            yield (cond.predicate, cond.args)
    elif isinstance(cond, And):
        for p in cond.parts:
            yield from _required_facts(p, fluent)


def _constants(cond: Condition) -> Iterator[str]:
    if isinstance(cond, Atom):
        for a in cond.args:
            if a[:1] != "?":
                yield a
    elif isinstance(cond, Not):
        yield from _constants(cond.part)
    elif isinstance(cond, (And, Or)):
        for p in cond.parts:
            yield from _constants(p)
    elif isinstance(cond, Imply):
        yield from _constants(cond.antecedent)
        yield from _constants(cond.consequent)
    elif isinstance(cond, (Exists, Forall)):
        yield from _constants(cond.body)


__all__ = ["GroundAction", "SkeletonNode", "SkeletonSpace", "is_optimistic"]
