"""``/problems``: problem documents, stored as data only.

A document names an installed domain (domains/registry.py), whose own code checks it and
supplies the streams; nothing executable is ever taken from a request.  ``POST
/problems/generate`` draws documents from a domain's generator (``generate(family, split,
count, seed)``).  Each listed problem carries its domain's ``summary`` (object counts and the
goal in words, ``DomainPlugin.summarize``), so a client needs no domain knowledge to show it.
``PUT /problems/{id}`` edits a document (the 3D view's posing saves through the same store
query): in place while no run was made on it, else as a new problem, so no run loses the
document it was made on.  A problem's id in a path is digits (``{problem_id:int}``), so that
``PUT /problems/generate`` is the 405 of ``/problems/generate``, not a 422 of an id.
"""

from __future__ import annotations

import functools
import json
from dataclasses import asdict
from typing import Annotated, Any

import pydantic
from fastapi import APIRouter, HTTPException
from fastapi import Path as PathParam

from lazytamp.db import queries
from lazytamp.domains.registry import (
    DOMAINS,
    DomainPlugin,
    ProblemDocument,
    UnknownDomainError,
    get_domain,
    load_document,
)
from lazytamp.server.bounds import INT64_MAX
from lazytamp.server.deps import DB, Authorized, Config, Limit, Offset, StoreRead
from lazytamp.server.errors import BadInput, validation_error
from lazytamp.server.models import GenerateRequest
from lazytamp.server.openapi import refusals

router = APIRouter(tags=["problems"], dependencies=[Authorized])


def domain_plugin(domain: str) -> DomainPlugin[Any]:
    """The installed domain plugin ``domain``; 422 naming it when unknown or not installed."""
    try:
        return get_domain(domain)
    except UnknownDomainError as exc:
        raise BadInput(f"domain: {exc}") from None
    except ImportError as exc:
        raise BadInput(f"domain: {domain!r} is registered but not installed ({exc})") from None


def plugin_for_family(family: str, domain: str | None) -> DomainPlugin[Any]:
    """The plugin that generates ``family`` (of ``domain`` when given, else the first domain
    installed that has it); 422 listing the known families otherwise."""
    if domain is not None:
        plugin = domain_plugin(domain)
        if family not in plugin.families:
            families = ", ".join(plugin.families) or "none"
            raise BadInput(
                f"family: unknown family {family!r} of domain {domain!r}; known: {families}"
            )
        return plugin
    known: list[str] = []
    for name in DOMAINS:
        try:
            plugin = get_domain(name)
        except ImportError:
            continue
        if family in plugin.families:
            return plugin
        known += [f"{f} ({name})" for f in plugin.families]
    raise BadInput(f"family: unknown family {family!r}; known: {', '.join(known) or 'none'}")


def check_document(doc: ProblemDocument) -> dict[str, Any]:
    """Validate a problem document against its domain; the stored (normalised) JSON."""
    plugin = domain_plugin(doc.domain)
    try:
        checked = plugin.check_document(doc)
    except pydantic.ValidationError as exc:
        raise validation_error(exc, "scene") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise BadInput(str(exc)) from None
    return dict(checked.model_dump(mode="json"))


@functools.lru_cache(maxsize=512)  # a few pages of a listing
def _summary(document_json: str) -> dict[str, Any] | None:
    """The summary of a stored document (keyed by its JSON text, so an edited document gets
    its own); None when its domain is not installed or no longer accepts it."""
    try:
        checked, plugin = load_document(json.loads(document_json))
        return asdict(plugin.summarize(checked))
    except (ImportError, ValueError, KeyError, TypeError):  # pydantic's errors are ValueErrors
        return None


def with_summary(row: dict[str, Any]) -> dict[str, Any]:
    """A listed problem with its ``summary`` in place of its document's text."""
    return {
        **{k: v for k, v in row.items() if k != "document"},
        "summary": _summary(row["document"]),
    }


@router.post("/problems", status_code=201)
def post_problem(document: ProblemDocument, db: DB) -> dict[str, Any]:
    checked = check_document(document)
    with db.write() as conn:
        pid = queries.insert_problem(conn, checked)
    return {"id": pid}


@router.get("/problems", dependencies=[StoreRead])
def get_problems(
    db: DB,
    limit: Limit,
    offset: Offset = 0,
    family: str | None = None,
    split: str | None = None,
    domain: str | None = None,
) -> dict[str, Any]:
    """A page of problems, each with its ``summary`` (``objects``: counts by kind, ``goal_text``;
    null when its domain cannot read it)."""
    rows, total = queries.list_problems(
        db.read(),
        family=family,
        split=split,
        domain=domain,
        limit=limit,
        offset=offset,
        with_documents=True,
    )
    return {"problems": [with_summary(r) for r in rows], "total": total}


@router.post("/problems/generate", status_code=201)
def generate(req: GenerateRequest, db: DB, config: Config) -> dict[str, Any]:
    if req.count > config.max_generate:
        raise BadInput(f"count: at most {config.max_generate} problems per request")
    plugin = plugin_for_family(req.family, req.domain)
    try:
        docs = plugin.generate(req.family, req.split, req.count, req.seed)
    except pydantic.ValidationError as exc:
        raise validation_error(exc) from None
    except (ValueError, RuntimeError) as exc:  # e.g. a family that cannot be drawn so
        raise BadInput(f"cannot generate {req.family!r} problems: {exc}") from None
    stored = [d.model_dump(mode="json") for d in docs]
    with db.write() as conn:
        ids = [queries.insert_problem(conn, d) for d in stored]
    return {"ids": ids}


@router.get("/problems/{problem_id:int}", dependencies=[StoreRead])
def get_problem(problem_id: int, db: DB) -> dict[str, Any]:
    problem = queries.get_problem(db.read(), problem_id)
    if problem is None:
        raise HTTPException(404, f"unknown problem id {problem_id}")
    return problem


@router.put("/problems/{problem_id:int}")
def put_problem(
    problem_id: Annotated[int, PathParam(ge=0, le=INT64_MAX)], document: ProblemDocument, db: DB
) -> dict[str, Any]:
    """Replace the problem's document (checked as ``POST /problems`` checks one).  A problem
    that has runs keeps the document they were made on: the edit is stored as a new problem
    (``copied``: true); ``id`` says which problem holds the edit."""
    checked = check_document(document)
    with db.write() as conn:
        saved = queries.edit_problem(conn, problem_id, checked)
    if saved is None:
        raise HTTPException(404, f"unknown problem id {problem_id}")
    return {"id": saved, "copied": saved != problem_id}


@router.delete(
    "/problems/{problem_id:int}",
    responses=refusals(409, s409="the problem has queued or running runs"),
)
def delete_problem(problem_id: int, db: DB) -> dict[str, Any]:
    with db.write() as conn:
        if queries.get_problem(conn, problem_id) is None:
            raise HTTPException(404, f"unknown problem id {problem_id}")
        active = queries.active_runs_of_problem(conn, problem_id)
        if active:
            raise HTTPException(
                409,
                f"problem {problem_id} has {active} queued or running runs; cancel them first",
            )
        queries.delete_problem(conn, problem_id)
    return {"deleted": problem_id}
