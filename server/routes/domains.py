"""``/domains``: the installed domains as data, for a client that poses problems without knowing
any domain: each domain's problem families, the JSON schema of its scene model, an empty
scene, its goal predicates with their parameters' object types, where the objects of each type
are in a scene, and what its ``place`` hook puts on what (``DomainPlugin.describe``).

``POST /domains/{name}/place`` moves one object of a scene onto a support with the domain's
own geometry (a problem editor's "put this block on that table"), ``POST
/domains/{name}/supports`` says what each object rests on; neither stores anything, so like a
read neither needs the token (an editor asks them while a person poses, before any save).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field

from lazytamp.domains.registry import DEFAULT_DOMAIN, get_domain
from lazytamp.server.errors import BadInput
from lazytamp.server.openapi import installed_domains
from lazytamp.server.routes.problems import domain_plugin

router = APIRouter(tags=["domains"])


class SceneRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    scene: dict[str, Any] = Field(description="the scene being edited (the domain's scene JSON)")


class PlaceRequest(SceneRequest):
    object: str = Field(description="the name of the object to move")
    support: str = Field(description="the name of the object to put it on")


@router.get("/domains")
def get_domains() -> dict[str, Any]:
    """Every installed domain (a registered one whose code cannot be imported is left out) and
    the name of the default one."""
    out = [get_domain(name).describe() for name in installed_domains()]
    return {"domains": out, "default": DEFAULT_DOMAIN}


@router.post("/domains/{name}/place")
def place(name: str, req: PlaceRequest) -> dict[str, Any]:
    """``{"scene": ...}``: the scene with ``object`` resting on ``support``; 422 naming the
    field (``scene.blocks[2].table: no free place ...``) when it cannot be."""
    plugin = domain_plugin(name)
    try:
        return {"scene": plugin.place(req.scene, req.object, req.support)}
    except ValueError as exc:  # the domain's messages name the field; pydantic's are ValueErrors
        raise BadInput(str(exc)) from None


@router.post("/domains/{name}/supports")
def supports(name: str, req: SceneRequest) -> dict[str, Any]:
    """``{"supports": {object: support or null}}`` for the objects the domain places; empty
    when the domain does not say or cannot read the scene (its fields are checked on save)."""
    plugin = domain_plugin(name)
    try:
        return {"supports": plugin.supports(req.scene)}
    except ValueError:
        return {"supports": {}}
