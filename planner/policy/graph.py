"""The learned policy's input: the state and the goal as one graph (paper, Section
"Architecture and Training of the Skeleton Search Policy", "State and Goal Representation").

A node per object (block or table) and an edge between two objects related by a fact of the
state or of the goal, or *near* each other: two blocks whose known positions are within the
domain's ``near_radius`` of each other in the horizontal plane, one of them a goal object (one
the goal places or stacks on).  An object beside a block can block its grasp; without these
edges such a pair is related only through their table, two hops apart, and the network cannot
tell which block stands in the way.  Pairs of objects the goal does not mention get no near edge:
a field of distractors then looks as it does without near edges, instead of as a field of
obstructions (with near edges between any two blocks, the policy trained on the other families
spread its mass over moving the distractors of a Distractors problem).  Node features
(``NODE_FEATURES``) are the object's position (3, when unchanged from the initial scene; zeros
otherwise), size (3), held flag (1) and type one-hot (table, block); edge features
(``EDGE_FEATURES``) are is-above, is-below, goal-above, goal-below, is-near and the relative
position of the target node from the source node (3).

A domain builds the encoding (its plugin's ``encode`` hook, which ``PDDLStreamProblem.encoder``
carries into the planner); the model that reads it (``lazytamp.planner.policy``) knows no
domain.  ``ENCODING_VERSION`` changes whenever the features or their order change, so a
checkpoint trained on another encoding is refused.  Numpy arrays only.
"""

from __future__ import annotations

from collections.abc import Callable
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from lazytamp.planner.pddl.model import Atom

Vec3 = tuple[float, float, float]

ENCODING_VERSION = 3  # 2: the is-near edges; 3: near edges only where one end is a goal object

NODE_FEATURES = ("x", "y", "z", "size_x", "size_y", "size_z", "held", "is_table", "is_block")
EDGE_FEATURES = (
    "is_above",
    "is_below",
    "goal_above",
    "goal_below",
    "is_near",
    "dx",
    "dy",
    "dz",
)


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


def near_pairs(
    objects: list[GraphObject],
    radius: float | None,
    anchors: AbstractSet[str] | None = None,
) -> set[tuple[str, str]]:
    """The (a, b) pairs of blocks, both ways, whose known positions are at most ``radius``
    apart in x and y, at least one of the two in ``anchors`` (None: any pair); none without a
    radius."""
    if radius is None:
        return set()
    placed = [
        (o.name, o.position[0], o.position[1])
        for o in objects
        if o.kind == "block" and o.position is not None
    ]
    anchored = [anchors is None or name in anchors for name, _x, _y in placed]
    r2 = radius * radius
    out: set[tuple[str, str]] = set()
    for k, (a, ax, ay) in enumerate(placed):
        for m in range(k + 1, len(placed)):
            b, bx, by = placed[m]
            if (anchored[k] or anchored[m]) and (ax - bx) ** 2 + (ay - by) ** 2 <= r2:
                out.add((a, b))
                out.add((b, a))
    return out


def encode_graph(
    objects: list[GraphObject],
    above: set[tuple[str, str]],
    goal_above: set[tuple[str, str]],
    near_radius: float | None = None,
) -> GraphEncoding:
    """The graph of ``objects`` with the "a rests on b" pairs of the state (``above``) and of
    the goal (``goal_above``), and the blocks within ``near_radius`` of each other, one of them
    in a pair of ``goal_above`` (``near_pairs``): an edge each way between every related pair,
    in a fixed order."""
    names = tuple(o.name for o in objects)
    index = {n: i for i, n in enumerate(names)}
    goal_objects = {x for a, b in goal_above if a in index and b in index for x in (a, b)}
    nodes = np.zeros((len(objects), len(NODE_FEATURES)), dtype=np.float32)
    for i, o in enumerate(objects):
        nodes[i, 0:3] = o.position if o.position is not None else (0.0, 0.0, 0.0)
        nodes[i, 3:6] = o.size
        nodes[i, 6] = float(o.held)
        nodes[i, 7 if o.kind == "table" else 8] = 1.0
    near = near_pairs(objects, near_radius, goal_objects)
    related = above | goal_above | near
    pairs = sorted(
        {(index[a], index[b]) for a, b in related if a in index and b in index}
        | {(index[b], index[a]) for a, b in related if a in index and b in index}
    )
    edges = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    feats = np.zeros((len(pairs), len(EDGE_FEATURES)), dtype=np.float32)
    for k, (i, j) in enumerate(pairs):
        a, b = names[i], names[j]
        feats[k, 0:5] = (
            (a, b) in above,
            (b, a) in above,
            (a, b) in goal_above,
            (b, a) in goal_above,
            (a, b) in near,
        )
        pi, pj = objects[i].position, objects[j].position
        if pi is not None and pj is not None:
            feats[k, 5:8] = np.subtract(pj, pi)
    return GraphEncoding(names, nodes, edges, feats)


StateEncoder = Callable[[frozenset[Atom]], GraphEncoding]
"""Encodes a logical state (its facts; the goal is the problem's) as a ``GraphEncoding``."""
