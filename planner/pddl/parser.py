"""Parser: PDDL domains and problems, PDDLStream stream declarations -> the model
(``lazytamp.planner.pddl.model``).

Paper, Section "Background: PDDL and PDDLStream": a PDDLStream domain is
(P, A, Psi) -- predicates, actions (here also axioms for derived predicates) and
streams -- and a problem is (I, G).  This module reads the three kinds of file
(domain.pddl, problem.pddl, stream.pddl as PDDLStream writes them) into the typed
model and validates them; every error is a ``PDDLError`` naming file:line:col and
what was expected.

Supported fragment: ``:strips :typing :negative-preconditions :equality
:disjunctive-preconditions :existential-preconditions :universal-preconditions
:quantified-preconditions :conditional-effects :derived-predicates :action-costs``
(and ``:adl``, which is a union of those).  Anything else (durative actions,
numeric fluents beyond ``(increase (total-cost) ...)``) is rejected with a clear
error.

Validation performed:

* domain: requirements known and supported; types declared, no cycles; constants,
  predicates, functions, actions and axioms not declared twice; every atom in a
  precondition, effect or axiom uses a declared predicate with the right arity;
  every variable is bound by the action's parameters or an enclosing quantifier;
  every constant is declared; derived predicates are never action effects.  A function in
  ``(increase (total-cost) (f ...))`` needs no ``:functions`` declaration (PDDLStream's
  domains leave their cost functions undeclared): it is declared by its first use, and
  every use has that arity.
* problem: domain name matches; objects' types exist; init facts and goal use
  declared predicates with the right arity and known objects / constants; numeric
  init values only for declared functions.
* streams: inputs / outputs are distinct variables; ``:domain`` mentions only
  inputs, ``:certified`` only inputs and outputs; with a domain, predicates it declares
  are used with its arity and certified facts are not fluent (not in an action effect).
  As in PDDLStream, a predicate the domain does not declare (one only the streams and the
  problem use) and a ``:function`` the domain does not declare are accepted, each used
  with one arity throughout the stream file.  An ``(:optimizer ...)`` is read (its name and
  its parts' kinds and places) so that the file parses; LAZY refuses it when planning.

Several stream files (PDDLStream's ``stream_pddl`` may be a list) are parsed one by one and
joined by ``merge_streams``, which locates a stream or function declared twice and a predicate
used with two arities across the files.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

from lazytamp.planner.deadline import Poll, StopCheck
from lazytamp.planner.pddl.lexer import Node, SList, Source, Sym, read
from lazytamp.planner.pddl.model import (
    OBJECT_TYPE,
    TRUE,
    ActionSchema,
    And,
    Atom,
    Axiom,
    Condition,
    Domain,
    EffectLiteral,
    Exists,
    Forall,
    FunctionDecl,
    FunctionTerm,
    Imply,
    Location,
    Not,
    NumericConstant,
    NumericExpr,
    Or,
    Parameter,
    PDDLError,
    PredicateDecl,
    Problem,
    StreamFile,
    StreamFunction,
    StreamOptimizer,
    StreamPredicate,
    StreamSchema,
)

_T = TypeVar("_T")

__all__ = [
    "SUPPORTED_REQUIREMENTS",
    "load_domain",
    "load_problem",
    "load_streams",
    "merge_streams",
    "parse_domain",
    "parse_problem",
    "parse_streams",
]

SUPPORTED_REQUIREMENTS = frozenset(
    {
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":equality",
        ":disjunctive-preconditions",
        ":existential-preconditions",
        ":universal-preconditions",
        ":quantified-preconditions",
        ":conditional-effects",
        ":derived-predicates",
        ":action-costs",
        ":adl",
    }
)
UNSUPPORTED_REQUIREMENTS = frozenset(
    {
        ":durative-actions",
        ":duration-inequalities",
        ":continuous-effects",
        ":fluents",
        ":numeric-fluents",
        ":object-fluents",
        ":timed-initial-literals",
        ":preferences",
        ":constraints",
        ":domain-axioms",
        ":safety-constraints",
        ":expression-evaluation",
        ":open-world",
        ":true-negation",
        ":ucpop",
        ":time",
        ":timed-initial-fluents",
    }
)
_NUMERIC_COMPARISONS = frozenset({"<", ">", "<=", ">="})
_CONNECTIVES = frozenset({"and", "or", "not", "imply", "exists", "forall", "when"})
_NUMERIC_EFFECTS = frozenset({"increase", "decrease", "assign", "scale-up", "scale-down"})


def _describe(node: Node | None) -> str:
    if node is None:
        return "')'"
    if isinstance(node, SList):
        return "'('"
    return f"'{node.text}'"


class _Reader:
    """Shared helpers: locations, errors, typed lists, terms."""

    def __init__(self, text: str, file: str, should_stop: StopCheck | None = None) -> None:
        self.src = Source(text, file)
        self.should_stop = should_stop
        self.poll = Poll(should_stop, 512)  # in the loops over a file's elements

    # -- locations and errors ----------------------------------------------
    def loc(self, node: Node | int) -> Location:
        return self.src.loc(node if isinstance(node, int) else node.pos)

    def error(self, message: str, at: Node | int) -> PDDLError:
        return PDDLError(message, self.loc(at))

    # -- structure -------------------------------------------------------------
    def top(self, kind: str) -> SList:
        """The single ``(define (KIND name) ...)`` form of the file."""
        nodes = read(self.src, self.should_stop)
        if not nodes:
            raise PDDLError(
                f"unexpected end of file: expected '(define ({kind} ...) ...)'",
                self.src.end_loc(),
            )
        first = nodes[0]
        if not isinstance(first, SList):
            raise self.error(
                f"expected '(define ({kind} ...) ...)', found {_describe(first)}", first
            )
        if len(nodes) > 1:
            raise self.error(
                f"unexpected {_describe(nodes[1])} after the end of the {kind} definition", nodes[1]
            )
        items = first.items
        if not items or not isinstance(items[0], Sym) or items[0].text != "define":
            raise self.error(
                f"expected 'define', found {_describe(items[0] if items else None)}",
                items[0] if items else first.end,
            )
        return first

    def header(self, define: SList, kind: str) -> Sym:
        """Check ``(KIND name)`` after ``define`` and return the name symbol."""
        if len(define.items) < 2:
            raise self.error(f"expected '({kind} NAME)' after 'define', found ')'", define.end)
        head = define.items[1]
        if (
            not isinstance(head, SList)
            or not head.items
            or not isinstance(head.items[0], Sym)
            or head.items[0].text != kind
        ):
            found = head.items[0] if isinstance(head, SList) and head.items else head
            raise self.error(f"expected '({kind} NAME)', found {_describe(found)}", found)
        if len(head.items) < 2:
            raise self.error(f"expected a {kind} name, found ')'", head.end)
        name = self.name(head.items[1], f"a {kind} name")
        if len(head.items) > 2:
            raise self.error(
                f"expected ')' after the {kind} name, found {_describe(head.items[2])}",
                head.items[2],
            )
        return name

    def sections(self, define: SList) -> list[tuple[Sym, SList]]:
        out = []
        for node in define.items[2:]:
            if not isinstance(node, SList) or not node.items or not isinstance(node.items[0], Sym):
                what = node.items[0] if isinstance(node, SList) and node.items else node
                raise self.error(
                    f"expected a section such as '(:KEYWORD ...)', found {_describe(what)}", what
                )
            key = node.items[0]
            if not key.text.startswith(":"):
                raise self.error(
                    f"expected a section keyword starting with ':', found '{key.text}'", key
                )
            out.append((key, node))
        return out

    def headed(self, node: Node | None, expected: str, at: int) -> tuple[SList, Sym]:
        """``node`` must be a list starting with a symbol; else 'expected EXPECTED, found ...'
        (``at`` is the offset to blame when ``node`` is missing)."""
        if isinstance(node, SList) and node.items and isinstance(node.items[0], Sym):
            return node, node.items[0]
        raise self.not_headed(node, expected, at)

    def not_headed(self, node: Node | None, expected: str, at: int) -> PDDLError:
        """The error 'expected EXPECTED, found ...' of ``headed`` for ``node``."""
        bad: Node | None
        if node is None:
            bad, pos = None, at
        elif isinstance(node, Sym):
            bad, pos = node, node.pos
        elif not node.items:
            bad, pos = None, node.end
        else:
            bad, pos = node.items[0], node.items[0].pos
        return self.error(f"expected {expected}, found {_describe(bad)}", pos)

    def name(self, node: Node | None, what: str, at: int = 0) -> Sym:
        if not isinstance(node, Sym):
            raise self.error(
                f"expected {what}, found {_describe(node)}", node if node is not None else at
            )
        t = node.text
        if t.startswith("?") or t.startswith(":") or t == "-":
            raise self.error(f"expected {what}, found '{t}'", node)
        return node

    def variable(self, node: Node | None, what: str, at: int = 0) -> Sym:
        if not isinstance(node, Sym) or not node.text.startswith("?"):
            raise self.error(
                f"expected {what} (a variable like '?x'), found {_describe(node)}",
                node if node is not None else at,
            )
        if len(node.text) == 1:
            raise self.error("expected a variable name after '?'", node)
        return node

    def typed_list(
        self,
        items: list[Node],
        end: int,
        element: Callable[[Node], Sym],
        typing: Callable[[Node], str],
    ) -> list[tuple[Sym, str]]:
        """``a b - t c - (either u v) d`` -> [(a, t), (b, t), (c, (either u v)), (d, object)]."""
        out: list[tuple[Sym, str]] = []
        pending: list[Sym] = []
        i = 0
        n = len(items)
        while i < n:
            node = items[i]
            if isinstance(node, Sym) and node.text == "-":
                if not pending:
                    raise self.error("expected a name before '-'", node)
                if i + 1 >= n:
                    raise self.error("expected a type after '-', found ')'", end)
                t = typing(items[i + 1])
                out.extend((p, t) for p in pending)
                pending = []
                i += 2
                continue
            pending.append(element(node))
            i += 1
            self.poll()
        out.extend((p, OBJECT_TYPE) for p in pending)
        return out


# ---------------------------------------------------------------------------
# Domain


class _DomainParser(_Reader):
    def __init__(self, text: str, file: str, should_stop: StopCheck | None = None) -> None:
        super().__init__(text, file, should_stop)
        self.requirements: set[str] = set()
        self.types: dict[str, str | None] = {OBJECT_TYPE: None}
        self.constants: dict[str, str] = {}
        self.predicates: dict[str, PredicateDecl] = {}
        self.functions: dict[str, FunctionDecl] = {}
        self.actions: list[ActionSchema] = []
        self.axioms: list[Axiom] = []
        self.derived: set[str] = set()

    # -- entry -------------------------------------------------------------------
    def parse(self) -> Domain:
        define = self.top("domain")
        name = self.header(define, "domain")
        order = [":requirements", ":types", ":constants", ":predicates", ":functions"]
        singles: dict[str, SList] = {}
        bodies: list[tuple[Sym, SList]] = []
        for key, node in self.sections(define):
            k = key.text
            if k in order:
                if k in singles:
                    raise self.error(f"duplicate {k} section", key)
                singles[k] = node
            elif k in (":action", ":derived"):
                bodies.append((key, node))
            elif k in (":durative-action", ":process", ":event"):
                raise self.error(
                    f"unsupported section '{k}' (durative and numeric planning are not supported)",
                    key,
                )
            else:
                raise self.error(
                    f"unknown domain section '{k}' (expected one of {', '.join(order)}, :action, :derived)",
                    key,
                )
        if ":requirements" in singles:
            self.requirements = _requirements(self, singles[":requirements"])
        if ":types" in singles:
            self.parse_types(singles[":types"])
        if ":constants" in singles:
            self.parse_constants(singles[":constants"])
        if ":predicates" in singles:
            self.parse_predicates(singles[":predicates"])
        if ":functions" in singles:
            self.parse_functions(singles[":functions"])
        # Axioms first register their predicates as derived (so actions may not add them).
        for key, node in bodies:
            if key.text == ":derived":
                head = node.items[1] if len(node.items) > 1 else None
                if isinstance(head, SList) and head.items and isinstance(head.items[0], Sym):
                    self.derived.add(head.items[0].text)
        seen_actions: set[str] = set()
        for key, node in bodies:
            if key.text == ":action":
                action = self.parse_action(node)
                if action.name in seen_actions:
                    raise self.error(f"duplicate action '{action.name}'", node.items[1])
                seen_actions.add(action.name)
                self.actions.append(action)
            else:
                self.axioms.append(self.parse_axiom(node))
        return Domain(
            name=name.text,
            requirements=frozenset(self.requirements),
            types=dict(self.types),
            constants=dict(self.constants),
            predicates=dict(self.predicates),
            functions=dict(self.functions),
            actions=tuple(self.actions),
            axioms=tuple(self.axioms),
            source=self.src.file,
        )

    # -- declarations -------------------------------------------------------------
    def type_ref(self, node: Node) -> str:
        """A type used in a typed list: a declared type or ``(either t ...)``."""
        if isinstance(node, SList):
            items = node.items
            if not items or not isinstance(items[0], Sym) or items[0].text != "either":
                what = items[0] if items else None
                raise self.error(
                    f"expected a type name or '(either ...)', found {_describe(what)}",
                    what if what is not None else node.end,
                )
            members: list[str] = []
            for m in items[1:]:
                t = self.type_ref(m)
                if t.startswith("(either"):
                    raise self.error("nested 'either' types are not allowed", m)
                if t not in members:
                    members.append(t)
            if not members:
                raise self.error(
                    "expected at least one type in '(either ...)', found ')'", node.end
                )
            if len(members) == 1:
                return members[0]
            return "(either " + " ".join(members) + ")"
        sym = self.name(node, "a type name")
        if sym.text not in self.types:
            raise self.error(f"undefined type '{sym.text}'", sym)
        return sym.text

    def parse_types(self, node: SList) -> None:
        items = node.items[1:]
        declared: list[tuple[Sym, str, Node | None]] = []
        pending: list[Sym] = []
        i = 0
        while i < len(items):
            it = items[i]
            if isinstance(it, Sym) and it.text == "-":
                if not pending:
                    raise self.error("expected a type name before '-'", it)
                if i + 1 >= len(items):
                    raise self.error("expected a parent type after '-', found ')'", node.end)
                parent_node = items[i + 1]
                if isinstance(parent_node, SList):
                    raise self.error(
                        "'either' is not allowed as a parent type in :types", parent_node
                    )
                parent_sym = self.name(parent_node, "a parent type name")
                declared.extend((p, parent_sym.text, parent_sym) for p in pending)
                pending = []
                i += 2
                continue
            pending.append(self.name(it, "a type name"))
            i += 1
        declared.extend((p, OBJECT_TYPE, None) for p in pending)
        explicit: dict[str, str] = {}
        for sym, parent, _ in declared:
            t = sym.text
            if t == OBJECT_TYPE:
                if parent != OBJECT_TYPE:
                    raise self.error("type 'object' cannot have a parent type", sym)
                continue
            if t in ("either", "number"):
                raise self.error(f"'{t}' cannot be declared as a type", sym)
            if t in explicit and explicit[t] != parent:
                raise self.error(
                    f"type '{t}' declared twice with different parents ('{explicit[t]}' and '{parent}')",
                    sym,
                )
            explicit[t] = parent
        # Parents that are never declared themselves are implicitly subtypes of object.
        for _sym, parent, _ in declared:
            if parent not in explicit and parent != OBJECT_TYPE:
                explicit[parent] = OBJECT_TYPE
        for t, p in explicit.items():
            self.types[t] = p
        # Cycle check.
        for sym, _, _ in declared:
            seen = {sym.text}
            up = self.types.get(sym.text)
            while up is not None:
                if up in seen:
                    raise self.error(f"cyclic type hierarchy through '{sym.text}'", sym)
                seen.add(up)
                up = self.types.get(up)

    def parse_constants(self, node: SList) -> None:
        for sym, t in self.typed_list(
            node.items[1:], node.end, lambda n: self.name(n, "a constant name"), self.object_type
        ):
            if sym.text in self.constants:
                raise self.error(f"duplicate constant '{sym.text}'", sym)
            self.constants[sym.text] = t

    def object_type(self, node: Node) -> str:
        if isinstance(node, SList):
            raise self.error("'either' types are only allowed for parameters", node)
        return self.type_ref(node)

    def parameters(self, node: Node | None, what: str, at: int) -> tuple[Parameter, ...]:
        if not isinstance(node, SList):
            raise self.error(
                f"expected a parameter list '(?x - type ...)' for {what}, found {_describe(node)}",
                node if node is not None else at,
            )
        params: list[Parameter] = []
        seen: set[str] = set()
        for sym, t in self.typed_list(
            node.items, node.end, lambda n: self.variable(n, "a parameter"), self.type_ref
        ):
            if sym.text in seen:
                raise self.error(f"duplicate parameter {sym.text} in {what}", sym)
            seen.add(sym.text)
            params.append(Parameter(sym.text, t, self.loc(sym)))
        return tuple(params)

    def parse_predicates(self, node: SList) -> None:
        for decl in node.items[1:]:
            if not isinstance(decl, SList) or not decl.items:
                raise self.not_headed(decl, "a predicate declaration '(name ?x ...)'", node.end)
            name = self.name(decl.items[0], "a predicate name")
            if name.text in _CONNECTIVES or name.text == "=":
                raise self.error(f"'{name.text}' cannot be declared as a predicate", name)
            if name.text in self.predicates:
                raise self.error(f"duplicate predicate '{name.text}'", name)
            holder = SList(decl.pos)
            holder.items = decl.items[1:]
            holder.end = decl.end
            params = self.parameters(holder, f"predicate '{name.text}'", decl.end)
            self.predicates[name.text] = PredicateDecl(name.text, params, self.loc(name))

    def parse_functions(self, node: SList) -> None:
        items = node.items[1:]
        i = 0
        while i < len(items):
            decl = items[i]
            if not isinstance(decl, SList) or not decl.items:
                raise self.not_headed(decl, "a function declaration '(name ?x ...)'", node.end)
            name = self.name(decl.items[0], "a function name")
            if name.text in self.functions:
                raise self.error(f"duplicate function '{name.text}'", name)
            holder = SList(decl.pos)
            holder.items = decl.items[1:]
            holder.end = decl.end
            params = self.parameters(holder, f"function '{name.text}'", decl.end)
            self.functions[name.text] = FunctionDecl(name.text, params, self.loc(name))
            i += 1
            dash = items[i] if i < len(items) else None
            if isinstance(dash, Sym) and dash.text == "-":
                if i + 1 >= len(items):
                    raise self.error("expected 'number' after '-', found ')'", node.end)
                t = items[i + 1]
                if not isinstance(t, Sym) or t.text != "number":
                    raise self.error(
                        f"unsupported function type {_describe(t)} (only 'number' is supported)", t
                    )
                i += 2

    # -- actions and axioms -------------------------------------------------------
    def parse_action(self, node: SList) -> ActionSchema:
        items = node.items
        name = self.name(items[1] if len(items) > 1 else None, "an action name", node.end)
        what = f"action '{name.text}'"
        fields: dict[str, Node] = {}
        i = 2
        while i < len(items):
            key = items[i]
            if not isinstance(key, Sym) or not key.text.startswith(":"):
                raise self.error(
                    f"expected ':parameters', ':precondition' or ':effect' in {what}, found {_describe(key)}",
                    key,
                )
            if key.text not in (":parameters", ":precondition", ":effect"):
                raise self.error(
                    f"unknown action field '{key.text}' in {what} (expected ':parameters', ':precondition' or ':effect')",
                    key,
                )
            if key.text in fields:
                raise self.error(f"duplicate '{key.text}' in {what}", key)
            if i + 1 >= len(items):
                raise self.error(f"expected a value after '{key.text}', found ')'", node.end)
            fields[key.text] = items[i + 1]
            i += 2
        params = (
            self.parameters(fields[":parameters"], what, node.end)
            if ":parameters" in fields
            else ()
        )
        scope = {p.name: p for p in params}
        pre = (
            self.condition(fields[":precondition"], scope, what)
            if ":precondition" in fields
            else TRUE
        )
        effects: list[EffectLiteral] = []
        cost: list[tuple[NumericExpr, Node]] = []
        if ":effect" in fields:
            self.effect(fields[":effect"], scope, what, (), [], effects, cost, True)
        return ActionSchema(
            name=name.text,
            parameters=params,
            precondition=pre,
            effects=tuple(effects),
            cost=cost[0][0] if cost else None,
            loc=self.loc(name),
        )

    def parse_axiom(self, node: SList) -> Axiom:
        items = node.items
        if len(items) < 2:
            raise self.error("expected '(predicate ?x ...)' after ':derived', found ')'", node.end)
        head = items[1]
        if not isinstance(head, SList) or not head.items:
            raise self.not_headed(head, "'(predicate ?x ...)' after ':derived'", node.end)
        pname = self.name(head.items[0], "a derived predicate name")
        decl = self.predicates.get(pname.text)
        holder = SList(head.pos)
        holder.items = head.items[1:]
        holder.end = head.end
        what = f"derived predicate '{pname.text}'"
        params = self.parameters(holder, what, head.end)
        if decl is None:
            raise self.error(
                f"unknown predicate '{pname.text}' (arity {len(params)}) in :derived; declare it in :predicates",
                pname,
            )
        if len(params) != decl.arity:
            raise self.error(
                f"predicate '{pname.text}' has arity {decl.arity} but :derived gives {len(params)} parameters",
                pname,
            )
        # Untyped head parameters take the declared types.
        params = tuple(
            p if p.type != OBJECT_TYPE else Parameter(p.name, d.type, p.loc)
            for p, d in zip(params, decl.parameters, strict=True)
        )
        if len(items) < 3:
            raise self.error(f"expected a condition for {what}, found ')'", node.end)
        if len(items) > 3:
            raise self.error(
                f"expected ')' after the condition of {what}, found {_describe(items[3])}", items[3]
            )
        cond = self.condition(items[2], {p.name: p for p in params}, what)
        return Axiom(pname.text, params, cond, self.loc(pname))

    # -- conditions ----------------------------------------------------------------
    def term(self, node: Node, scope: dict[str, Parameter], what: str) -> str:
        if not isinstance(node, Sym):
            raise self.error(f"expected a variable or constant in {what}, found '('", node)
        t = node.text
        if t.startswith("?"):
            if t not in scope:
                raise self.error(f"unbound variable {t} in {what}", node)
            return t
        if t not in self.constants:
            raise self.unknown_constant(node, what)
        return t

    def unknown_constant(self, node: Sym, what: str) -> PDDLError:
        return self.error(f"unknown constant '{node.text}' in {what}", node)

    def atom(self, node: SList, scope: dict[str, Parameter], what: str) -> Atom:
        head = node.items[0]
        assert isinstance(head, Sym)
        name = head.text
        args = tuple(self.term(a, scope, what) for a in node.items[1:])
        if name == "=":
            if len(args) != 2:
                raise self.error(f"'=' takes 2 arguments, found {len(args)} in {what}", head)
        else:
            decl = self.predicates.get(name)
            if decl is None:
                raise self.error(f"unknown predicate '{name}' (arity {len(args)}) in {what}", head)
            if decl.arity != len(args):
                raise self.error(
                    f"predicate '{name}' has arity {decl.arity} but is used with {len(args)} arguments in {what}",
                    head,
                )
        return Atom(name, args, self.loc(node))

    def quantified(
        self, node: SList, kw: str, scope: dict[str, Parameter], what: str
    ) -> tuple[tuple[Parameter, ...], dict[str, Parameter], Node]:
        """``(kw (?x - type ...) BODY)``: the parameters, the scope with them, the body."""
        items = node.items
        if len(items) < 3:
            raise self.error(f"expected '({kw} (?x - type ...) BODY)', found ')'", node.end)
        if len(items) > 3:
            raise self.error(
                f"expected ')' after the body of '{kw}', found {_describe(items[3])}", items[3]
            )
        params = self.parameters(items[1], f"'{kw}' in {what}", node.end)
        inner = dict(scope)
        inner.update((p.name, p) for p in params)
        return params, inner, items[2]

    def condition(self, node: Node, scope: dict[str, Parameter], what: str) -> Condition:
        self.poll()
        if not isinstance(node, SList):
            raise self.error(
                f"expected a condition '(...)' in {what}, found {_describe(node)}", node
            )
        items = node.items
        if not items:
            return TRUE
        head = items[0]
        if not isinstance(head, Sym):
            raise self.error(f"expected a predicate or connective in {what}, found '('", head)
        kw = head.text
        loc = self.loc(node)
        if kw == "and":
            return And(tuple(self.condition(c, scope, what) for c in items[1:]), loc)
        if kw == "or":
            return Or(tuple(self.condition(c, scope, what) for c in items[1:]), loc)
        if kw == "not":
            if len(items) != 2:
                raise self.error(
                    f"'not' takes exactly one condition, found {len(items) - 1} in {what}", head
                )
            return Not(self.condition(items[1], scope, what), loc)
        if kw == "imply":
            if len(items) != 3:
                raise self.error(
                    f"'imply' takes exactly two conditions, found {len(items) - 1} in {what}", head
                )
            return Imply(
                self.condition(items[1], scope, what), self.condition(items[2], scope, what), loc
            )
        if kw in ("exists", "forall"):
            params, inner, body = self.quantified(node, kw, scope, what)
            cls = Exists if kw == "exists" else Forall
            return cls(params, self.condition(body, inner, what), loc)
        if kw == "when":
            raise self.error(f"'when' is an effect, not a condition (in {what})", head)
        if kw in _NUMERIC_COMPARISONS or (
            kw == "=" and any(isinstance(a, SList) for a in items[1:])
        ):
            raise self.error(
                f"numeric conditions are not supported (found '{kw}' in {what}); only :action-costs",
                head,
            )
        if kw.startswith("?") or kw.startswith(":"):
            raise self.error(f"expected a predicate name in {what}, found '{kw}'", head)
        return self.atom(node, scope, what)

    # -- effects -------------------------------------------------------------------
    def effect(
        self,
        node: Node,
        scope: dict[str, Parameter],
        what: str,
        params: tuple[Parameter, ...],
        conds: list[Condition],
        out: list[EffectLiteral],
        cost: list[tuple[NumericExpr, Node]],
        top: bool,
    ) -> None:
        if not isinstance(node, SList):
            raise self.error(f"expected an effect '(...)' in {what}, found {_describe(node)}", node)
        items = node.items
        if not items:
            return
        head = items[0]
        if not isinstance(head, Sym):
            raise self.error(f"expected a predicate or effect keyword in {what}, found '('", head)
        kw = head.text
        if kw == "and":
            for c in items[1:]:
                self.effect(c, scope, what, params, conds, out, cost, top)
            return
        if kw == "forall":
            qparams, inner, body = self.quantified(node, kw, scope, what)
            for p in qparams:
                if p.name in scope:
                    raise self.error(
                        f"variable {p.name} of 'forall' is already bound in {what}", node.items[1]
                    )
            self.effect(body, inner, what, params + qparams, conds, out, cost, False)
            return
        if kw == "when":
            if len(items) != 3:
                raise self.error(
                    f"expected '(when CONDITION EFFECT)' in {what}, found {len(items) - 1} arguments",
                    head,
                )
            cond = self.condition(items[1], scope, what)
            self.effect(items[2], scope, what, params, conds + [cond], out, cost, False)
            return
        if kw in _NUMERIC_EFFECTS:
            self.cost_effect(node, scope, what, cost, top)
            return
        negated = False
        target = node
        if kw == "not":
            if len(items) != 2:
                raise self.error(
                    f"'not' takes exactly one atom, found {len(items) - 1} in {what}", head
                )
            target, _ = self.headed(
                items[1], f"an atom after 'not' in an effect of {what}", node.end
            )
            negated = True
        thead = target.items[0]
        assert isinstance(thead, Sym)
        if thead.text in _CONNECTIVES:
            raise self.error(
                f"'{thead.text}' is not allowed inside 'not' in an effect of {what}", thead
            )
        if thead.text == "=":
            raise self.error(f"equality cannot be an effect (in {what})", thead)
        if thead.text.startswith("?") or thead.text.startswith(":"):
            raise self.error(f"expected a predicate name in {what}, found '{thead.text}'", thead)
        atom = self.atom(target, scope, what)
        if atom.predicate in self.derived:
            raise self.error(
                f"derived predicate '{atom.predicate}' cannot be an effect of {what}", thead
            )
        if not conds:
            condition: Condition = TRUE
        elif len(conds) == 1:
            condition = conds[0]
        else:
            condition = And(tuple(conds))
        out.append(EffectLiteral(atom, negated, condition, params))

    def cost_effect(
        self,
        node: SList,
        scope: dict[str, Parameter],
        what: str,
        cost: list[tuple[NumericExpr, Node]],
        top: bool,
    ) -> None:
        items = node.items
        head = items[0]
        assert isinstance(head, Sym)
        target = items[1] if len(items) > 1 else None
        is_total = (
            isinstance(target, SList)
            and len(target.items) == 1
            and isinstance(target.items[0], Sym)
            and target.items[0].text == "total-cost"
        )
        if head.text != "increase" or not is_total:
            raise self.error(
                f"numeric effect '{head.text}' is not supported; only '(increase (total-cost) ...)' (:action-costs)",
                head,
            )
        assert isinstance(target, SList)  # is_total
        if len(items) != 3:
            raise self.error(
                f"expected '(increase (total-cost) VALUE)' in {what}, found {len(items) - 1} arguments",
                head,
            )
        if not top:
            raise self.error(
                f"'(increase (total-cost) ...)' must not be inside 'when' or 'forall' (in {what})",
                head,
            )
        if "total-cost" not in self.functions:
            # PDDLStream's domains use (total-cost) without declaring it (Fast Downward
            # accepts that); declare it implicitly.
            self.functions["total-cost"] = FunctionDecl("total-cost", (), self.loc(target))
        if cost:
            raise self.error(f"more than one '(increase (total-cost) ...)' in {what}", head)
        value = items[2]
        expr: NumericExpr
        if isinstance(value, Sym):
            try:
                v = float(value.text)
            except ValueError:
                raise self.error(
                    f"expected a number or '(function ...)' as the cost in {what}, found '{value.text}'",
                    value,
                ) from None
            if not math.isfinite(v) or v < 0:
                raise self.error(
                    f"action cost must be a non-negative number, found '{value.text}'", value
                )
            expr = NumericConstant(v)
        else:
            if not value.items or not isinstance(value.items[0], Sym):
                raise self.error(f"expected a function term '(f ...)' as the cost in {what}", value)
            fname = value.items[0]
            decl = self.functions.get(fname.text)
            args = tuple(self.term(a, scope, what) for a in value.items[1:])
            if decl is None and fname.text != "total-cost":
                # PDDLStream's domains use cost functions (evaluated by the stream file's
                # :function) without declaring them in :functions: declare it implicitly, with
                # the arity of this first use
                decl = self.functions[fname.text] = FunctionDecl(
                    fname.text,
                    tuple(Parameter(f"?x{i}") for i in range(len(args))),
                    self.loc(fname),
                )
            assert decl is not None  # (total-cost) was declared above
            if fname.text == "total-cost":
                raise self.error(f"'total-cost' cannot be used as an action cost in {what}", fname)
            if len(decl.parameters) != len(args):
                raise self.error(
                    f"function '{fname.text}' has arity {len(decl.parameters)} but is used with {len(args)} arguments in {what}",
                    fname,
                )
            expr = FunctionTerm(fname.text, args, self.loc(value))
        cost.append((expr, node))


def _requirements(reader: _Reader, node: SList) -> set[str]:
    reqs: set[str] = set()
    for r in node.items[1:]:
        if not isinstance(r, Sym) or not r.text.startswith(":"):
            raise reader.error(
                f"expected a requirement like ':strips', found {_describe(r if isinstance(r, Sym) else None)}",
                r,
            )
        if r.text in UNSUPPORTED_REQUIREMENTS:
            raise reader.error(
                f"unsupported requirement '{r.text}' (supported: {' '.join(sorted(SUPPORTED_REQUIREMENTS))})",
                r,
            )
        if r.text not in SUPPORTED_REQUIREMENTS:
            raise reader.error(f"unknown requirement '{r.text}'", r)
        reqs.add(r.text)
    return reqs


# ---------------------------------------------------------------------------
# Problem


class _ProblemParser(_DomainParser):
    """Reuses the domain parser's condition code with the objects as constants."""

    def __init__(
        self, text: str, file: str, domain: Domain | None, should_stop: StopCheck | None = None
    ) -> None:
        super().__init__(text, file, should_stop)
        self.domain = domain
        if domain is not None:
            self.types = dict(domain.types)
            self.constants = dict(domain.constants)
            self.predicates = dict(domain.predicates)
            self.functions = dict(domain.functions)
            self.derived = set(domain.derived_predicates)

    def unknown_constant(self, node: Sym, what: str) -> PDDLError:
        return self.error(f"problem refers to unknown object '{node.text}' in {what}", node)

    def type_ref(self, node: Node) -> str:
        if self.domain is None and isinstance(node, Sym) and not node.text.startswith(("?", ":")):
            self.types.setdefault(node.text, OBJECT_TYPE)
        return super().type_ref(node)

    def parse_problem(self) -> Problem:
        define = self.top("problem")
        name = self.header(define, "problem")
        domain_name: str | None = None
        objects: dict[str, str] = {}
        init: set[Atom] = set()
        numeric: dict[tuple[str, tuple[str, ...]], float] = {}
        goal: Condition | None = None
        metric: str | None = None
        seen: set[str] = set()
        secs = self.sections(define)
        for key, node in secs:
            k = key.text
            if k in seen:
                raise self.error(f"duplicate {k} section", key)
            seen.add(k)
            if k == ":domain":
                if len(node.items) != 2:
                    raise self.error(
                        "expected '(:domain NAME)'",
                        node.items[2] if len(node.items) > 2 else node.end,
                    )
                dn = self.name(node.items[1], "a domain name")
                domain_name = dn.text
                if self.domain is not None and dn.text != self.domain.name:
                    raise self.error(
                        f"problem is for domain '{dn.text}' but the domain is '{self.domain.name}'",
                        dn,
                    )
            elif k == ":requirements":
                _requirements(self, node)
            elif k == ":objects":
                if ":init" in seen or ":goal" in seen:
                    raise self.error(":objects must come before :init and :goal", key)
                for sym, t in self.typed_list(
                    node.items[1:],
                    node.end,
                    lambda n: self.name(n, "an object name"),
                    self.object_type,
                ):
                    if sym.text in objects:
                        raise self.error(f"duplicate object '{sym.text}'", sym)
                    if sym.text in self.constants and self.constants[sym.text] != t:
                        raise self.error(
                            f"object '{sym.text}' is already a domain constant of type '{self.constants[sym.text]}'",
                            sym,
                        )
                    objects[sym.text] = t
                self.constants.update(objects)
            elif k == ":init":
                self.parse_init(node, init, numeric)
            elif k == ":goal":
                if len(node.items) != 2:
                    raise self.error(
                        "expected exactly one goal condition in :goal",
                        node.items[2] if len(node.items) > 2 else node.end,
                    )
                goal = self.condition(node.items[1], {}, "the goal")
            elif k == ":metric":
                metric = self.parse_metric(node)
            else:
                raise self.error(
                    f"unknown problem section '{k}' (expected :domain, :requirements, :objects, :init, :goal or :metric)",
                    key,
                )
        if domain_name is None:
            raise self.error("expected a '(:domain NAME)' section", define.items[1])
        if goal is None:
            raise self.error("expected a '(:goal ...)' section", define.end)
        return Problem(
            name=name.text,
            domain_name=domain_name,
            objects=objects,
            init=frozenset(init),
            goal=goal,
            init_numeric=numeric,
            metric=metric,
            source=self.src.file,
        )

    def parse_init(
        self, node: SList, init: set[Atom], numeric: dict[tuple[str, tuple[str, ...]], float]
    ) -> None:
        what = ":init"
        known_preds = self.domain is not None
        preds = self.predicates
        objects = self.constants
        derived = self.derived
        loc = self.src.loc
        poll = self.poll
        for fact in node.items[1:]:
            poll()
            # Fast path for the common case: a declared, non-derived predicate over known
            # objects with the right arity.  Anything else takes the checked path below.
            if known_preds and type(fact) is SList:
                fitems = fact.items
                if fitems and type(fitems[0]) is Sym:
                    decl = preds.get(fitems[0].text)
                    if (
                        decl is not None
                        and decl.arity == len(fitems) - 1
                        and decl.name not in derived
                    ):
                        args = [a.text for a in fitems[1:] if type(a) is Sym and a.text in objects]
                        if len(args) == decl.arity:
                            init.add(Atom(decl.name, tuple(args), loc(fact.pos)))
                            continue
            fact, head = self.headed(fact, "a ground fact '(predicate obj ...)' in :init", node.end)
            kw = head.text
            if kw == "=":
                self.numeric_init(fact, numeric)
                continue
            if kw == "not":
                # Closed-world assumption: negative initial literals carry no information.
                if len(fact.items) != 2 or not isinstance(fact.items[1], SList):
                    raise self.error("expected '(not (predicate obj ...))' in :init", head)
                inner = fact.items[1]
                if not inner.items or not isinstance(inner.items[0], Sym):
                    raise self.error("expected a fact after 'not' in :init", inner)
                self.ground_atom(inner, what, known_preds)
                continue
            if kw in _CONNECTIVES or kw.startswith(("?", ":")):
                raise self.error(f"expected a ground fact in :init, found '{kw}'", head)
            atom = self.ground_atom(fact, what, known_preds)
            if atom.predicate in self.derived:
                raise self.error(
                    f"derived predicate '{atom.predicate}' cannot appear in :init", head
                )
            init.add(atom)

    def ground_atom(self, fact: SList, what: str, known_preds: bool) -> Atom:
        if known_preds:
            return self.atom(fact, {}, what)
        head = fact.items[0]
        assert isinstance(head, Sym)
        args = []
        for a in fact.items[1:]:
            if not isinstance(a, Sym) or a.text.startswith("?"):
                raise self.error(f"expected an object name in {what}, found {_describe(a)}", a)
            args.append(a.text)
        return Atom(head.text, tuple(args), self.loc(fact))

    def atom(self, node: SList, scope: dict[str, Parameter], what: str) -> Atom:
        if self.domain is None:
            head = node.items[0]
            assert isinstance(head, Sym)
            args = tuple(self.term(a, scope, what) for a in node.items[1:])
            return Atom(head.text, args, self.loc(node))
        return super().atom(node, scope, what)

    def term(self, node: Node, scope: dict[str, Parameter], what: str) -> str:
        if self.domain is None and isinstance(node, Sym) and not node.text.startswith("?"):
            # Without the domain its constants are unknown: accept any name.
            return node.text
        return super().term(node, scope, what)

    def numeric_init(self, fact: SList, numeric: dict[tuple[str, tuple[str, ...]], float]) -> None:
        items = fact.items
        if len(items) != 3 or not isinstance(items[1], SList) or not isinstance(items[2], Sym):
            raise self.error("expected '(= (function obj ...) NUMBER)' in :init", items[0])
        head = items[1]
        if not head.items or not isinstance(head.items[0], Sym):
            raise self.error("expected a function name in :init", head)
        fname = head.items[0]
        args = tuple(self.term(a, {}, ":init") for a in head.items[1:])
        if self.domain is not None:
            decl = self.functions.get(fname.text)
            if decl is None:
                raise self.error(
                    f"unknown function '{fname.text}' (arity {len(args)}) in :init", fname
                )
            if len(decl.parameters) != len(args):
                raise self.error(
                    f"function '{fname.text}' has arity {len(decl.parameters)} but is used with {len(args)} arguments in :init",
                    fname,
                )
        try:
            value = float(items[2].text)
        except ValueError:
            raise self.error(f"expected a number, found '{items[2].text}'", items[2]) from None
        key = (fname.text, args)
        if key in numeric:
            raise self.error(
                f"duplicate value for ({' '.join((fname.text, *args))}) in :init", fname
            )
        numeric[key] = value

    def parse_metric(self, node: SList) -> str:
        items = node.items
        if len(items) < 2 or not isinstance(items[1], Sym):
            raise self.error(
                "expected 'minimize' after ':metric'", items[1] if len(items) > 1 else node.end
            )
        if items[1].text != "minimize":
            raise self.error(
                f"unsupported metric direction '{items[1].text}' (only 'minimize')", items[1]
            )
        if (
            len(items) != 3
            or not isinstance(items[2], SList)
            or len(items[2].items) != 1
            or not isinstance(items[2].items[0], Sym)
            or items[2].items[0].text != "total-cost"
        ):
            at = items[2] if len(items) > 2 else node.end
            raise self.error("unsupported metric: only '(:metric minimize (total-cost))'", at)
        return "minimize (total-cost)"


# ---------------------------------------------------------------------------
# Streams (PDDLStream)


class _StreamParser(_Reader):
    def __init__(
        self, text: str, file: str, domain: Domain | None, should_stop: StopCheck | None = None
    ) -> None:
        super().__init__(text, file, should_stop)
        self.domain = domain
        self.fluent = domain.fluent_predicates if domain is not None else frozenset()
        # predicates the domain does not declare, used by the streams only: name -> arity, where
        self.stream_predicates: dict[str, tuple[int, Location]] = {}
        # :function heads the domain does not declare: name -> arity, where
        self.stream_functions: dict[str, tuple[int, Location]] = {}

    def stream_only(self, pred: str, arity: int, at: Sym, what: str) -> None:
        """A predicate the domain does not declare (PDDLStream lets streams use their own, e.g.
        a :domain fact only the problem states): every use in the stream file has one arity."""
        self.consistent(self.stream_predicates, "predicate", pred, arity, at, what)

    def consistent(
        self,
        seen: dict[str, tuple[int, Location]],
        kind: str,
        name: str,
        arity: int,
        at: Sym,
        what: str,
    ) -> None:
        first = seen.get(name)
        if first is None:
            seen[name] = (arity, self.loc(at))
        elif first[0] != arity:
            raise self.error(
                f"{kind} '{name}' is used with {arity} arguments in {what} but with {first[0]}"
                f" at {first[1]} (it is not declared in the domain)",
                at,
            )

    def parse(self) -> StreamFile:
        define = self.top("stream")
        name = self.header(define, "stream")
        streams: list[StreamSchema] = []
        functions: list[StreamFunction] = []
        predicates: list[StreamPredicate] = []
        optimizers: list[StreamOptimizer] = []
        names: set[str] = set()
        for key, node in self.sections(define):
            k = key.text
            if k in (":stream", ":rule"):
                s = self.stream(node, rules=sum(1 for x in streams if x.rule))
                if s.name in names:
                    raise self.error(f"duplicate stream '{s.name}'", node.items[1])
                names.add(s.name)
                streams.append(s)
            elif k == ":function":
                head, dom = self.external(node, "function")
                functions.append(StreamFunction(head, dom, self.loc(node)))
            elif k == ":predicate":
                head, dom = self.external(node, "predicate")
                predicates.append(StreamPredicate(head, dom, self.loc(node)))
            elif k == ":optimizer":
                optimizers.append(self.optimizer(node))
            elif k in (":wild-stream", ":wild"):
                raise self.error(f"unsupported stream declaration '{k}'", key)
            else:
                raise self.error(
                    f"unknown stream declaration '{k}' (expected :stream, :rule, :function or :predicate)",
                    key,
                )
        return StreamFile(
            name=name.text,
            streams=tuple(streams),
            functions=tuple(functions),
            predicates=tuple(predicates),
            source=self.src.file,
            optimizers=tuple(optimizers),
        )

    def optimizer(self, node: SList) -> StreamOptimizer:
        """``(:optimizer NAME (:variable ...) (:constraint ...) (:objective ...) ...)``: its name
        and parts by kind (PDDLStream's fields, not validated further: LAZY does not plan with
        optimizers)."""
        items = node.items
        name = self.name(items[1] if len(items) > 1 else None, "an optimizer name", node.end)
        parts: list[tuple[str, Location | None]] = []
        for part in items[2:]:
            kinds = (":variable", ":constraint", ":objective")
            if not (
                isinstance(part, SList)
                and part.items
                and isinstance(part.items[0], Sym)
                and part.items[0].text in kinds
            ):
                raise self.error(
                    f"expected one of {', '.join(f'({k} ...)' for k in kinds)} in optimizer "
                    f"'{name.text}', found {_describe(part)}",
                    part,
                )
            head = part.items[0]
            assert isinstance(head, Sym)
            parts.append((head.text, self.loc(part)))
        return StreamOptimizer(name.text, tuple(parts), self.loc(node))

    def var_list(self, node: Node, what: str, at: int) -> list[Sym]:
        if not isinstance(node, SList):
            raise self.error(
                f"expected a variable list '(?x ...)' for {what}, found {_describe(node)}",
                node if node is not None else at,
            )
        out = []
        for v in node.items:
            if isinstance(v, Sym) and v.text == "-":
                raise self.error(f"stream variables are untyped; unexpected '-' in {what}", v)
            out.append(self.variable(v, f"a variable in {what}"))
        return out

    def facts(
        self, node: Node, what: str, allowed: dict[str, str], check_fluent: bool
    ) -> tuple[Atom, ...]:
        """``(and (P ?a) ...)``, ``(and)``, ``()`` or a single fact ``(P ?a)``."""
        if not isinstance(node, SList):
            raise self.error(
                f"expected '(and FACT ...)' or a fact for {what}, found {_describe(node)}", node
            )
        if not node.items:
            return ()
        head = node.items[0]
        if isinstance(head, Sym) and head.text == "and":
            return tuple(self.fact(f, what, allowed, check_fluent) for f in node.items[1:])
        return (self.fact(node, what, allowed, check_fluent),)

    def fact(self, node: Node, what: str, allowed: dict[str, str], check_fluent: bool) -> Atom:
        node, head = self.headed(node, f"a fact '(predicate ?x ...)' in {what}", 0)
        pred = head.text
        if pred in _CONNECTIVES or pred.startswith(("?", ":")) or pred == "=":
            raise self.error(
                f"expected a fact '(predicate ?x ...)' in {what}, found '{pred}'", head
            )
        args: list[str] = []
        for a in node.items[1:]:
            if not isinstance(a, Sym):
                raise self.error(f"expected a variable or constant in {what}, found '('", a)
            t = a.text
            if t.startswith("?"):
                if t not in allowed:
                    raise self.error(f"variable {t} in {what} is not {allowed_text(allowed)}", a)
            elif self.domain is not None and t not in self.domain.constants:
                raise self.error(f"unknown constant '{t}' in {what}", a)
            args.append(t)
        if self.domain is not None:
            decl = self.domain.predicates.get(pred)
            if decl is None:
                self.stream_only(pred, len(args), head, what)
            elif decl.arity != len(args):
                raise self.error(
                    f"predicate '{pred}' has arity {decl.arity} but is used with {len(args)} arguments in {what}",
                    head,
                )
            if check_fluent and pred in self.fluent:
                raise self.error(
                    f"certified fact on fluent predicate '{pred}' (it is an effect of some action) in {what}",
                    head,
                )
        return Atom(pred, tuple(args), self.loc(node))

    def stream(self, node: SList, rules: int = 0) -> StreamSchema:
        """A ``(:stream NAME field ...)``, or a ``(:rule field ...)`` (``rules``: how many rules
        came before it)."""
        items = node.items
        head = items[0]
        rule = isinstance(head, Sym) and head.text == ":rule"
        if rule:
            sname = Sym(f"rule-{rules + 1}", head.pos)
            what = f"rule {rules + 1} (:rule)"
            i = 1
            keys: tuple[str, ...] = (":inputs", ":domain", ":certified")
        else:
            sname = self.name(items[1] if len(items) > 1 else None, "a stream name", node.end)
            what = f"stream '{sname.text}'"
            i = 2
            keys = (":inputs", ":domain", ":outputs", ":certified", ":fluents")
        fields: dict[str, tuple[Sym, Node]] = {}
        while i < len(items):
            key = items[i]
            if not isinstance(key, Sym) or not key.text.startswith(":"):
                raise self.error(
                    f"expected one of {', '.join(keys)} in {what}, found {_describe(key)}", key
                )
            if key.text not in keys:
                raise self.error(
                    f"unknown stream field '{key.text}' in {what} (expected one of {', '.join(keys)})",
                    key,
                )
            if key.text in fields:
                raise self.error(f"duplicate '{key.text}' in {what}", key)
            if i + 1 >= len(items):
                raise self.error(f"expected a value after '{key.text}', found ')'", node.end)
            fields[key.text] = (key, items[i + 1])
            i += 2
        inputs = (
            self.var_list(fields[":inputs"][1], f":inputs of {what}", node.end)
            if ":inputs" in fields
            else []
        )
        outputs = (
            self.var_list(fields[":outputs"][1], f":outputs of {what}", node.end)
            if ":outputs" in fields
            else []
        )
        seen_in: dict[str, str] = {}
        for v in inputs:
            if v.text in seen_in:
                raise self.error(f"duplicate input {v.text} in {what}", v)
            seen_in[v.text] = "input"
        both = dict(seen_in)
        for v in outputs:
            if v.text in seen_in:
                raise self.error(f"output {v.text} of {what} is also an input", v)
            if v.text in both:
                raise self.error(f"duplicate output {v.text} in {what}", v)
            both[v.text] = "output"
        domain = (
            self.facts(fields[":domain"][1], f":domain of {what}", seen_in, False)
            if ":domain" in fields
            else ()
        )
        certified = (
            self.facts(fields[":certified"][1], f":certified of {what}", both, True)
            if ":certified" in fields
            else ()
        )
        fluents = self.fluent_list(fields[":fluents"][1], what) if ":fluents" in fields else ()
        return StreamSchema(
            name=sname.text,
            inputs=tuple(v.text for v in inputs),
            domain=domain,
            outputs=tuple(v.text for v in outputs),
            certified=certified,
            loc=self.loc(sname),
            rule=rule,
            fluents=fluents,
        )

    def fluent_list(self, node: Node, what: str) -> tuple[str, ...]:
        """``:fluents (P ...)``: predicate names, each a fluent of the domain when it has one."""
        if not isinstance(node, SList):
            raise self.error(
                f"expected a predicate list '(P ...)' for :fluents of {what}, found "
                f"{_describe(node)}",
                node,
            )
        out = []
        for p in node.items:
            name = self.name(p, f"a predicate in :fluents of {what}")
            if self.domain is not None and name.text not in self.domain.predicates:
                raise self.error(f"unknown predicate '{name.text}' in :fluents of {what}", name)
            out.append(name.text)
        return tuple(out)

    def external(self, node: SList, kind: str) -> tuple[Atom, tuple[Atom, ...]]:
        items = node.items
        head = items[1] if len(items) > 1 else None
        if not isinstance(head, SList) or not head.items:
            raise self.not_headed(head, f"'(NAME ?x ...)' after ':{kind}'", node.end)
        fname = self.name(head.items[0], f"a {kind} name")
        what = f"{kind} '{fname.text}'"
        params: dict[str, str] = {}
        for v in head.items[1:]:
            var = self.variable(v, f"a parameter of {what}")
            if var.text in params:
                raise self.error(f"duplicate parameter {var.text} in {what}", var)
            params[var.text] = "input"
        arity = len(params)
        if self.domain is not None:
            if kind == "function":
                decl = self.domain.functions.get(fname.text)
                if decl is None:  # PDDLStream needs no :functions declaration in the domain
                    self.consistent(
                        self.stream_functions, "function", fname.text, arity, fname, what
                    )
                elif len(decl.parameters) != arity:
                    raise self.error(
                        f"function '{fname.text}' has arity {len(decl.parameters)} in the domain but {arity} here",
                        fname,
                    )
            else:
                pdecl = self.domain.predicates.get(fname.text)
                if pdecl is None:
                    self.stream_only(fname.text, arity, fname, what)
                elif pdecl.arity != arity:
                    raise self.error(
                        f"predicate '{fname.text}' has arity {pdecl.arity} in the domain but {arity} here",
                        fname,
                    )
                if fname.text in self.fluent:
                    raise self.error(
                        f"external predicate '{fname.text}' is fluent (an effect of some action)",
                        fname,
                    )
        if len(items) > 3:
            raise self.error(
                f"expected ')' after the domain of {what}, found {_describe(items[3])}", items[3]
            )
        dom = self.facts(items[2], f"the domain of {what}", params, False) if len(items) > 2 else ()
        return Atom(fname.text, tuple(params), self.loc(head)), dom


def allowed_text(allowed: dict[str, str]) -> str:
    kinds = set(allowed.values())
    if kinds <= {"input"}:
        return "an input" if allowed else "an input (there are no inputs)"
    return "among the inputs or outputs"


# ---------------------------------------------------------------------------
# Public API


def _guard(parse: Callable[[], _T], file: str) -> _T:
    try:
        return parse()
    except RecursionError:
        raise PDDLError("expressions are nested too deeply", Location(file, 1, 1)) from None


def parse_domain(
    text: str, file: str = "<string>", *, should_stop: StopCheck | None = None
) -> Domain:
    """Parse and validate a PDDL domain; ``should_stop`` (a deadline) is polled as it reads,
    ``lazytamp.planner.deadline.Interrupted`` when it returns True."""
    return _guard(lambda: _DomainParser(text, file, should_stop).parse(), file)


def parse_problem(
    text: str,
    file: str = "<string>",
    domain: Domain | None = None,
    *,
    should_stop: StopCheck | None = None,
) -> Problem:
    """Parse a PDDL problem; with ``domain``, validate it against that domain."""
    return _guard(lambda: _ProblemParser(text, file, domain, should_stop).parse_problem(), file)


def parse_streams(
    text: str,
    file: str = "<string>",
    domain: Domain | None = None,
    *,
    should_stop: StopCheck | None = None,
) -> StreamFile:
    """Parse PDDLStream stream declarations; with ``domain``, validate them against it."""
    return _guard(lambda: _StreamParser(text, file, domain, should_stop).parse(), file)


def merge_streams(files: Sequence[StreamFile]) -> StreamFile:
    """Several stream files (PDDLStream's ``stream_pddl`` may be a list) as one: their
    declarations in order, the rules numbered on (``rule-<k>``, the k-th rule over all files).
    A ``PDDLError`` where two files declare the same stream or function, or use a predicate
    with two arities."""
    if len(files) == 1:
        return files[0]
    streams: list[StreamSchema] = []
    declared: dict[str, Location | None] = {}
    arities: dict[str, tuple[int, Location | None]] = {}

    def declare(kind: str, name: str, loc: Location | None) -> None:
        if name in declared:
            first = declared[name]
            raise PDDLError(f"{kind} '{name}' is declared again (first at {first})", loc)
        declared[name] = loc

    def use(atom: Atom) -> None:
        first = arities.setdefault(atom.predicate, (len(atom.args), atom.loc))
        if first[0] != len(atom.args):
            raise PDDLError(
                f"predicate '{atom.predicate}' is used with {len(atom.args)} arguments here but "
                f"with {first[0]} at {first[1]}",
                atom.loc,
            )

    for sf in files:
        for s in sf.streams:
            if s.rule:
                s = replace(s, name=f"rule-{sum(1 for x in streams if x.rule) + 1}")
            else:
                declare("stream", s.name, s.loc)
            streams.append(s)
            for atom in (*s.domain, *s.certified):
                use(atom)
        for f in sf.functions:
            declare("function", f.head.predicate, f.loc)
        for p in sf.predicates:
            declare("predicate", p.head.predicate, p.loc)
            use(p.head)
    return StreamFile(
        name="+".join(f.name for f in files) if files else "none",
        streams=tuple(streams),
        functions=tuple(f for sf in files for f in sf.functions),
        predicates=tuple(p for sf in files for p in sf.predicates),
        source=", ".join(f.source for f in files) if files else "<none>",
        optimizers=tuple(o for sf in files for o in sf.optimizers),
    )


def _read(path: str | Path) -> tuple[str, str]:
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise PDDLError(f"cannot read {p}: {exc}") from None


def load_domain(path: str | Path, *, should_stop: StopCheck | None = None) -> Domain:
    text, file = _read(path)
    return parse_domain(text, file, should_stop=should_stop)


def load_problem(
    path: str | Path, domain: Domain | None = None, *, should_stop: StopCheck | None = None
) -> Problem:
    text, file = _read(path)
    return parse_problem(text, file, domain, should_stop=should_stop)


def load_streams(
    path: str | Path, domain: Domain | None = None, *, should_stop: StopCheck | None = None
) -> StreamFile:
    text, file = _read(path)
    return parse_streams(text, file, domain, should_stop=should_stop)
