"""The ``ray`` executor of an evaluation: each run a Ray task on a cluster.

``lazytamp evaluate --executor ray --address HOST:PORT`` sends every (problem, configuration,
seed) as one Ray task of one CPU (``run_on_node``), at most ``workers`` at a time (default:
the cluster's CPUs).  The task carries the problem document (read here), the configuration
and a checkpoint file the configuration names (``lazytamp.server.ray_cluster.ShippedModel``),
runs LAZY (Algorithm 1) and the replay there (``runs.execute_document``) and returns the row
with the solution, whose plan is written here; nothing of a run is read from this machine's
disk on a node.  Rows are yielded as tasks finish, the same rows as the local executor's for
the same seeds.  A task whose worker or node dies is done again once (Ray's ``max_retries``),
then recorded ``crashed``; a run still going ``grace`` seconds past its limit is cancelled
(``ray.cancel(force=True)``) and recorded ``killed``.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from collections.abc import Iterator, Sequence
from typing import Any, cast

from lazytamp.server.evaluation.executor import _grace
from lazytamp.server.evaluation.runs import (
    RunRow,
    RunTask,
    execute_document,
    failed_row,
    read_document,
    write_plan,
)
from lazytamp.server.ray_cluster import (
    ShippedModel,
    cluster_cpus,
    connect,
    ship_model,
    start_warm_up,
    unpack_model,
)

RETRIES = 1  # a task whose worker or node died is done again this many times
# what a run imports, imported ahead by a warm-up task per CPU (as the local executor's
# forkserver does once), besides the evaluation's own preload (its domains and policies)
WARM_MODULES = ["lazytamp.server.evaluation.runs", "lazytamp.domains.solve"]


def run_on_node(
    task: RunTask, data: Any, shipped: ShippedModel | None
) -> tuple[RunRow, dict[str, Any] | None, str]:
    """The Ray task: one run on the node it landed on; the row, the solution and the node's
    id."""
    import ray

    if shipped is not None:
        from lazytamp.server.models import SolverConfig

        config = SolverConfig.model_validate_json(task.config_json)
        config = config.model_copy(update={"model": unpack_model(shipped)})
        task = dataclasses.replace(task, config_json=config.model_dump_json())
    row, solution = execute_document(task, data)
    return row, solution, str(ray.get_runtime_context().get_node_id())


def _model_of(config_json: str) -> str | None:
    from lazytamp.server.models import SolverConfig

    model = SolverConfig.model_validate_json(config_json).lazy_config().model
    return None if model is None else str(model)


class RayExecutor:
    """Runs on the Ray cluster at ``address``, ``workers`` tasks at a time (None: its CPUs)."""

    def __init__(
        self,
        workers: int | None = None,
        preload: Sequence[str] = (),
        grace: float | None = None,
        address: str | None = None,
    ) -> None:
        """``preload``: modules a run needs, imported ahead by one warm-up task per CPU (Ray
        reuses their worker processes for the runs); ``grace``: seconds a run may go past its
        limit (None: as the local executor)."""
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.ray = connect(address)
        self.workers = workers or cluster_cpus(self.ray)
        self.grace = grace
        self.remote = self.ray.remote(num_cpus=1, max_retries=RETRIES)(run_on_node)
        self.nodes: dict[str, int] = {}  # runs per node, as the tasks reported it
        self._models: dict[str, Any] = {}  # config JSON -> its shipped model's object ref
        modules = [*WARM_MODULES, *preload]
        self._warming = start_warm_up(self.ray, modules, min(self.workers, cluster_cpus(self.ray)))

    def _shipped(self, config_json: str) -> Any:
        """The object ref of the checkpoint a configuration ships (put in the store once)."""
        if config_json not in self._models:
            shipped = ship_model(_model_of(config_json))
            self._models[config_json] = None if shipped is None else self.ray.put(shipped)
        return self._models[config_json]

    def _submit(self, task: RunTask) -> Any:
        """The task's object ref; OSError/ValueError when its document cannot be read."""
        data = read_document(task)
        return self.remote.remote(task, data, self._shipped(task.config_json))

    def run(self, tasks: Sequence[RunTask]) -> Iterator[RunRow]:
        ray = self.ray
        queue = list(reversed(tasks))
        live: dict[Any, tuple[RunTask, float]] = {}  # object ref -> task, submitted
        try:
            while queue or live:
                while queue and len(live) < self.workers:
                    task = queue.pop()
                    started = time.monotonic()
                    try:
                        live[self._submit(task)] = (task, started)
                    except (OSError, ValueError) as exc:
                        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
                        yield failed_row(task, "error", detail, time.monotonic() - started)
                if not live:
                    continue
                ready, _ = ray.wait(list(live), num_returns=1, timeout=1.0)
                for ref in ready:
                    task, started = live.pop(ref)
                    yield self._collect(ref, task, started)
                yield from self._cancel_overdue(live)
        finally:
            for ref in live:
                ray.cancel(ref, force=True)

    def _collect(self, ref: Any, task: RunTask, started: float) -> RunRow:
        exceptions = self.ray.exceptions
        try:
            # what ``execute`` returns (Ray's ``get`` is untyped)
            got = cast(tuple[RunRow, dict[str, Any] | None, str], self.ray.get(ref))
        except exceptions.TaskCancelledError:
            return failed_row(
                task, "killed", "the Ray task was cancelled", time.monotonic() - started
            )
        except exceptions.RayTaskError as exc:  # the task's own code raised (execute never does)
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[-1]
            return failed_row(task, "error", first, time.monotonic() - started)
        except exceptions.RayError as exc:  # its worker or node died, also on the retry
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            return failed_row(
                task,
                "crashed",
                f"the Ray task's worker died ({type(exc).__name__}: {first})",
                time.monotonic() - started,
            )
        row, solution, node = got
        self.nodes[node] = self.nodes.get(node, 0) + 1
        try:
            write_plan(task, solution)
        except OSError as exc:
            row = dataclasses.replace(row, message=f"the plan could not be written: {exc}")
        return row

    def _cancel_overdue(self, live: dict[Any, tuple[RunTask, float]]) -> Iterator[RunRow]:
        now = time.monotonic()
        for ref, (task, started) in list(live.items()):
            grace = _grace(task.time_limit) if self.grace is None else self.grace
            if now - started > task.time_limit + grace:
                self.ray.cancel(ref, force=True)
                del live[ref]
                yield failed_row(
                    task,
                    "killed",
                    f"still running {now - started:.0f} s after it was sent (time limit"
                    f" {task.time_limit:g} s): its Ray task cancelled",
                    now - started,
                )
