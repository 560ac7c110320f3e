"""Evaluations on Dask: an embedded LocalCluster by default, or an existing cluster.

No job queue of our own: every evaluation is one ``Client.submit`` of
:func:`morphogen.search.evaluation.evaluate_spec` (a family sharing a
development prefix, one of ``evaluate_family``) and results are taken in
completion order from ``distributed.as_completed``. Fault tolerance is the
scheduler's: a worker that dies mid-evaluation has its tasks rescheduled on
another worker (a Nanny restarts the dead process in a LocalCluster); a task
that kills ``distributed.scheduler.allowed-failures`` (3) workers comes back
as ``KilledWorker`` and is recorded as a failed evaluation.

Workers of an existing cluster (``--scheduler tcp://HOST:PORT``) need
morphogen installed (same version) and see the genome as plain data only.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from morphogen.search.evaluation import EvalSpec, evaluate_family, evaluate_spec

#: How long to try reaching an existing scheduler before giving up.
CONNECT_TIMEOUT = "10s"


class DaskRunner:
    """A Dask client for the duration of a ``with`` block.

    Args:
        scheduler: address of an existing scheduler (``tcp://HOST:PORT``);
            None starts a LocalCluster of ``workers`` processes, one thread
            each, on 127.0.0.1.
        workers: worker processes of the embedded cluster (default: one
            per core).
        client: an existing ``distributed.Client`` to use instead (tests).
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 client: Any = None) -> None:
        self.scheduler = scheduler
        self.workers = workers or os.cpu_count() or 1
        self.client = client
        self._own: list[Any] = []

    def __enter__(self) -> DaskRunner:
        if self.client is not None:
            return self
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            self.client = Client(self.scheduler, timeout=CONNECT_TIMEOUT)
        else:
            import dask

            # the workers' statistical profiler samples the running thread 100 times a
            # second; on 2 shared cores it cost a third of the throughput of 2 workers
            # (13.6 -> 21.4 evaluations/min without it, tools/bench_dask.py)
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                       processes=True, host="127.0.0.1", scheduler_port=0,
                                       dashboard_address=":0", silence_logs=logging.ERROR)
            self._own.append(cluster)
            self.client = Client(cluster)
        self._own.insert(0, self.client)
        return self

    def __exit__(self, *exc: object) -> None:
        for thing in self._own:
            try:
                thing.close()
            except Exception:  # closing after a failure must not hide it
                pass
        self._own.clear()

    @property
    def n_workers(self) -> int:
        """Workers the scheduler knows now."""
        return len(self.client.scheduler_info(n_workers=-1)["workers"]) if self.client else 0

    def run(self, specs: Sequence[EvalSpec | tuple[EvalSpec, ...]], token: str,
            function: Callable[[EvalSpec], dict[str, Any]] = evaluate_spec,
            ) -> Iterator[dict[str, Any]]:
        """Submit every spec; yield result rows as they finish (completion order).

        Args:
            specs: the evaluations (their keys unique); a tuple of specs is a
                family of one seed sharing a development prefix, one task of
                :func:`morphogen.search.evaluation.evaluate_family`.
            token: prefix making the Dask keys unique to this run.
            function: the evaluation of a single spec (picklable by reference).

        Yields:
            One row per spec; a task lost to ``KilledWorker`` yields a failed
            row for each of its specs (any other Dask error, e.g. a lost
            scheduler, raises: what finished is already in the table,
            ``--resume`` goes on).
        """
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        if not specs:
            return
        assert self.client is not None, "use DaskRunner in a with block"
        futures = {}
        for unit in specs:
            family = unit if isinstance(unit, tuple) else (unit,)
            fn: Callable[..., Any] = evaluate_family if isinstance(unit, tuple) else function
            fut = self.client.submit(fn, unit, key=f"{token}-{family[0].key}", pure=False)
            futures[fut] = family
        done = as_completed(list(futures))
        for fut in done:
            family = futures.pop(fut)
            try:
                result = fut.result()
                rows = result if isinstance(result, list) else [result]
            except KilledWorker as exc:  # it killed several workers: record, go on
                rows = [{"key": spec.key, "status": "failed", "fitness": float("nan"),
                         "error": f"dask: {type(exc).__name__}: {exc}"[:400]}
                        for spec in family]
            fut.release()
            yield from rows
