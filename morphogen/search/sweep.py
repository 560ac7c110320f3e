"""Parametric sweeps (the paper's Fig. 6): a grid of genome variants × seeds, on Dask.

Every point of the grid (the product of the ``--vary`` axes) is evaluated
``repeats`` times, with seeds ``seed, seed + 1, ...``: the same seeds at
every point (common random numbers, so that two points differ by their
genome, not by luck). Evaluation ``index`` runs over the points in row-major
order (the first axis slowest) and the repeats innermost.

``DIR/sweep.json`` records what the sweep is; ``--resume`` refuses a folder
holding another sweep, reads ``DIR/results.csv`` back and submits only the
evaluations not in it. When all are done, ``results.csv`` is sorted by index
and ``DIR/summary.csv`` (mean ± std of the fitness per point, over the
evaluations that succeeded) and the pictures are written.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from morphogen.errors import GenomeError
from morphogen.search.evaluation import METRICS, EvalSpec
from morphogen.search.paths import Vary, check_varied_paths, read_genome_data
from morphogen.search.table import ResultsTable, parse_float

RESULT_COLUMNS = ("status", "fitness", *METRICS, "n_cells", "error")


@dataclass
class SweepOutcome:
    """What a finished sweep wrote.

    Attributes:
        table: ``DIR/results.csv``.
        summary: one dict per grid point: the axis texts, ``n``, ``n_ok``,
            ``mean``, ``std`` (sample standard deviation, NaN below 2
            successes), ``min``, ``max``.
        files: every file written, by role.
        evaluated: evaluations run by this call (the others were resumed).
    """

    table: Path
    summary: list[dict[str, Any]]
    files: dict[str, Path]
    evaluated: int


def sweep_columns(varies: Sequence[Vary]) -> list[str]:
    """Header of a sweep's results.csv: key, one column per varied path, seed, results."""
    paths = [p for v in varies for p in v.paths]
    return ["key", *paths, "repeat", "seed", *RESULT_COLUMNS]


def grid(varies: Sequence[Vary], repeats: int, seed: int) -> list[tuple[int, tuple[int, ...],
                                                                     int, int]]:
    """``(index, point, repeat, seed)`` of every evaluation, in index order."""
    out = []
    points = itertools.product(*(range(len(v.values)) for v in varies))
    index = 0
    for point in points:
        for r in range(repeats):
            out.append((index, point, r, seed + r))
            index += 1
    return out


def _describe(genome_text: str, varies: Sequence[Vary], repeats: int, seed: int,
              task: str, scene: Any, fitness: str, seconds: float) -> dict[str, Any]:
    return {"kind": "sweep", "genome_sha256": hashlib.sha256(genome_text.encode()).hexdigest(),
            "varies": [v.to_json() for v in varies], "repeats": repeats, "seed": seed,
            "task": task, "scene": scene, "fitness": fitness, "seconds": seconds}


def check_same_run(folder: Path, name: str, description: dict[str, Any], resume: bool) -> None:
    """Write ``DIR/<name>``, or on resume check that it describes this run.

    Raises:
        GenomeError: the folder holds another run (names what differs), or
        holds results and ``resume`` is False.
    """
    path = folder / name
    if resume and path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as exc:
            raise GenomeError(f"--resume {folder}: {path} is damaged ({exc}); give another "
                              "--out or remove the folder") from None
        if not isinstance(old, dict):
            raise GenomeError(f"--resume {folder}: {path} does not describe a run")
        wanted = json.loads(json.dumps(description))
        diff = [k for k in sorted(set(old) | set(wanted)) if old.get(k) != wanted.get(k)]
        if diff:
            raise GenomeError(f"--resume {folder}: it holds a different run ({', '.join(diff)} "
                              f"differ from {path}); give another --out or the same options")
        return
    if not resume and (folder / "results.csv").exists():
        raise GenomeError(f"--out {folder}: results.csv exists; add --resume to go on with "
                          "that run, or choose another folder")
    folder.mkdir(parents=True, exist_ok=True)
    from morphogen.atomic import atomic_write_text

    atomic_write_text(path, json.dumps(description, indent=2) + "\n")


def run_sweep(genome: str | Path, varies: Sequence[Vary], *, out: str | Path,
              repeats: int = 16, task: str = "stairs", seconds: float = 10.0, seed: int = 0,
              fitness: str | None = None, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              client: Any = None, plots: bool = True) -> SweepOutcome:
    """Run (or resume) a sweep; see the module docstring.

    Args:
        genome: the genome file.
        varies: the axes (:func:`morphogen.search.paths.parse_vary`).
        out: the output folder.
        repeats: evaluations per grid point (seeds ``seed`` ... ``seed +
            repeats - 1``).
        task: task name, scene preset or scene file (see
            :mod:`morphogen.search.tasks`).
        seconds: simulated seconds of each evaluation's physical phase, s.
        seed: first seed.
        fitness: fitness name; default the task's.
        scheduler: ``tcp://HOST:PORT`` of an existing Dask scheduler; None:
            a LocalCluster of ``workers`` processes.
        workers: processes of the LocalCluster (default: one per core).
        resume: go on with the run in ``out``.
        progress: the progress bar on stderr.
        client: an existing ``distributed.Client`` (tests; overrides
            scheduler and workers).
        plots: write the PNG heat map and line plots (needs matplotlib).

    Raises:
        GenomeError: bad input (genome file, path, task, a folder holding
        another run).
    """
    from morphogen.search.progress import EvalProgress
    from morphogen.search.runner import DaskRunner
    from morphogen.search.tasks import registry

    if not varies:
        raise GenomeError("sweep: give at least one --vary PATH=VALUES")
    if repeats < 1:
        raise GenomeError(f"--repeats must be >= 1, got {repeats}")
    paths = [p for v in varies for p in v.paths]
    if len(set(paths)) != len(paths):
        raise GenomeError("sweep: a path is in two --vary axes")
    if len({v.label for v in varies}) != len(varies):
        raise GenomeError("sweep: two --vary axes have the same short name "
                          f"({', '.join(v.label for v in varies)})")
    folder = Path(out)
    data, text = read_genome_data(genome)
    check_varied_paths(data, varies, str(genome))
    label, scene, fit = registry().resolve(task, fitness)
    description = _describe(text, varies, repeats, seed, label, scene, fit, seconds)
    check_same_run(folder, "sweep.json", description, resume)
    table = ResultsTable(folder, sweep_columns(varies), order_key="key")
    table.open(resume=resume)
    plan = grid(varies, repeats, seed)
    specs, meta = [], {}
    for index, point, rep, s in plan:
        overrides = tuple(o for axis, v in zip(point, varies, strict=True)
                          for o in v.overrides(axis))
        meta[str(index)] = {**dict(overrides), "repeat": rep, "seed": s}
        if table.done(str(index)):
            continue
        specs.append(EvalSpec(key=str(index), genome=data, overrides=overrides, seed=s,
                              scene=scene, fitness=fit, seconds=seconds, source=str(genome)))
    done_best = [parse_float(r["fitness"]) for r in table.rows.values() if r["status"] == "ok"]
    bar = EvalProgress(len(plan), done=len(plan) - len(specs),
                       best=max(done_best) if done_best else math.nan, enabled=progress)
    bar.draw(force=True)
    try:
        if specs:
            with DaskRunner(scheduler, workers, client=client) as runner:
                for row in runner.run(specs, token=f"sweep-{uuid.uuid4().hex[:8]}"):
                    table.append({**meta[row["key"]], **row})
                    bar.update(row)
    finally:
        bar.close()
    table.finish()
    summary = summarize(table, varies, repeats)
    files = {"results": table.path, "timings": table.timings, "sweep": folder / "sweep.json",
             "summary": write_summary(summary, varies, folder / "summary.csv")}
    if plots:
        from morphogen.search.plots import sweep_plots

        files.update(sweep_plots(summary, varies, folder, fitness=fit, task=label,
                                 repeats=repeats))
    return SweepOutcome(table=table.path, summary=summary, files=files, evaluated=len(specs))


def summarize(table: ResultsTable, varies: Sequence[Vary], repeats: int) -> list[dict[str, Any]]:
    """Mean ± std of the fitness per grid point (successful evaluations only)."""
    out = []
    for pi, point in enumerate(itertools.product(*(range(len(v.values)) for v in varies))):
        rows = [table.rows.get(str(pi * repeats + r)) for r in range(repeats)]
        rows_ok = [r for r in rows if r is not None and r["status"] == "ok"]
        f = np.array([parse_float(r["fitness"]) for r in rows_ok])
        entry: dict[str, Any] = {v.label: v.texts[a] for v, a in zip(varies, point, strict=True)}
        entry["point"] = point
        entry.update(n=sum(r is not None for r in rows), n_ok=len(rows_ok),
                     mean=float(f.mean()) if len(f) else math.nan,
                     std=float(f.std(ddof=1)) if len(f) >= 2 else math.nan,
                     min=float(f.min()) if len(f) else math.nan,
                     max=float(f.max()) if len(f) else math.nan)
        out.append(entry)
    return out


def write_summary(summary: list[dict[str, Any]], varies: Sequence[Vary], path: Path) -> Path:
    """``summary.csv``: the axis values, n, n_ok, mean, std, min, max per point."""
    import csv

    cols = [v.label for v in varies] + ["n", "n_ok", "mean", "std", "min", "max"]
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for e in summary:
            w.writerow([e[c] if not isinstance(e[c], float) or not math.isnan(e[c]) else ""
                        for c in cols])
    return path
