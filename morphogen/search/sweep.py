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

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from morphogen.atomic import atomic_write_text
from morphogen.errors import UsageError
from morphogen.search.evaluation import METRICS, EvalSpec
from morphogen.search.paths import Vary, check_varied_paths, read_genome_data
from morphogen.search.run import SearchRun, check_repeats, describe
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
        per_minute: of those, how many per minute of evaluating (NaN: none ran).
    """

    table: Path
    summary: list[dict[str, Any]]
    files: dict[str, Path]
    evaluated: int
    per_minute: float = math.nan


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


def run_sweep(genome: str | Path, varies: Sequence[Vary], *, out: str | Path,
              repeats: int = 16, task: str = "stairs", seconds: float = 10.0, seed: int = 0,
              fitness: str | None = None, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              client: Any = None, plots: bool = True, fork: bool = True) -> SweepOutcome:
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
        fork: evaluations of one seed that differ only on axes inside modules
            founded during development (:func:`fork_axes`) grow their shared
            prefix once (:mod:`morphogen.fork`; the same embryos, bit for bit);
            False grows every evaluation from one cell.

    Raises:
        GenomeError: a bad genome file.
        UsageError: a bad argument (axes, repeats, task, fitness, a folder
        holding another run).
    """
    from morphogen.search.tasks import registry

    _check_axes(varies)
    check_repeats(repeats)
    data, text = read_genome_data(genome)
    check_varied_paths(data, varies, str(genome))
    label, scene, fit = registry().resolve(task, fitness)
    description = describe("sweep", text, varies=[v.to_json() for v in varies],
                           repeats=repeats, seed=seed, task=label, scene=scene, fitness=fit,
                           seconds=seconds)
    plan = grid(varies, repeats, seed)
    with SearchRun(out, "sweep", description, sweep_columns(varies), resume=resume,
                   progress=progress, scheduler=scheduler, workers=workers,
                   client=client) as run:
        specs, meta = [], {}
        for index, point, rep, s in plan:
            overrides = tuple(o for axis, v in zip(point, varies, strict=True)
                              for o in v.overrides(axis))
            meta[str(index)] = {**dict(overrides), "repeat": rep, "seed": s}
            if run.table.done(str(index)):
                continue
            specs.append(EvalSpec(key=str(index), genome=data, overrides=overrides, seed=s,
                                  scene=scene, fitness=fit, seconds=seconds,
                                  source=str(genome)))
        run.start_progress(len(plan), done=len(plan) - len(specs))
        run.evaluate(families(specs, plan, fork_axes(data, varies)) if fork else specs, meta)
    files = run.finish()
    summary = summarize(run.table, varies, repeats)
    files["summary"] = write_summary(summary, varies, run.folder / "summary.csv")
    if plots:
        from morphogen.search.plots import sweep_plots

        files.update(sweep_plots(summary, varies, run.folder, fitness=fit, task=label,
                                 repeats=repeats))
    return SweepOutcome(table=run.table.path, summary=summary, files=files,
                        evaluated=run.evaluated, per_minute=run.per_minute)


def fork_axes(genome: dict[str, Any], varies: Sequence[Vary]) -> list[bool]:
    """For each axis, whether all its paths lie inside non-root modules, outside
    their ``sa`` blocks: values along it share development until such a module is
    founded (the rule of :mod:`morphogen.fork`)."""
    modules = list((genome.get("development") or {}).get("modules") or {})
    root = modules[0] if modules else None

    def inside(path: str) -> bool:
        parts = path.split(".")
        return (len(parts) >= 4 and parts[:2] == ["development", "modules"]
                and parts[2] in modules and parts[2] != root and parts[3] != "sa")

    return [all(inside(p) for p in v.paths) for v in varies]


def families(specs: Sequence[EvalSpec], plan: Sequence[tuple[int, tuple[int, ...], int, int]],
             forkable: Sequence[bool]) -> list[EvalSpec | tuple[EvalSpec, ...]]:
    """The specs grouped into families: one seed and one value on every axis that
    is not forkable (a family of one is a lone spec), in the order of the first
    member of each."""
    if not any(forkable):
        return list(specs)
    where = {str(index): (tuple(a for a, f in zip(point, forkable, strict=True) if not f), s)
             for index, point, _, s in plan}
    groups: dict[tuple[Any, ...], list[EvalSpec]] = {}
    for spec in specs:
        groups.setdefault(where[spec.key], []).append(spec)
    return [tuple(g) if len(g) > 1 else g[0] for g in groups.values()]


def _check_axes(varies: Sequence[Vary]) -> None:
    """Refuse no axis, a path on two axes, two axes of one short name.

    Raises:
        UsageError: naming ``--vary``.
    """
    if not varies:
        raise UsageError("sweep: give at least one --vary PATH=VALUES")
    paths = [p for v in varies for p in v.paths]
    if len(set(paths)) != len(paths):
        raise UsageError("sweep: a path is in two --vary axes")
    if len({v.label for v in varies}) != len(varies):
        raise UsageError("sweep: two --vary axes have the same short name "
                         f"({', '.join(v.label for v in varies)})")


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
    import io

    cols = [v.label for v in varies] + ["n", "n_ok", "mean", "std", "min", "max"]
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(cols)
    for e in summary:
        w.writerow([e[c] if not isinstance(e[c], float) or not math.isnan(e[c]) else ""
                    for c in cols])
    return atomic_write_text(path, buffer.getvalue())
