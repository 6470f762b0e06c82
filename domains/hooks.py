"""Plain-data products of a domain plugin's hooks: a scene drawing and a graph encoding.

``Drawing`` describes a problem's scene for a 3-D view: each body by its shape (a box of given
extents, a mesh file or a URDF), pose, colour and label, plus one marker per goal fact.  It names
no viewer: the browser side turns it into its own calls.  Frames are z-up, in metres;
quaternions are ``(x, y, z, w)``; colours are RGB in [0, 1].

What a run's events mean in that view (ghosts of sampled values, moves of an action) is in
``lazytamp.domains.view``.

``GraphEncoding`` is the input of the learned skeleton-search policy (paper, Section
"Architecture and Training of the Skeleton Search Policy", "State and Goal Representation"):
the state and the goal as one graph, a node per object (block or table) and an edge between
two objects related by a fact of the state or of the goal.  Node features are the object's
position (3, when unchanged from the initial scene; zeros otherwise), size (3), held flag (1)
and type one-hot (table, block); edge features are is-above, is-below, goal-above, goal-below
and the relative position of the target node from the source node (3).  Numpy arrays only: the
model that reads them lives with the policy.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from lazytamp.planner.pddl.model import Atom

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


NODE_FEATURES = ("x", "y", "z", "size_x", "size_y", "size_z", "held", "is_table", "is_block")
EDGE_FEATURES = ("is_above", "is_below", "goal_above", "goal_below", "dx", "dy", "dz")


@dataclass(frozen=True)
class GraphEncoding:
    """A (state, goal) graph: ``nodes[i]`` are the features (``NODE_FEATURES``) of the object
    ``names[i]``; edge ``k`` goes from ``edges[k, 0]`` to ``edges[k, 1]`` with features
    ``edge_features[k]`` (``EDGE_FEATURES``); both directions of a related pair are edges."""

    names: tuple[str, ...]
    nodes: npt.NDArray[np.float32]
    edges: npt.NDArray[np.int64]
    edge_features: npt.NDArray[np.float32]
    node_feature_names: tuple[str, ...] = field(default=NODE_FEATURES)
    edge_feature_names: tuple[str, ...] = field(default=EDGE_FEATURES)

    def index(self, name: str) -> int:
        return self.names.index(name)


@dataclass(frozen=True)
class GraphObject:
    """One object of a graph encoding before it becomes a row of ``GraphEncoding.nodes``."""

    name: str
    kind: Literal["table", "block"]
    position: Vec3 | None  # None: moved since the initial scene (unknown until refined)
    size: Vec3
    held: bool = False


def encode_graph(
    objects: list[GraphObject],
    above: set[tuple[str, str]],
    goal_above: set[tuple[str, str]],
) -> GraphEncoding:
    """The graph of ``objects`` with the "a rests on b" pairs of the state (``above``) and of
    the goal (``goal_above``): an edge each way between every related pair, in a fixed order."""
    names = tuple(o.name for o in objects)
    index = {n: i for i, n in enumerate(names)}
    nodes = np.zeros((len(objects), len(NODE_FEATURES)), dtype=np.float32)
    for i, o in enumerate(objects):
        nodes[i, 0:3] = o.position if o.position is not None else (0.0, 0.0, 0.0)
        nodes[i, 3:6] = o.size
        nodes[i, 6] = float(o.held)
        nodes[i, 7 if o.kind == "table" else 8] = 1.0
    pairs = sorted(
        {(index[a], index[b]) for a, b in above | goal_above if a in index and b in index}
        | {(index[b], index[a]) for a, b in above | goal_above if a in index and b in index}
    )
    edges = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    feats = np.zeros((len(pairs), len(EDGE_FEATURES)), dtype=np.float32)
    for k, (i, j) in enumerate(pairs):
        a, b = names[i], names[j]
        feats[k, 0:4] = (
            (a, b) in above,
            (b, a) in above,
            (a, b) in goal_above,
            (b, a) in goal_above,
        )
        pi, pj = objects[i].position, objects[j].position
        if pi is not None and pj is not None:
            feats[k, 4:7] = np.subtract(pj, pi)
    return GraphEncoding(names, nodes, edges, feats)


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
