"""Typed model of PDDL domains, problems and PDDLStream stream declarations.

Paper, Section "Background: PDDL and PDDLStream": a PDDLStream domain is
(P, A, Psi): predicates, actions and streams; a problem is (I, G).  This module
is the one home of those data types.  The parser (``lazytamp.planner.pddl.parser``)
builds them from text; grounding, LAZY and the domains consume them.

Conventions
-----------
* Terms are plain strings.  A variable starts with ``?`` (``"?x"``); anything
  else is a constant / object name.  Names are lower-cased by the parser (PDDL is
  case-insensitive).
* Equality is an ``Atom`` with predicate ``"="``.
* Every node that came from text carries a ``Location`` (file, line, column,
  1-based) used for error messages.  Locations never take part in equality or
  hashing.
* Effects are normalised: nested ``forall`` / ``when`` / ``and`` are flattened into
  ``EffectLiteral`` items, each with its own universally quantified parameters and
  (possibly trivial) condition.  ``(increase (total-cost) X)`` becomes the
  action's ``cost``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

OBJECT_TYPE = "object"


@dataclass(frozen=True)
class Location:
    """A position in a source file (1-based line and column)."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


class PDDLError(Exception):
    """A user-facing error in PDDL / stream text: names file, line, column and what was expected."""

    def __init__(self, message: str, location: Location | None = None) -> None:
        self.message = message
        self.location = location
        super().__init__(f"{location}: {message}" if location else message)


# ---------------------------------------------------------------------------
# Declarations


def type_members(type_name: str) -> tuple[str, ...]:
    """The member types of a type reference: ``"(either a b)"`` -> ``("a", "b")``, ``"a"`` -> ``("a",)``.

    The parser writes a parameter typed ``(either a b)`` with the type string
    ``"(either a b)"`` (members in source order, no duplicates).
    """
    if type_name.startswith("(either "):
        return tuple(type_name[len("(either ") : -1].split())
    return (type_name,)


@dataclass(frozen=True)
class Parameter:
    """A typed variable ``?x - type`` (type ``object`` when untyped; ``"(either a b)"`` for unions,
    see ``type_members``)."""

    name: str
    type: str = OBJECT_TYPE
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class PredicateDecl:
    name: str
    parameters: tuple[Parameter, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)

    @property
    def arity(self) -> int:
        return len(self.parameters)


@dataclass(frozen=True)
class FunctionDecl:
    """A numeric function such as ``(total-cost)`` or ``(distance ?a ?b)``."""

    name: str
    parameters: tuple[Parameter, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


# ---------------------------------------------------------------------------
# Conditions (goal descriptions)


@dataclass(frozen=True)
class Atom:
    """``(predicate arg ...)``; args are variables (``?x``) or constants."""

    predicate: str
    args: tuple[str, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)

    def __str__(self) -> str:
        return f"({' '.join((self.predicate, *self.args))})"


@dataclass(frozen=True)
class Not:
    part: Condition
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class And:
    parts: tuple[Condition, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class Or:
    parts: tuple[Condition, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class Imply:
    antecedent: Condition
    consequent: Condition
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class Exists:
    parameters: tuple[Parameter, ...]
    body: Condition
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class Forall:
    parameters: tuple[Parameter, ...]
    body: Condition
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


Condition = Atom | Not | And | Or | Imply | Exists | Forall
TRUE = And(())


# ---------------------------------------------------------------------------
# Numeric expressions (action costs only: :action-costs)


@dataclass(frozen=True)
class NumericConstant:
    value: float


@dataclass(frozen=True)
class FunctionTerm:
    """``(f arg ...)`` used as a numeric value."""

    name: str
    args: tuple[str, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


NumericExpr = NumericConstant | FunctionTerm


# ---------------------------------------------------------------------------
# Actions, axioms, domain, problem


@dataclass(frozen=True)
class EffectLiteral:
    """One normalised effect: for all ``parameters``, when ``condition``, add/delete ``atom``."""

    atom: Atom
    negated: bool = False
    condition: Condition = TRUE
    parameters: tuple[Parameter, ...] = ()


@dataclass(frozen=True)
class ActionSchema:
    name: str
    parameters: tuple[Parameter, ...]
    precondition: Condition
    effects: tuple[EffectLiteral, ...]
    cost: NumericExpr | None = None
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class Axiom:
    """A derived predicate: ``(:derived (p ?x ...) condition)``."""

    predicate: str
    parameters: tuple[Parameter, ...]
    condition: Condition
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class Domain:
    name: str
    requirements: frozenset[str]
    types: dict[str, str | None]  # type -> parent type (None only for "object")
    constants: dict[str, str]  # name -> type
    predicates: dict[str, PredicateDecl]
    functions: dict[str, FunctionDecl]
    actions: tuple[ActionSchema, ...]
    axioms: tuple[Axiom, ...] = ()
    source: str = "<string>"

    def action(self, name: str) -> ActionSchema:
        for a in self.actions:
            if a.name == name:
                return a
        raise KeyError(name)

    def is_subtype(self, sub: str, sup: str) -> bool:
        """Whether type ``sub`` is ``sup`` or below it; ``sup`` may be ``(either a b ...)``."""
        targets = type_members(sup)
        t: str | None = sub
        while t is not None:
            if t in targets:
                return True
            t = self.types.get(t)
        return False

    def objects_of_type(self, objects: dict[str, str], type_name: str) -> list[str]:
        """Domain constants and ``objects`` (name -> type) whose type is below ``type_name``."""
        out = [c for c, t in self.constants.items() if self.is_subtype(t, type_name)]
        out.extend(
            o
            for o, t in objects.items()
            if o not in self.constants and self.is_subtype(t, type_name)
        )
        return out

    @property
    def derived_predicates(self) -> frozenset[str]:
        return frozenset(ax.predicate for ax in self.axioms)

    @property
    def fluent_predicates(self) -> frozenset[str]:
        """Predicates that appear in some action effect (paper: "fluent")."""
        return frozenset(e.atom.predicate for a in self.actions for e in a.effects)


@dataclass(frozen=True)
class Problem:
    name: str
    domain_name: str
    objects: dict[str, str]  # name -> type
    init: frozenset[Atom]  # ground atoms
    goal: Condition
    init_numeric: dict[tuple[str, tuple[str, ...]], float] = field(default_factory=dict)
    metric: str | None = None  # "minimize (total-cost)" when present
    source: str = "<string>"


# ---------------------------------------------------------------------------
# PDDLStream declarations (stream.pddl)


@dataclass(frozen=True)
class StreamSchema:
    """``(:stream NAME :inputs (...) :domain (and ...) :outputs (...) :certified (and ...))``.

    A stream without outputs is a test.  ``domain`` and ``certified`` are
    conjunctions of atoms over ``inputs`` (and, for certified, ``outputs``).

    A PDDLStream ``(:rule :inputs ... :domain ... :certified ...)`` is a stream with
    ``rule`` set: no outputs and no sampler, its certified facts hold wherever its domain
    does (named ``rule-<k>``, the k-th rule of the file).  ``fluents`` are the predicates
    of a ``:fluents`` field (a fluent stream: its sampler reads the state's facts on them).
    """

    name: str
    inputs: tuple[str, ...]
    domain: tuple[Atom, ...]
    outputs: tuple[str, ...]
    certified: tuple[Atom, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)
    rule: bool = False
    fluents: tuple[str, ...] = ()

    @property
    def is_test(self) -> bool:
        return not self.outputs


@dataclass(frozen=True)
class StreamFunction:
    """``(:function (Name ?x ...) (and domain ...))``: a cost function evaluated on concrete inputs."""

    head: Atom
    domain: tuple[Atom, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class StreamPredicate:
    """``(:predicate (Name ?x ...) (and domain ...))``: an external boolean test (PDDLStream)."""

    head: Atom
    domain: tuple[Atom, ...]
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class StreamOptimizer:
    """``(:optimizer NAME (:variable ...) (:constraint ...) (:objective ...))``: read (its parts
    by kind and place) so that a stream file holding one parses; LAZY refuses it when planning."""

    name: str
    parts: tuple[tuple[str, Location | None], ...]  # (":variable" / ":constraint" / ..., where)
    loc: Location | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class StreamFile:
    name: str
    streams: tuple[StreamSchema, ...]
    functions: tuple[StreamFunction, ...] = ()
    predicates: tuple[StreamPredicate, ...] = ()
    source: str = "<string>"
    optimizers: tuple[StreamOptimizer, ...] = ()

    def stream(self, name: str) -> StreamSchema:
        for s in self.streams:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def certified_predicates(self) -> frozenset[str]:
        return frozenset(a.predicate for s in self.streams for a in s.certified)
