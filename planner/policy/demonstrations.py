"""Demonstrations for behaviour cloning (paper, Section "Architecture and Training of the
Skeleton Search Policy", "Training": the (goal, state, action) tuples along each solution
LAZY(h_add) found on a training problem).

``demonstration_examples(problem, skeleton)`` walks a fresh ``SkeletonSpace`` from its root
along a solution's skeleton.  At each node on the way the applicable actions are the node's
children, in the children's order, and the target is the child the solution took; the state
and the goal are encoded with ``problem.encoder``.  So a plan of ``n`` actions gives ``n``
examples.

Matching a step to a child.  Sampled (optimistic) objects are named ``#o<k>`` by a per-space
counter: re-expanding the same nodes of a fresh space gives the same names, but LAZY's own space
expanded many other nodes first, so the solution's names are in general not the fresh space's.
A step matches a child with the same action name whose initial-object arguments are equal and
whose optimistic arguments correspond one to one with the fresh space's (a name met at an
earlier step must map to the same fresh name).  When the CG keys of the solution's optimistic
objects are known (``object_keys``: name -> key, as ``SkeletonSpace.object_keys`` or a
``skeleton_found`` event's CG give them), a fresh object must also have the same CG key: the
keys are structural, so the walk follows the solution's computation graph exactly.  Without
keys, two children may match one step; the walk then tries them in order and backtracks when a
later step (or the goal test at the end) rules one out.  A step that matches no child raises
``DemonstrationError`` naming the step and the children that were there.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from lazytamp.planner.lazy.cg import is_optimistic
from lazytamp.planner.lazy.skeleton import SkeletonNode, SkeletonSpace
from lazytamp.planner.policy.examples import PolicyExample, action_choice
from lazytamp.planner.structs import PDDLStreamProblem


class DemonstrationError(ValueError):
    """A solution's skeleton that cannot be followed in the problem's search space."""


class Step(Protocol):
    """A step of a skeleton: an action name and its arguments as the skeleton names them
    (``BoundAction``, ``GroundAction`` and ``DemonstrationStep`` are steps)."""

    @property
    def name(self) -> str: ...

    @property
    def args(self) -> tuple[str, ...]: ...


@dataclass(frozen=True)
class DemonstrationStep:
    """A step read back from text, e.g. ``parse_step("(pick b1 #o3 table)")``."""

    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"


def parse_step(text: str) -> DemonstrationStep:
    """The step of an action as a skeleton prints it: ``"(name arg ...)"``."""
    parts = text.strip().removeprefix("(").removesuffix(")").split()
    if not parts:
        raise DemonstrationError(f"empty action {text!r}")
    return DemonstrationStep(parts[0], tuple(parts[1:]))


def operator_vocabulary(problem: PDDLStreamProblem) -> tuple[str, ...]:
    """The policy's operators for ``problem``: its domain's action names, sorted."""
    return tuple(sorted({a.name for a in problem.domain.actions}))


def demonstration_examples(
    problem: PDDLStreamProblem,
    skeleton: Sequence[Step],
    object_keys: Mapping[str, str] | None = None,
    *,
    require_goal: bool = True,
    space: SkeletonSpace | None = None,
) -> list[PolicyExample]:
    """One ``PolicyExample`` per step of ``skeleton`` (see the module docstring); the last node
    must satisfy the goal unless ``require_goal`` is False.  ``space``: the fresh search space
    of ``problem`` to walk (default: a new ``SkeletonSpace``, without h, which plays no part in
    which children a node has)."""
    encoder = problem.encoder
    if encoder is None:
        raise DemonstrationError(f"problem {problem.name!r} has no state encoder (graph encoding)")
    if space is None:
        space = SkeletonSpace(problem, heuristic="zero")
    path = _Walk(space, list(skeleton), dict(object_keys or {}), require_goal).run()
    examples = []
    for node, chosen in zip(path, path[1:], strict=False):
        graph = encoder(node.state)
        children = space.children(node)
        actions = []
        for c in children:
            assert c.action is not None
            actions.append(action_choice(graph, c.action.name, c.action.args))
        examples.append(PolicyExample(graph, tuple(actions), children.index(chosen)))
    return examples


class _Walk:
    """Depth-first matching of the skeleton's steps to children, backtracking over ties."""

    def __init__(
        self,
        space: SkeletonSpace,
        steps: list[Step],
        keys: dict[str, str],
        require_goal: bool,
    ) -> None:
        self.space = space
        self.steps = steps
        self.keys = keys
        self.require_goal = require_goal
        self.deepest = -1  # the deepest step that matched no child (for the error)
        self.deepest_node: SkeletonNode | None = None
        self.goal_missed = False

    def run(self) -> list[SkeletonNode]:
        path = self._from(self.space.root(), 0, {}, set())
        if path is not None:
            return path
        if self.goal_missed and self.deepest < 0:
            raise DemonstrationError(
                f"the skeleton {_text(self.steps)} does not reach the goal in this problem"
            )
        step = self.steps[self.deepest]
        node = self.deepest_node
        assert node is not None
        children = [str(c.action) for c in self.space.children(node)]
        shown = ", ".join(children[:12]) + (
            f", ... ({len(children)} in all)" if len(children) > 12 else ""
        )
        raise DemonstrationError(
            f"step {self.deepest + 1} of {len(self.steps)}, {_text([step])}, matches no child of "
            f"the node after {_text(self.steps[: self.deepest]) or 'the root'}; its children: "
            f"{shown or 'none'}"
        )

    def _from(
        self, node: SkeletonNode, i: int, mapping: dict[str, str], used: set[str]
    ) -> list[SkeletonNode] | None:
        if i == len(self.steps):
            if self.require_goal and not self.space.is_goal(node):
                self.goal_missed = True
                return None
            return [node]
        matched = False
        for child, new in self._matches(node, self.steps[i], mapping, used):
            matched = True
            rest = self._from(child, i + 1, {**mapping, **new}, used | set(new.values()))
            if rest is not None:
                return [node, *rest]
        if not matched and i > self.deepest:
            self.deepest, self.deepest_node = i, node
        return None

    def _matches(
        self, node: SkeletonNode, step: Step, mapping: dict[str, str], used: set[str]
    ) -> Iterator[tuple[SkeletonNode, dict[str, str]]]:
        """The children that ``step`` matches, each with the new names it maps."""
        fresh_keys = self.space.object_keys
        for child in self.space.children(node):
            action = child.action
            if action is None or action.name != step.name or len(action.args) != len(step.args):
                continue
            new: dict[str, str] = {}
            ok = True
            for demo, got in zip(step.args, action.args, strict=True):
                if not is_optimistic(demo):
                    ok = demo == got
                elif demo in mapping or demo in new:
                    ok = mapping.get(demo, new.get(demo)) == got
                else:
                    ok = (
                        is_optimistic(got)
                        and got not in used
                        and got not in new.values()
                        and (demo not in self.keys or self.keys[demo] == fresh_keys.get(got))
                    )
                    new[demo] = got
                if not ok:
                    break
            if ok:
                yield child, new


def _text(steps: Sequence[Step]) -> str:
    return " ".join(f"({' '.join((s.name, *s.args))})" for s in steps)


__all__ = [
    "DemonstrationError",
    "DemonstrationStep",
    "Step",
    "demonstration_examples",
    "operator_vocabulary",
    "parse_step",
]
