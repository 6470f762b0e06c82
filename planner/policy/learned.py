"""The learned skeleton-search policy π(a|s, G) (paper, Section "Architecture and Training of the
Skeleton Search Policy"), as LevinTS reads it (Section "Skeleton Search Routines and their
Priority Functions", Eq. levin).

``GATPolicy.probabilities(node, children)`` encodes the node's state (with the goal) through the
problem's ``encoder``, turns each child's action into an ``ActionChoice`` and scores all of them
in one forward pass of the ``PolicyNetwork``.  It is registered in ``POLICIES`` as "gat"
(``LazyConfig.policy = "gat"``, ``LazyConfig.model`` the checkpoint; None means the packaged
default).  A checkpoint is loaded once per file (and modification time) per process, and the
factory sets torch to one thread: the policy is built inside a run's worker process, one of
several on the machine.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from lazytamp.planner.policy.checkpoint import CheckpointInfo, load_model, resolve_model
from lazytamp.planner.policy.examples import ActionChoice, action_choices
from lazytamp.planner.policy.graph import GraphEncoding, StateEncoder
from lazytamp.planner.policy.model import PolicyNetwork, collate

if TYPE_CHECKING:
    from lazytamp.planner.structs import PDDLStreamProblem

_LOADED: dict[tuple[Path, int], tuple[PolicyNetwork, CheckpointInfo]] = {}


def cached_model(path: Path) -> tuple[PolicyNetwork, CheckpointInfo]:
    """The network and info of the checkpoint at ``path``, loaded once per file version."""
    resolved = path.resolve()
    key = (resolved, resolved.stat().st_mtime_ns)
    found = _LOADED.get(key)
    if found is None:
        found = _LOADED[key] = load_model(resolved)
    return found


class GATPolicy:
    """π(a|s, G) from a ``PolicyNetwork`` over the graph encoding of each expanded node."""

    name = "gat"

    def __init__(
        self, encoder: StateEncoder, model: PolicyNetwork, info: CheckpointInfo | None = None
    ) -> None:
        self.encoder = encoder
        self.model = model.eval()
        self.info = info

    def distributions(
        self, items: Sequence[tuple[GraphEncoding, Sequence[ActionChoice]]]
    ) -> list[list[float]]:
        """π over the actions of each (graph, actions) item, all scored in one forward pass."""
        batch = collate(items, self.model.operators, self.model.shape.max_arity)
        with torch.inference_mode():
            log_p = self.model(batch)
        flat = log_p.double().exp().tolist()
        out, start = [], 0
        for _, actions in items:
            p = flat[start : start + len(actions)]
            z = math.fsum(p)  # renormalised in double precision: the float32 sum is 1 +- 1e-7
            out.append([x / z for x in p])
            start += len(actions)
        return out

    def probabilities(self, node: Any, children: Sequence[Any]) -> list[float]:
        """π(a|s, G) for each child of ``node`` (same order); sums to 1."""
        if not children:
            return []
        graph = self.encoder(node.state)
        actions = action_choices(graph, [(c.action.name, c.action.args) for c in children])
        return self.distributions([(graph, actions)])[0]


def gat_policy(problem: PDDLStreamProblem | None = None, model: str | None = None) -> GATPolicy:
    """The "gat" policy for ``problem`` from checkpoint ``model`` (None: "default").
    ValueError when the problem's domain has no graph encoding, or names an operator the
    checkpoint does not know; ``CheckpointError`` (a ValueError) for a bad checkpoint."""
    if problem is None or problem.encoder is None:
        domain = "" if problem is None else f" {problem.domain.name!r}"
        raise ValueError(
            f"policy 'gat' reads a graph encoding of the state, and the domain{domain} has none "
            "(its plugin has no encode hook)"
        )
    torch.set_num_threads(1)
    path = resolve_model(model)
    network, info = cached_model(path)
    unknown = [a.name for a in problem.domain.actions if a.name not in network.operators]
    if unknown:
        raise ValueError(
            f"{path}: the model knows the operators {', '.join(network.operators)}; "
            f"the domain {problem.domain.name!r} also has {', '.join(unknown)}"
        )
    return GATPolicy(problem.encoder, network, info)
