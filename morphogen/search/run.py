"""The skeleton of a sweep or a search: output folder, results table, progress bar, Dask.

:mod:`morphogen.search.sweep` and :mod:`morphogen.search.evolve` differ in
what they evaluate; everything around the evaluations is here, once:

- ``DIR/<kind>.json`` describes the run; ``--resume`` refuses a folder
  holding another run, and a fresh run refuses a folder holding results
  (:func:`check_same_run`);
- ``DIR/results.csv`` and ``DIR/timings.csv`` (:class:`ResultsTable`),
  read back on resume;
- the progress bar, counting the evaluations found on resume as done;
- one Dask client (:class:`DaskRunner`), started on the first batch that
  has something to evaluate (a finished run resumed starts none), closed
  when the run ends.

Use::

    with SearchRun(folder, "sweep", description, columns, resume=..., ...) as run:
        run.start_progress(total, done)
        run.evaluate(specs, meta)          # as often as there are batches
    files = run.finish()                   # results.csv sorted; the files by role
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from morphogen.errors import UsageError
from morphogen.search.evaluation import EvalSpec
from morphogen.search.table import ResultsTable, parse_float


def describe(kind: str, genome_text: str, **fields: Any) -> dict[str, Any]:
    """What ``DIR/<kind>.json`` records: the kind, the genome file's SHA-256, ``fields``."""
    return {"kind": kind, "genome_sha256": hashlib.sha256(genome_text.encode()).hexdigest(),
            **fields}


def check_repeats(repeats: int) -> None:
    """Refuse fewer than one evaluation per point or candidate.

    Raises:
        UsageError: naming ``--repeats``.
    """
    if repeats < 1:
        raise UsageError(f"--repeats must be >= 1, got {repeats}")


def check_same_run(folder: Path, name: str, description: dict[str, Any], resume: bool) -> None:
    """Write ``DIR/<name>``, or on resume check that it describes this run.

    Raises:
        UsageError: the folder holds another run (names what differs), or
        holds results and ``resume`` is False.
    """
    path = folder / name
    if resume and path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as exc:
            raise UsageError(f"--resume {folder}: {path} is damaged ({exc}); give another "
                             "--out or remove the folder") from None
        if not isinstance(old, dict):
            raise UsageError(f"--resume {folder}: {path} does not describe a run")
        wanted = json.loads(json.dumps(description))
        diff = [k for k in sorted(set(old) | set(wanted)) if old.get(k) != wanted.get(k)]
        if diff:
            raise UsageError(f"--resume {folder}: it holds a different run ({', '.join(diff)} "
                             f"differ from {path}); give another --out or the same options")
        return
    if not resume and (folder / "results.csv").exists():
        raise UsageError(f"--out {folder}: results.csv exists; add --resume to go on with "
                         "that run, or choose another folder")
    folder.mkdir(parents=True, exist_ok=True)
    from morphogen.atomic import atomic_write_text

    atomic_write_text(path, json.dumps(description, indent=2) + "\n")


class SearchRun:
    """One sweep or search in its output folder, for the duration of a ``with`` block.

    Entering checks or writes ``DIR/<kind>.json`` and opens the results
    table; leaving closes the Dask client (if one was started) and the
    progress bar, also on an error (what finished is in the table for
    ``--resume``).

    Args:
        folder: the output folder (``--out``).
        kind: ``"sweep"`` or ``"evolve"``: names ``DIR/<kind>.json`` and the
            Dask keys.
        description: what the run is (:func:`describe`).
        columns: the header of ``results.csv``.
        resume: go on with the run in ``folder``.
        progress: draw the progress bar on stderr.
        scheduler, workers, client: where evaluations run (see
            :class:`morphogen.search.runner.DaskRunner`).

    Attributes:
        table: the results table (open inside the block).
        evaluated: evaluations run by this call (the others were resumed).
        evaluate_seconds: wall seconds spent in :meth:`evaluate` (the cluster's start
            included), s.
    """

    def __init__(self, folder: str | Path, kind: str, description: dict[str, Any],
                 columns: Sequence[str], *, resume: bool = False, progress: bool = True,
                 scheduler: str | None = None, workers: int | None = None,
                 client: Any = None) -> None:
        self.folder = Path(folder)
        self.kind = kind
        self.description = description
        self.resume = resume
        self.progress = progress
        self.where: dict[str, Any] = {"scheduler": scheduler, "workers": workers, "client": client}
        self.table = ResultsTable(self.folder, columns, order_key="key")
        self.evaluated = 0
        self.evaluate_seconds = 0.0
        self._token = f"{kind}-{uuid.uuid4().hex[:8]}"
        self._stack = contextlib.ExitStack()
        self._runner: Any = None
        self._bar: Any = None

    @property
    def record(self) -> Path:
        """``DIR/<kind>.json``."""
        return self.folder / f"{self.kind}.json"

    def __enter__(self) -> SearchRun:
        check_same_run(self.folder, self.record.name, self.description, self.resume)
        self.table.open(resume=self.resume)
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self._stack.close()
        finally:
            if self._bar is not None:
                self._bar.close()

    def start_progress(self, total: int, done: int) -> None:
        """Draw the bar: ``total`` evaluations, ``done`` of them found in the table."""
        from morphogen.search.progress import EvalProgress

        best = [parse_float(r["fitness"]) for r in self.table.rows.values()
                if r["status"] == "ok"]
        self._bar = EvalProgress(total, done=done, best=max(best) if best else math.nan,
                                 enabled=self.progress)
        self._bar.draw(force=True)

    def evaluate(self, specs: Sequence[EvalSpec | tuple[EvalSpec, ...]],
                 meta: Mapping[str, Mapping[str, Any]],
                 batch: str | None = None) -> None:
        """Run ``specs`` on Dask; append each row, with its ``meta[key]`` cells, as it finishes.

        Args:
            specs: the evaluations not yet in the table (none: nothing starts); a
                tuple is a family sharing a development prefix (one task).
            meta: the table cells each key adds to its result row (varied
                values, seed, ...).
            batch: names this batch in the Dask keys (a generation), if several.
        """
        if not specs:
            return
        t0 = time.perf_counter()
        try:
            self._evaluate(specs, meta, batch)
        finally:
            self.evaluate_seconds += time.perf_counter() - t0

    @property
    def per_minute(self) -> float:
        """Evaluations this call ran per minute of :meth:`evaluate` (NaN: none ran)."""
        if not self.evaluated or self.evaluate_seconds <= 0:
            return math.nan
        return 60.0 * self.evaluated / self.evaluate_seconds

    def _evaluate(self, specs: Sequence[EvalSpec | tuple[EvalSpec, ...]],
                  meta: Mapping[str, Mapping[str, Any]], batch: str | None) -> None:
        if self._runner is None:
            from morphogen.search.runner import DaskRunner

            self._runner = self._stack.enter_context(DaskRunner(**self.where))
        token = self._token if batch is None else f"{self._token}-{batch}"
        for row in self._runner.run(specs, token=token):
            self.table.append({**meta[row["key"]], **row})
            if self._bar is not None:
                self._bar.update(row)
            self.evaluated += 1

    def finish(self) -> dict[str, Path]:
        """Sort ``results.csv`` by key; the files every run writes, by role."""
        self.table.finish()
        return {"results": self.table.path, "timings": self.table.timings,
                self.kind: self.record}
