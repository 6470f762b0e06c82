"""The domain plugin contract, the registry of installed domains, and the problem document.

A problem is data: a JSON document naming the domain it belongs to, the scene (validated by that
domain's own pydantic model), the initial facts the scene does not imply, the goal, and, when
generated, the family / split / seed.  Stream implementations always come from the installed
domain named by ``domain``, never from the document (paper, Section "Background: PDDL and
PDDLStream": the planner sees a domain only through its PDDL, its stream declarations and its
samplers).

A domain is a ``DomainPlugin``.  It checks a document once (``check``: the envelope's scene and
facts against the domain, into a ``CheckedDocument`` that carries the parsed scene), and every
other hook takes that checked document: ``build`` (the planner's input), ``solution_to_json``,
``validate`` (replay a plan, a ``Verdict`` naming the first violation), ``draw`` (a plain-data
``Drawing`` for a 3-D view) and ``encode`` (the policy's ``GraphEncoding``).  A hook a domain
does not offer raises ``UnsupportedHook`` ("domain 'x' has no plan validator").  The CLI, the
server and the benchmarks find domains by name through ``DOMAINS`` / ``get_domain``; each
plugin module is imported when first chosen, so choosing a 2-D domain does not load pybullet.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field

from lazytamp.domains.hooks import Drawing, GraphEncoding
from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.registry import Registry
from lazytamp.planner.structs import LazyResult, PDDLStreamProblem

Fact = list[str]
S = TypeVar("S")  # a domain's parsed scene


class ProblemDocument(BaseModel):
    model_config = ConfigDict(extra="forbid")

    domain: str = Field(description="name of an installed domain, e.g. 'rearrangement'")
    name: str = "problem"
    family: str | None = None
    split: Literal["train", "test"] | None = None
    seed: int | None = Field(None, ge=-(2**63), le=2**63 - 1, description="a 64-bit integer")
    scene: dict[str, Any] = Field(
        description="the domain's scene; validated by the domain's own model"
    )
    init: list[Fact] = Field(
        default_factory=list, description="extra initial facts, e.g. ['on', 'b1', 'b2']"
    )
    goal: list[Fact] = Field(description="conjunction of goal facts, e.g. ['on', 'b1', 'red']")


@dataclass(frozen=True)
class CheckedDocument(Generic[S]):
    """A problem document its domain has checked, with the scene parsed by the domain's model.
    Only ``DomainPlugin.check`` makes one; every other hook takes it."""

    document: ProblemDocument
    scene: S

    @property
    def name(self) -> str:
        return self.document.name

    @property
    def goal(self) -> list[Fact]:
        return self.document.goal


@dataclass(frozen=True)
class Verdict:
    """The outcome of replaying a plan: valid, or the first violation (``action``: its index,
    None for the goal); ``actions`` the plan's length, ``checks`` configurations checked."""

    valid: bool
    violation: str | None = None
    action: int | None = None
    checks: int = 0
    actions: int = 0


class PlanError(ValueError):
    """A plan document that cannot be replayed as given; the message names the field."""


class UnsupportedHook(ValueError):
    """The domain does not offer this hook (e.g. "domain 'x' has no plan validator")."""

    def __init__(self, domain: str, hook: str) -> None:
        super().__init__(f"domain {domain!r} has no {hook}")
        self.domain = domain
        self.hook = hook


class UnknownDomainError(ValueError):
    pass


class DomainPlugin(ABC, Generic[S]):
    """What a domain offers the planner, the CLI, the server, the 3-D view and the policy."""

    name: str
    families: tuple[str, ...] = ()  # problem families its generator knows (may be empty)

    @abstractmethod
    def check(self, doc: ProblemDocument) -> CheckedDocument[S]:
        """Validate ``doc.scene`` and the facts against the domain; raise
        ``pydantic.ValidationError`` or ``ValueError`` with a message naming the field."""

    @abstractmethod
    def build(self, checked: CheckedDocument[S], seed: int = 0) -> PDDLStreamProblem:
        """The planner's input for this document, with samplers seeded by ``seed``."""

    @abstractmethod
    def solution_to_json(self, checked: CheckedDocument[S], result: LazyResult) -> dict[str, Any]:
        """A JSON-safe plan: per action its name, arguments, bound values (and trajectories)."""

    def validate(self, checked: CheckedDocument[S], plan: Any) -> Verdict:
        """Replay ``plan`` (the JSON of ``solution_to_json``) on the problem: the first
        violation; ``PlanError`` naming the field for a malformed plan."""
        raise UnsupportedHook(self.name, "plan validator")

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        """``count`` seeded problems of ``family``; raise ``ValueError`` for an unknown family."""
        raise UnsupportedHook(self.name, "problem generator")

    def iter_problems(
        self, family: str, split: str, count: int, seed: int
    ) -> Iterator[ProblemDocument]:
        """``generate``'s problems one at a time (a domain whose problems are slow to draw
        yields each when it is ready)."""
        return iter(self.generate(family, split, count, seed))

    def draw(self, checked: CheckedDocument[S]) -> Drawing:
        """The scene as plain data for a 3-D view (bodies and goal markers)."""
        raise UnsupportedHook(self.name, "drawing")

    def encode(
        self, checked: CheckedDocument[S], state: Iterable[Atom] | None = None
    ) -> GraphEncoding:
        """The policy's graph of ``state`` (logical facts; None: the initial state) and the goal."""
        raise UnsupportedHook(self.name, "graph encoding")

    def check_document(self, doc: ProblemDocument) -> ProblemDocument:
        """The checked envelope alone (what a store keeps)."""
        return self.check(doc).document


_MODULES = {  # domain -> the module whose ``PLUGIN`` it is
    "pickplace2d": "lazytamp.domains.pickplace2d.plugin",
    "bottleneck": "lazytamp.domains.bottleneck.plugin",
    "rearrangement": "lazytamp.domains.rearrangement.plugin",
}
DOMAINS: Registry[DomainPlugin[Any]] = Registry("domain")
for _name, _module in _MODULES.items():
    DOMAINS.add_path(_name, f"{_module}:PLUGIN")
DEFAULT_DOMAIN = "rearrangement"  # the paper's domain (Section "Experimental Results")


def domain_names() -> list[str]:
    """The installed domains' names, sorted."""
    return sorted(DOMAINS.names())


def domain_modules() -> list[str]:
    """The plugin modules of the installed domains (for a worker to import ahead of a run)."""
    return list(_MODULES.values())


def get_domain(name: str) -> DomainPlugin[Any]:
    """The plugin registered under ``name``; ``UnknownDomainError`` naming the installed ones."""
    if name not in DOMAINS:
        raise UnknownDomainError(f"unknown domain {name!r}; installed: {', '.join(domain_names())}")
    return DOMAINS.get(name)


def load_document(data: dict[str, Any]) -> tuple[CheckedDocument[Any], DomainPlugin[Any]]:
    """Validate a problem document (envelope, then the domain's scene) and find its domain."""
    doc = ProblemDocument.model_validate(data)
    plugin = get_domain(doc.domain)
    return plugin.check(doc), plugin
