"""A small hand-built skeleton search space with the SkeletonSpace interface (lazy_design.md),
for testing Φ, priorities, refinement and Algorithm 1 independently of lazy stream instantiation.

A graph maps a state name to its transitions ``(action name, args, streams, next state)``;
``streams`` lists ``(stream, inputs, n_outputs)`` where an input is an initial object name or
``"$k.j"`` (output j of this action's k-th instance) or ``"^j"`` (the j-th output of the
action leading to the expanded node).  Optimistic outputs get fresh names
``#o<k>`` and CG keys from lazytamp.planner.lazy.cg, as the real space does.
"""

from __future__ import annotations

from dataclasses import dataclass

from lazytamp.planner.lazy.cg import ComputationGraph, StreamInstance
from lazytamp.planner.pddl.model import Atom


@dataclass(frozen=True)
class FakeGroundAction:
    name: str
    args: tuple[str, ...]
    parameters: tuple[str, ...]
    streams: tuple[StreamInstance, ...]

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"


class FakeNode:
    __slots__ = ("node_id", "parent", "action", "depth", "state", "cg", "name")

    def __init__(self, node_id, parent, action, depth, name, cg):
        self.node_id = node_id
        self.parent = parent
        self.action = action
        self.depth = depth
        self.name = name
        self.state = frozenset({Atom("at", (name,))})
        self.cg = cg

    def skeleton(self):
        out = []
        n = self
        while n.parent is not None:
            out.append(n.action)
            n = n.parent
        return out[::-1]


class FakeSpace:
    def __init__(self, graph, root, goals, h=None, on_expand=None):
        self.graph = graph
        self.root_name = root
        self.goals = set(goals)
        self.h = h or {}
        self.on_expand = on_expand
        self._root = FakeNode(0, None, None, 0, root, ComputationGraph())
        self._children: dict[int, list[FakeNode]] = {}
        self._next_id = 1
        self._next_obj = 0
        self.expansions = 0
        self.generated = 0
        self.children_calls = 0
        self.expanded_ids: list[int] = []

    def root(self):
        return self._root

    def children(self, node):
        self.children_calls += 1
        cached = self._children.get(node.node_id)
        if cached is not None:
            return cached
        out = []
        for name, args, streams, nxt in self.graph.get(node.name, []):
            cg = node.cg
            insts = []
            for stream, inputs, n_out in streams:
                ins = []
                for x in inputs:
                    if x.startswith("^"):  # j-th output of the parent's action
                        prev = [o for i in node.action.streams for o in i.outputs]
                        ins.append(prev[int(x[1:])])
                    elif x.startswith("$"):
                        k, j = x[1:].split(".")
                        ins.append(insts[int(k)].outputs[int(j)])
                    else:
                        ins.append(x)
                outs = []
                for _ in range(n_out):
                    outs.append(f"#o{self._next_obj}")
                    self._next_obj += 1
                inst = cg.make_instance(stream, tuple(ins), tuple(outs))
                cg = cg.extend([inst])
                insts.append(inst)
            produced = tuple(o for i in insts for o in i.outputs)
            full_args = tuple(args) + produced
            params = tuple(f"?p{i}" for i in range(len(full_args)))
            action = FakeGroundAction(name, full_args, params, tuple(insts))
            out.append(FakeNode(self._next_id, node, action, node.depth + 1, nxt, cg))
            self._next_id += 1
        self._children[node.node_id] = out
        self.expansions += 1
        self.generated += len(out)
        self.expanded_ids.append(node.node_id)
        if self.on_expand is not None:
            self.on_expand(node, out)
        return out

    def is_goal(self, node):
        return node.name in self.goals

    def state_key(self, node):
        return node.name

    def heuristic(self, node):
        return self.h.get(node.name, 0.0)
