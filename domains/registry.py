"""Registry of installed domains, and the problem-document envelope (DESIGN.md, "Problems as data").

A problem is a JSON document: the domain it belongs to, the scene (validated by
that domain's own pydantic model), the initial facts not implied by the scene,
the goal, and, when generated, the family / split / seed.  Stream implementations
always come from the installed domain named by ``domain``, never from the
document (problems are data only).

CONTRACT FILE: domains implement ``DomainPlugin``; the CLI, the server and the
benchmarks find them with ``get_domain(name)``.
"""

from __future__ import annotations

import importlib
from typing import Any, Literal, Protocol

from lazytamp.planner.structs import LazyResult, PDDLStreamProblem
from pydantic import BaseModel, ConfigDict, Field

Fact = list[str]


class ProblemDocument(BaseModel):
    model_config = ConfigDict(extra="forbid")

    domain: str = Field(description="name of an installed domain, e.g. 'rearrangement'")
    name: str = "problem"
    family: str | None = None
    split: Literal["train", "test"] | None = None
    seed: int | None = None
    scene: dict[str, Any] = Field(
        description="the domain's scene; validated by the domain's own model"
    )
    init: list[Fact] = Field(
        default_factory=list, description="extra initial facts, e.g. ['on', 'b1', 'b2']"
    )
    goal: list[Fact] = Field(description="conjunction of goal facts, e.g. ['on', 'b1', 'red']")


class DomainPlugin(Protocol):
    name: str
    families: tuple[str, ...]  # problem families its generator knows (may be empty)

    def check_document(self, doc: ProblemDocument) -> ProblemDocument:
        """Validate ``doc.scene`` (and the facts) against the domain; raise ``pydantic.ValidationError``
        or ``ValueError`` with a message naming the field."""
        ...

    def build(self, doc: ProblemDocument, seed: int = 0) -> PDDLStreamProblem:
        """The planner's input for this document, with samplers seeded by ``seed``."""
        ...

    def solution_to_json(self, doc: ProblemDocument, result: LazyResult) -> dict[str, Any]:
        """A JSON-safe plan: per action its name, arguments, bound values (and trajectories)."""
        ...

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        """``count`` seeded problems of ``family``; raise ``ValueError`` for an unknown family."""
        ...


DOMAINS: dict[str, str] = {
    "pickplace2d": "lazytamp.domains.pickplace2d.plugin",
    "bottleneck": "lazytamp.domains.bottleneck.plugin",
    "rearrangement": "lazytamp.domains.rearrangement.plugin",
}


class UnknownDomainError(ValueError):
    pass


def get_domain(name: str) -> DomainPlugin:
    """The plugin object ``PLUGIN`` of the module registered under ``name``."""
    if name not in DOMAINS:
        raise UnknownDomainError(
            f"unknown domain {name!r}; installed: {', '.join(sorted(DOMAINS))}"
        )
    return importlib.import_module(DOMAINS[name]).PLUGIN


def load_document(data: dict[str, Any]) -> tuple[ProblemDocument, DomainPlugin]:
    """Validate a problem document (envelope, then the domain's scene) and find its domain."""
    doc = ProblemDocument.model_validate(data)
    plugin = get_domain(doc.domain)
    return plugin.check_document(doc), plugin
