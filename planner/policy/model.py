"""The skeleton-search policy network π(a|s, G) (paper, Section "Architecture and Training of the
Skeleton Search Policy", Figure "model_flow").

* State and goal: the ``GraphEncoding`` of (s, G).  Node features and edge features go through
  an MLP each to ``hidden`` (64) channels; two GATv2 layers (``heads`` x ``hidden / heads``,
  the edge embeddings as edge attributes, a residual connection each) give every object its
  contextual embedding.
* Actions: each applicable action is its operator's one-hot (over the checkpoint's operator
  vocabulary) and, per argument slot up to ``max_arity``, the argument's embedding, its raw node
  features and a presence flag; an MLP maps this to ``hidden`` channels.  A multi-head attention
  layer lets each action attend to every object of its own graph; an MLP maps the action's
  embedding and its attention read-out to one logit, and a softmax over the state's applicable
  actions gives π.

``collate`` packs many (graph, actions) pairs into one ``PolicyBatch`` (nodes concatenated, edge
and argument indices offset, a graph index per node and per action: the layout of a
torch_geometric ``Batch``), so that one forward pass scores every child of an expanded node, or
a whole training batch.  This module imports torch; the rest of the planner loads it only when
a learned policy is chosen.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import Tensor, nn

from lazytamp.planner.policy.examples import ActionChoice
from lazytamp.planner.policy.graph import EDGE_FEATURES, NODE_FEATURES, GraphEncoding

with warnings.catch_warnings():
    # torch_geometric's import calls the deprecated torch.jit.script (a FutureWarning per run)
    warnings.simplefilter("ignore", FutureWarning)
    from torch_geometric.nn import GATv2Conv
    from torch_geometric.utils import add_self_loops


@dataclass(frozen=True)
class NetworkShape:
    """The hyperparameters that fix the network's parameter shapes (stored in a checkpoint)."""

    hidden: int = 64
    heads: int = 4
    max_arity: int = 2
    node_features: int = len(NODE_FEATURES)
    edge_features: int = len(EDGE_FEATURES)

    def __post_init__(self) -> None:
        if self.hidden % self.heads:
            raise ValueError(f"hidden size {self.hidden} is not a multiple of {self.heads} heads")
        if self.max_arity < 1:
            raise ValueError(f"max_arity must be at least 1, not {self.max_arity}")

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass(frozen=True)
class PolicyBatch:
    """Graphs and their actions packed for one forward pass.

    ``x`` (N x node features), ``edge_index`` (2 x E, into the concatenated nodes),
    ``edge_attr`` (E x edge features) and ``node_graph`` (N, which graph) are the graphs;
    ``operator`` (A, vocabulary index), ``arguments`` (A x max_arity, concatenated node index or
    -1 for an empty slot) and ``action_graph`` (A, which graph; non-decreasing) the actions."""

    x: Tensor
    edge_index: Tensor
    edge_attr: Tensor
    node_graph: Tensor
    operator: Tensor
    arguments: Tensor
    action_graph: Tensor
    num_graphs: int


def collate(
    items: Sequence[tuple[GraphEncoding, Sequence[ActionChoice]]],
    operators: Sequence[str],
    max_arity: int,
) -> PolicyBatch:
    """One ``PolicyBatch`` of ``items`` (a graph and its applicable actions each).  ValueError
    for an operator outside ``operators`` or an action with more than ``max_arity`` object
    arguments."""
    op_index = {name: i for i, name in enumerate(operators)}
    xs, edges, attrs, node_graph = [], [], [], []
    ops: list[int] = []
    args: list[list[int]] = []
    action_graph: list[int] = []
    offset = 0
    for g, (graph, actions) in enumerate(items):
        n = len(graph.names)
        xs.append(graph.nodes)
        edges.append(graph.edges.reshape(-1, 2) + offset)
        attrs.append(graph.edge_features.reshape(-1, len(EDGE_FEATURES)))
        node_graph.append(np.full(n, g, dtype=np.int64))
        for action in actions:
            i = op_index.get(action.operator)
            if i is None:
                raise ValueError(
                    f"operator {action.operator!r} is not in the model's vocabulary "
                    f"({', '.join(operators)})"
                )
            if len(action.arguments) > max_arity:
                raise ValueError(
                    f"action {action.operator}{action.arguments} has "
                    f"{len(action.arguments)} object arguments; the model reads at most "
                    f"{max_arity}"
                )
            ops.append(i)
            args.append(
                [a + offset for a in action.arguments] + [-1] * (max_arity - len(action.arguments))
            )
            action_graph.append(g)
        offset += n
    return PolicyBatch(
        x=torch.from_numpy(np.concatenate(xs).astype(np.float32, copy=False)),
        edge_index=torch.from_numpy(np.concatenate(edges).T.copy()),
        edge_attr=torch.from_numpy(np.concatenate(attrs).astype(np.float32, copy=False)),
        node_graph=torch.from_numpy(np.concatenate(node_graph)),
        operator=torch.tensor(ops, dtype=torch.long),
        arguments=torch.tensor(args, dtype=torch.long).reshape(-1, max_arity),
        action_graph=torch.tensor(action_graph, dtype=torch.long),
        num_graphs=len(items),
    )


def _mlp(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, outputs))


def _dense(values: Tensor, index: Tensor, groups: int, fill: float) -> tuple[Tensor, Tensor]:
    """Rows of ``values`` grouped by the non-decreasing ``index`` into a padded
    (groups x longest x ...) tensor, and the (groups x longest) mask of real rows."""
    if groups == 1:  # one graph (a single expansion): nothing to pad
        return values.unsqueeze(0), torch.ones((1, len(values)), dtype=torch.bool)
    counts = torch.bincount(index, minlength=groups)
    longest = int(counts.max()) if counts.numel() else 0
    starts = torch.cumsum(counts, 0) - counts
    position = torch.arange(index.numel()) - starts[index]
    out = values.new_full((groups, longest, *values.shape[1:]), fill)
    out[index, position] = values
    mask = torch.zeros((groups, longest), dtype=torch.bool)
    mask[index, position] = True
    return out, mask


class PolicyNetwork(nn.Module):
    """Scores the applicable actions of (state, goal) graphs; see the module docstring."""

    def __init__(self, operators: Sequence[str], shape: NetworkShape | None = None) -> None:
        super().__init__()
        if not operators:
            raise ValueError("the operator vocabulary is empty")
        self.operators = tuple(operators)
        self.shape = shape = shape if shape is not None else NetworkShape()
        h, heads = shape.hidden, shape.heads
        self.node_mlp = _mlp(shape.node_features, h, h)
        self.edge_mlp = _mlp(shape.edge_features, h, h)
        self.gat = nn.ModuleList(
            [
                GATv2Conv(h, h // heads, heads=heads, edge_dim=h, add_self_loops=False)
                for _ in range(2)
            ]
        )
        slot = h + shape.node_features + 1  # argument embedding, raw features, presence
        self.action_mlp = _mlp(len(self.operators) + shape.max_arity * slot, h, h)
        self.query = nn.Linear(h, h)
        self.key = nn.Linear(h, h)
        self.value = nn.Linear(h, h)
        self.attention_out = nn.Linear(h, h)
        self.logit_mlp = _mlp(2 * h, h, 1)

    def embed_objects(self, batch: PolicyBatch) -> Tensor:
        """The contextual object embeddings (N x hidden) after the two GATv2 layers."""
        h: Tensor = self.node_mlp(batch.x)
        e: Tensor = self.edge_mlp(batch.edge_attr)
        # a self-loop per node, its edge attribute the mean of the node's incoming edges' (what
        # GATv2Conv's add_self_loops does), added once for both layers
        edge_index, e = add_self_loops(batch.edge_index, e, fill_value="mean", num_nodes=len(h))
        for conv in self.gat:
            h = h + nn.functional.elu(conv(h, edge_index, edge_attr=e))
        return h

    def embed_actions(self, batch: PolicyBatch, objects: Tensor) -> Tensor:
        """The action embeddings (A x hidden): operator one-hot and per-slot arguments -> MLP."""
        parts = [nn.functional.one_hot(batch.operator, len(self.operators)).to(objects.dtype)]
        present = batch.arguments >= 0
        index = batch.arguments.clamp(min=0)
        for k in range(self.shape.max_arity):
            flag = present[:, k : k + 1].to(objects.dtype)
            parts += [objects[index[:, k]] * flag, batch.x[index[:, k]] * flag, flag]
        return torch.relu(self.action_mlp(torch.cat(parts, dim=1)))

    def attend(self, batch: PolicyBatch, actions: Tensor, objects: Tensor) -> Tensor:
        """Each action's read-out (A x hidden) of multi-head attention over its graph's objects
        (actions and objects padded per graph, so that one batched product covers them all)."""
        b, heads = batch.num_graphs, self.shape.heads
        d = self.shape.hidden // heads
        q, action_mask = _dense(self.query(actions), batch.action_graph, b, 0.0)
        k, object_mask = _dense(self.key(objects), batch.node_graph, b, 0.0)
        v, _ = _dense(self.value(objects), batch.node_graph, b, 0.0)
        q = q.view(b, -1, heads, d).transpose(1, 2)  # B x heads x Amax x d
        k = k.view(b, -1, heads, d).transpose(1, 2)  # B x heads x Nmax x d
        v = v.view(b, -1, heads, d).transpose(1, 2)
        scores = torch.matmul(q, k.transpose(-1, -2)) / math.sqrt(d)  # B x heads x Amax x Nmax
        scores = scores.masked_fill(~object_mask[:, None, None, :], -math.inf)
        read = torch.matmul(torch.softmax(scores, dim=-1), v)  # B x heads x Amax x d
        read = read.transpose(1, 2).reshape(b, -1, heads * d)[action_mask]
        return torch.relu(self.attention_out(read))

    def logits(self, batch: PolicyBatch) -> Tensor:
        """One logit per action (A)."""
        objects = self.embed_objects(batch)
        actions = self.embed_actions(batch, objects)
        read = self.attend(batch, actions, objects)
        out: Tensor = self.logit_mlp(torch.cat([actions, read], dim=1)).squeeze(1)
        return out

    def forward(self, batch: PolicyBatch) -> Tensor:
        """log π(a|s, G) per action (A): a log-softmax over each graph's actions."""
        return log_softmax_per_graph(self.logits(batch), batch.action_graph, batch.num_graphs)


def log_softmax_per_graph(logits: Tensor, graph: Tensor, groups: int) -> Tensor:
    """log-softmax of ``logits`` within each group of the non-decreasing ``graph`` index."""
    dense, mask = _dense(logits, graph, groups, -math.inf)
    out: Tensor = torch.log_softmax(dense, dim=1)[mask]
    return out


def best_actions(log_p: Tensor, graph: Tensor, groups: int) -> Tensor:
    """The index (within its graph's actions) of each graph's most probable action (groups)."""
    dense, _ = _dense(log_p, graph, groups, -math.inf)
    return dense.argmax(dim=1)
