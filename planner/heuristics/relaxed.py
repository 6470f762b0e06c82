"""Domain-agnostic heuristics on the delete relaxation: h_add, h_max, h_ff, goal-count.

Paper, Section "Skeleton Search Routines and their Priority Functions": LAZY's A*
priority uses h_add (Bonet and Geffner) computed on the optimistic problem; the
classical planner uses the same code on the grounded task.  The interface is a
plain ``RelaxedTask`` (facts, operators with precondition / add lists and cost,
goal), so any front end can build one:

* derived predicates enter as zero-cost operators (body -> head),
* negative preconditions are ignored,
* each conditional effect becomes its own relaxed operator (precondition plus
  effect condition -> effect); ``origin`` ties it to its ground operator so that
  h_ff counts the operator's cost once.

h_add / h_max are a generalised Dijkstra over facts (per-operator counters of
unreached preconditions, a binary heap, stop once every goal fact is settled);
h_ff extracts a relaxed plan from h_add's best supporters and sums the costs of
its distinct operators.  The kernels are numba-compiled (nopython, cache=True) over
flat CSR arrays; ``warm_up()`` compiles them once (it runs at import, so compile
time never sits inside a timed search).  Dead ends give ``math.inf``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numba
import numpy as np
from numpy.typing import NDArray

from lazytamp.planner.classical.state import State, num_bytes
from lazytamp.planner.deadline import Poll, StopCheck
from lazytamp.planner.heuristics import HEURISTICS, MODE_ADD, MODE_FF, MODE_MAX

if TYPE_CHECKING:
    from lazytamp.planner.classical.grounding import GroundTask

Bits = NDArray[np.uint8]  # a state's facts as little-endian bits
Ints = NDArray[np.int32]
Floats = NDArray[np.float64]
# the kernel's arguments after the state bits: n_facts, the CSR arrays, the mode
KernelArgs = tuple[int, Ints, Ints, Ints, Floats, Ints, Ints, Ints, Ints, Ints, Ints, Ints, int]


@dataclass
class RelaxedOperator:
    pre: tuple[int, ...]
    add: tuple[int, ...]
    cost: float = 1.0
    origin: int = -1  # the ground operator it came from (-1: itself)


@dataclass
class RelaxedTask:
    num_facts: int
    operators: list[RelaxedOperator]
    goal: tuple[int, ...]


# ---------------------------------------------------------------------------
# numba kernels

_F = TypeVar("_F", bound=Callable[..., Any])


def _njit(f: _F) -> _F:
    """``numba.njit(cache=True)``, typed as the function it compiles (numba has no type hints;
    its dispatcher takes the same arguments and returns the same Python values)."""
    return cast(_F, numba.njit(cache=True)(f))


@_njit
def _heap_push(hk: Floats, hv: Ints, size: int, key: float, val: int) -> int:
    i = size
    hk[i] = key
    hv[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return size + 1


@_njit
def _heap_pop(hk: Floats, hv: Ints, size: int) -> tuple[float, int, int]:
    key = hk[0]
    val = hv[0]
    size -= 1
    hk[0] = hk[size]
    hv[0] = hv[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        c = left
        if left + 1 < size and hk[left + 1] < hk[left]:
            c = left + 1
        if hk[i] <= hk[c]:
            break
        hk[c], hk[i] = hk[i], hk[c]
        hv[c], hv[i] = hv[i], hv[c]
        i = c
    return key, val, size


@_njit
def _relaxed(
    packed: Bits,  # uint8[:] state bits, little-endian
    n_facts: int,
    op_npre: Ints,  # int32[n_ops]
    op_add_start: Ints,  # int32[n_ops + 1]
    op_add: Ints,  # int32[:]
    op_cost: Floats,  # float64[n_ops]
    op_origin: Ints,  # int32[n_ops]
    fact_ops_start: Ints,  # int32[n_facts + 1]
    fact_ops: Ints,  # int32[:] operators having the fact as precondition
    op_pre_start: Ints,  # int32[n_ops + 1]
    op_pre: Ints,  # int32[:]
    free_ops: Ints,  # int32[:] operators without precondition
    goal: Ints,  # int32[:]
    mode: int,
) -> float:
    n_ops = op_npre.shape[0]
    inf = np.inf
    cost = np.full(n_facts, inf)
    done = np.zeros(n_facts, np.uint8)
    best = np.full(n_facts, -1, np.int32)
    unsat = op_npre.copy()
    acc = np.zeros(n_ops)
    cap = op_add.shape[0] + n_facts + 1
    hk = np.empty(cap)
    hv = np.empty(cap, np.int32)
    size = 0
    is_goal = np.zeros(n_facts, np.uint8)
    remaining = 0
    for g in goal:
        if is_goal[g] == 0:
            is_goal[g] = 1
            remaining += 1
    for f in range(n_facts):
        if (packed[f >> 3] >> (f & 7)) & 1:
            cost[f] = 0.0
            size = _heap_push(hk, hv, size, 0.0, f)
    for o in free_ops:
        v = op_cost[o]
        for k in range(op_add_start[o], op_add_start[o + 1]):
            a = op_add[k]
            if v < cost[a]:
                cost[a] = v
                best[a] = o
                size = _heap_push(hk, hv, size, v, a)
    while size > 0 and remaining > 0:
        c, f, size = _heap_pop(hk, hv, size)
        if done[f] or c > cost[f]:
            continue
        done[f] = 1
        if is_goal[f]:
            remaining -= 1
            if remaining == 0:
                break
        for k in range(fact_ops_start[f], fact_ops_start[f + 1]):
            o = fact_ops[k]
            if mode == MODE_MAX:
                if c > acc[o]:
                    acc[o] = c
            else:
                acc[o] += c
            unsat[o] -= 1
            if unsat[o] == 0:
                v = acc[o] + op_cost[o]
                for j in range(op_add_start[o], op_add_start[o + 1]):
                    a = op_add[j]
                    if v < cost[a]:
                        cost[a] = v
                        best[a] = o
                        size = _heap_push(hk, hv, size, v, a)
    if remaining > 0:
        return inf
    h = 0.0
    if mode == MODE_ADD:
        for g in goal:  # goal ids are distinct (CompiledRelaxedTask sorts and dedupes them)
            h += cost[g]
        return h
    if mode == MODE_MAX:
        for g in goal:
            if cost[g] > h:
                h = cost[g]
        return h
    # h_ff: relaxed plan from best supporters
    marked_fact = np.zeros(n_facts, np.uint8)
    marked_origin = np.zeros(n_ops, np.uint8)
    stack = np.empty(n_facts + 1, np.int32)
    top = 0
    for g in goal:
        if marked_fact[g] == 0:
            marked_fact[g] = 1
            stack[top] = g
            top += 1
    while top > 0:
        top -= 1
        f = stack[top]
        o = best[f]
        if o < 0:
            continue  # true in the state
        r = op_origin[o]
        if marked_origin[r] == 0:
            marked_origin[r] = 1
            h += op_cost[o]
        for k in range(op_pre_start[o], op_pre_start[o + 1]):
            p = op_pre[k]
            if marked_fact[p] == 0:
                marked_fact[p] = 1
                stack[top] = p
                top += 1
    return h


@_njit
def _pack_ids(ids: NDArray[np.int64], nbytes: int) -> Bits:
    out = np.zeros(nbytes, np.uint8)
    for f in ids:
        out[f >> 3] |= np.uint8(1 << (f & 7))
    return out


# ---------------------------------------------------------------------------
# Compiled relaxed task


class CompiledRelaxedTask:
    """A ``RelaxedTask`` as flat CSR arrays for the numba kernels."""

    def __init__(self, task: RelaxedTask, should_stop: StopCheck | None = None) -> None:
        """One pass over the operators fills the arrays; ``should_stop`` (a deadline) is asked
        every few thousand operators: ``lazytamp.planner.deadline.Interrupted`` when True."""
        poll = Poll(should_stop, 4096)
        n = task.num_facts
        for f in task.goal:
            if not 0 <= f < n:
                raise ValueError(f"goal fact id {f} outside 0..{n - 1}")
        npre: list[int] = []
        pre_flat: list[int] = []
        nadd: list[int] = []
        add_flat: list[int] = []
        costs: list[float] = []
        origin_ids: list[int] = []
        free: list[int] = []
        by_fact: list[list[int]] = [[] for _ in range(n)]
        origins: dict[int, int] = {}
        for i, o in enumerate(task.operators):
            poll()
            pre, add = tuple(dict.fromkeys(o.pre)), tuple(dict.fromkeys(o.add))
            for f in (*pre, *add):
                if not 0 <= f < n:
                    raise ValueError(f"relaxed operator {i}: fact id {f} outside 0..{n - 1}")
            npre.append(len(pre))
            pre_flat.extend(pre)
            nadd.append(len(add))
            add_flat.extend(add)
            costs.append(float(o.cost))
            origin_ids.append(
                origins.setdefault(o.origin if o.origin >= 0 else -1 - i, len(origins))
            )
            if not pre:
                free.append(i)
            for f in pre:
                by_fact[f].append(i)
        poll.now()
        n_ops = len(npre)
        self.num_facts = n
        self.nbytes = num_bytes(n)
        self.op_npre = np.array(npre, dtype=np.int32)
        self.op_pre_start = np.zeros(n_ops + 1, dtype=np.int32)
        self.op_pre_start[1:] = np.cumsum(self.op_npre)
        self.op_pre = np.array(pre_flat, dtype=np.int32)
        self.op_add_start = np.zeros(n_ops + 1, dtype=np.int32)
        self.op_add_start[1:] = np.cumsum(np.array(nadd, dtype=np.int64))
        self.op_add = np.array(add_flat, dtype=np.int32)
        self.op_cost = np.array(costs, dtype=np.float64)
        if np.any(self.op_cost < 0):
            raise ValueError("relaxed operators must have non-negative costs")
        self.op_origin = np.array(origin_ids, dtype=np.int32)
        self.fact_ops_start = np.zeros(n + 1, dtype=np.int32)
        self.fact_ops_start[1:] = np.cumsum(np.array([len(x) for x in by_fact], dtype=np.int64))
        poll.now()
        self.fact_ops = np.array([i for x in by_fact for i in x], dtype=np.int32)
        self.free_ops = np.array(free, dtype=np.int32)
        self.goal = np.array(sorted(set(task.goal)), dtype=np.int32)

    def evaluate_packed(self, packed: Bits, mode: int) -> float:
        return _relaxed(packed, *self._kernel_args(mode))

    def _kernel_args(self, mode: int, op_cost: Floats | None = None) -> KernelArgs:
        return (
            self.num_facts,
            self.op_npre,
            self.op_add_start,
            self.op_add,
            self.op_cost if op_cost is None else op_cost,
            self.op_origin,
            self.fact_ops_start,
            self.fact_ops,
            self.op_pre_start,
            self.op_pre,
            self.free_ops,
            self.goal,
            mode,
        )

    def kernel(self, mode: int) -> Callable[[Bits], float]:
        """A fast closure ``packed bits -> h`` (arguments bound once)."""
        args = self._kernel_args(mode)
        relaxed = _relaxed

        def h(packed: Bits) -> float:
            return relaxed(packed, *args)

        return h

    def costed_kernel(self, mode: int) -> Callable[[Bits, Floats], float]:
        """A closure ``(packed bits, operator costs) -> h``: the same kernel with the operators'
        costs given per call (``float64[n_ops]``, non-negative), for state-dependent costs."""
        relaxed, args = _relaxed, self._kernel_args

        def h(packed: Bits, costs: Floats) -> float:
            return relaxed(packed, *args(mode, costs))

        return h


class RelaxedHeuristic:
    """h_add, h_max or h_ff on a ``RelaxedTask`` (what ``make_heuristic`` returns for them).

    Called with the ids of the facts true in a state; ``with_costs`` evaluates the same state
    with other operator costs (state-dependent costs, ``lazytamp.planner.lazy.optimistic``).
    ``math.inf`` on a (relaxed) dead end.
    """

    def __init__(self, mode: int, task: RelaxedTask, should_stop: StopCheck | None = None) -> None:
        compiled = CompiledRelaxedTask(task, should_stop)
        self._op_cost = compiled.op_cost
        self._kernel = compiled.kernel(mode)
        self._costed = compiled.costed_kernel(mode)
        self._n = task.num_facts
        self._nbytes = compiled.nbytes

    def base_costs(self) -> Floats:
        """A fresh copy of the task's operator costs."""
        return self._op_cost.copy()

    def _pack(self, facts: Iterable[int]) -> Bits:
        ids = np.fromiter(facts, dtype=np.int64)
        n = self._n
        if ids.size and (ids.min() < 0 or ids.max() >= n):
            raise ValueError(f"state fact ids must lie in 0..{n - 1}")
        return _pack_ids(ids, self._nbytes)

    def __call__(self, facts: Iterable[int]) -> float:
        return float(self._kernel(self._pack(facts)))

    def with_costs(self, facts: Iterable[int], costs: Floats) -> float:
        """h with the operators' costs ``costs`` (``float64[n_ops]``, non-negative)."""
        return float(self._costed(self._pack(facts), costs))


def _goal_count(goal: Sequence[int]) -> Callable[[Iterable[int]], float]:
    goals = frozenset(goal)

    def h(facts: Iterable[int]) -> float:
        return float(len(goals.difference(facts)))

    return h


def make_heuristic(
    name: str, task: RelaxedTask, should_stop: StopCheck | None = None
) -> Callable[[Iterable[int]], float]:
    """The heuristic ``name`` (hadd, hmax, hff, goalcount) on ``task``; building it polls
    ``should_stop`` (``lazytamp.planner.deadline.Interrupted``).

    The callable takes the ids of the facts true in a state and returns the
    estimate, ``math.inf`` on a (relaxed) dead end.
    """
    mode = HEURISTICS.get(name)
    if mode is None:
        return _goal_count(task.goal)
    return RelaxedHeuristic(mode, task, should_stop)


# ---------------------------------------------------------------------------
# Classical entry point on bitset states


def relaxed_task_of(task: GroundTask, should_stop: StopCheck | None = None) -> RelaxedTask:
    """The delete relaxation of a ``lazytamp.planner.classical.grounding.GroundTask``."""
    ops: list[RelaxedOperator] = []
    poll = Poll(should_stop, 4096)
    for i, op in enumerate(task.operators):
        poll()
        if op.add or not op.cond_effects:
            ops.append(RelaxedOperator(op.pre, op.add, op.cost, i))
        for ce in op.cond_effects:
            if ce.add:
                ops.append(RelaxedOperator(op.pre + ce.cond, ce.add, op.cost, i))
    for ax in task.axioms:
        ops.append(RelaxedOperator(ax.pos, (ax.head,), 0.0))
    return RelaxedTask(task.num_facts, ops, task.goal)


def make_state_heuristic(
    name: str, task: GroundTask, should_stop: StopCheck | None = None
) -> Callable[[State], float]:
    """Heuristic ``name`` on the bitset states (``lazytamp.planner.classical.state``) of a
    ground task; building it polls ``should_stop`` (``Interrupted``)."""
    mode = HEURISTICS.get(name)
    if mode is None:
        gmask = 0
        for f in task.goal:
            gmask |= 1 << f
        nmask = 0
        for f in task.goal_neg:
            nmask |= 1 << f

        def goal_count(state: State) -> float:
            return float((gmask & ~state).bit_count() + (nmask & state).bit_count())

        return goal_count
    compiled = CompiledRelaxedTask(relaxed_task_of(task, should_stop), should_stop)
    kernel = compiled.kernel(mode)
    nbytes = compiled.nbytes
    frombuffer, uint8 = np.frombuffer, np.uint8

    def h(state: State) -> float:
        return kernel(frombuffer(state.to_bytes(nbytes, "little"), dtype=uint8))

    return h


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels for every mode."""
    tiny = RelaxedTask(2, [RelaxedOperator((0,), (1,), 1.0), RelaxedOperator((), (0,), 1.0)], (1,))
    compiled = CompiledRelaxedTask(tiny)
    writable = _pack_ids(np.array([0], dtype=np.int64), compiled.nbytes)
    readonly = np.frombuffer(b"\x01", dtype=np.uint8)  # what bitset states give
    for mode in (MODE_ADD, MODE_MAX, MODE_FF):
        compiled.kernel(mode)(writable)
        compiled.kernel(mode)(readonly)


warm_up()
