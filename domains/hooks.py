"""Plain-data products of a domain plugin's hooks: a scene drawing and a graph encoding.

``Drawing`` describes a problem's scene for a 3-D view: each body by its shape (a box of given
extents, a mesh file or a URDF), pose, colour and label, plus one marker per goal fact.  It names
no viewer: the browser side turns it into its own calls.  Frames are z-up, in metres;
quaternions are ``(x, y, z, w)``; colours are RGB in [0, 1].

What a run's events mean in that view (ghosts of sampled values, moves of an action) is in
``lazytamp.domains.view``.

``GraphEncoding`` (the learned policy's input) lives with the policy, in
``lazytamp.planner.policy.graph``; it is re-exported here with ``GraphObject`` and
``encode_graph`` for the domains' ``encode`` hooks.  ``FluentView`` reads the facts an
encoding needs from a logical state.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.policy.graph import (
    EDGE_FEATURES,
    NODE_FEATURES,
    GraphEncoding,
    GraphObject,
    encode_graph,
)

__all__ = [
    "EDGE_FEATURES",
    "IDENTITY",
    "NODE_FEATURES",
    "RGB",
    "Body",
    "Drawing",
    "FluentView",
    "GoalMarker",
    "GraphEncoding",
    "GraphObject",
    "Quat",
    "Vec3",
    "encode_graph",
]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
RGB = tuple[float, float, float]
IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Body:
    """One body of a scene drawing.  ``size`` is a box's full extents (a mesh's or URDF's scale);
    ``path`` the mesh file or URDF (``None`` for a box); ``joints`` a URDF's joint positions."""

    name: str
    shape: Literal["box", "mesh", "urdf"]
    position: Vec3
    size: Vec3 = (1.0, 1.0, 1.0)
    orientation: Quat = IDENTITY
    color: RGB = (0.6, 0.6, 0.6)
    label: str = ""
    kind: str = "object"  # what the body is in its domain: "block", "table", "region", "robot", ...
    path: str | None = None
    joints: tuple[float, ...] = ()


@dataclass(frozen=True)
class GoalMarker:
    """Where a goal fact wants a body: ``body`` should end at (on, in) ``target``; ``position``
    is a point to mark (above the target's top face), ``label`` the fact as text."""

    body: str
    target: str
    position: Vec3
    label: str
    color: RGB = (1.0, 0.85, 0.0)


@dataclass(frozen=True)
class Drawing:
    """A plain-data scene description: bodies and goal markers (z-up, metres)."""

    bodies: tuple[Body, ...]
    goals: tuple[GoalMarker, ...] = ()
    title: str = ""

    def body(self, name: str) -> Body:
        """The body called ``name`` (KeyError when there is none)."""
        found = [b for b in self.bodies if b.name == name]
        if not found:
            raise KeyError(name)
        return found[0]


@dataclass(frozen=True)
class FluentView:
    """What a graph encoding reads from a logical state: the "a rests on b" pairs (``on``), the
    held blocks (``holding``) and the blocks still at their initial pose (``atpose`` with the
    initial pose's name)."""

    above: set[tuple[str, str]]
    held: set[str]
    unmoved: set[str]

    @classmethod
    def of(cls, facts: Iterable[Atom], initial_poses: Mapping[str, str]) -> FluentView:
        """``initial_poses``: block -> the name of its initial pose object."""
        above: set[tuple[str, str]] = set()
        held: set[str] = set()
        unmoved: set[str] = set()
        for a in facts:
            if a.predicate == "on" and len(a.args) == 2:
                above.add((a.args[0], a.args[1]))
            elif a.predicate == "holding" and a.args:
                held.add(a.args[0])
            elif a.predicate == "atpose" and len(a.args) == 2:
                if initial_poses.get(a.args[0]) == a.args[1]:
                    unmoved.add(a.args[0])
        return cls(above, held, unmoved)
