"""Evolutionary search: CMA-ES over a genome's continuous genes plus body-plan mutations.

Each generation CMA-ES (the ``cma`` package, ask/tell) proposes
``population`` points in the normalised gene space [0, 1]^n (see
:mod:`morphogen.search.genes`). Candidate 0 keeps the current body plan; each
other candidate gets, with probability ``structure_rate``, a mutated copy of
it (one operator of :mod:`morphogen.search.bodyplan`). Every candidate is
evaluated ``repeats`` times (seeds ``seed`` ... ``seed + repeats - 1``, the
same for all candidates), on Dask; its score is the mean fitness (or, with
``score``, the lower quartile or the worst: robust to development) when every
repeat succeeded, else it has failed. With ``failed_repeat="worst"`` a failed
repeat (a run that blew up or raised) instead counts as the lowest fitness
of the generation's successful runs: over many seeds one integrator
accident then costs a candidate one poor body rather than its place, while
a genome that blows up often still sinks. CMA-ES is told the scores (failed
candidates rank below the generation's worst). A mutated plan becomes the
current plan when its candidate is the generation's best and beats every
candidate before it. The search stops when ``budget`` evaluations are spent
(whole generations only) or CMA-ES stops.

All randomness comes from one ``numpy.random.Generator`` seeded by ``seed``:
CMA-ES samples through it (option ``randn``), and so do the mutations. So a
run is a deterministic function of its inputs and of the fitness values;
``--resume`` replays the run from the start, taking every evaluation found in
``results.csv`` (its fitness read back bit for bit) and running only the rest.
Each row carries its candidate's genome hash, so a replay that diverged from
the recorded run is detected instead of mixing two runs.

Writes ``DIR/results.csv`` (one row per evaluation), ``DIR/generations.csv``,
``DIR/best_1.yaml`` ... (the best genomes, valid genome files; ``best.yaml``
is the first), ``DIR/mean.yaml`` and ``DIR/evolve.png``. ``mean.yaml`` is
the search distribution's mean (CMA-ES's ``xfavorite``) on the current body
plan: when a score is noisy (a mean over a few development seeds) the best
scored candidate is picked partly for its luck on those seeds (the winner's
curse), and the mean, which no single lucky score moved, is the better guess
of a genome that carries over to other seeds. It was never evaluated itself:
measure it on held-out seeds (``tools/walk_seeds.py``).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from morphogen.atomic import atomic_savefig, atomic_write_text
from morphogen.errors import UsageError
from morphogen.search.bodyplan import BodyPlan
from morphogen.search.evaluation import METRICS, EvalSpec
from morphogen.search.genes import Gene, find_genes, set_genes
from morphogen.search.paths import plain, read_genome_data
from morphogen.search.run import SearchRun, check_repeats, describe
from morphogen.search.table import parse_float


@dataclass
class Candidate:
    """One genome of a generation.

    Attributes:
        generation, index: where it is.
        x: normalised gene coordinates (CMA-ES's point, as ``ask`` gave it).
        plan: its body plan; ``operator``: the mutation that made it ('' if none).
        data: the full genome data.
        digest: first 16 hex digits of the SHA-256 of its canonical JSON.
        score: mean fitness over the repeats (NaN: failed).
        rows: its results.csv rows, one per repeat.
    """

    generation: int
    index: int
    x: np.ndarray
    plan: BodyPlan
    operator: str
    data: dict[str, Any]
    digest: str
    score: float = math.nan
    rows: list[dict[str, str]] = field(default_factory=list)


@dataclass
class EvolveOutcome:
    """What a finished search wrote: best score, its file, every file, counts."""

    best_score: float
    best_file: Path | None
    files: dict[str, Path]
    generations: int
    evaluations: int
    evaluated: int
    #: evaluations run by this call per minute of evaluating (NaN: none ran)
    per_minute: float = math.nan


def _digest(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def evolve_columns(genes: Sequence[Gene]) -> list[str]:
    """Header of a search's results.csv: where each evaluation is, its genome, its genes."""
    return ["key", "generation", "candidate", "repeat", "seed", "genome", "operator", "plan",
            *[g.name for g in genes], "status", "fitness", *METRICS, "n_cells", "error"]


@dataclass
class Search:
    """One search: what it is (fixed) and where it stands (updated each generation).

    Attributes:
        genes: the continuous genes; ``base``: the genome file's plain data.
        population, repeats, seed, structure_rate: as :func:`run_evolve`'s.
        spec: the :class:`EvalSpec` fields every evaluation shares (scene,
            fitness, seconds, source).
        es: the ``cma.CMAEvolutionStrategy``; ``rng``: the run's one generator.
        plan: the current body plan; ``best_ever``: the best score so far.
        ranking: the best candidate of each distinct genome, by digest.
        history: one row per generation told (``generations.csv``).
    """

    genes: list[Gene]
    base: dict[str, Any]
    population: int
    repeats: int
    seed: int
    structure_rate: float
    spec: dict[str, Any]
    es: Any
    rng: np.random.Generator
    plan: BodyPlan
    best_ever: float = -math.inf
    ranking: dict[str, Candidate] = field(default_factory=dict)
    history: list[dict[str, Any]] = field(default_factory=list)

    score: str = "mean"
    failed_repeat: str = "fail"
    #: The development seed of each repeat (default ``seed`` ... ``seed + repeats - 1``).
    eval_seeds: tuple[int, ...] = ()

    def seed_of(self, repeat: int) -> int:
        """The development seed of the ``repeat``-th evaluation of every candidate."""
        return self.eval_seeds[repeat] if self.eval_seeds else self.seed + repeat

    def key(self, cand: Candidate, repeat: int) -> str:
        """The results.csv key of one evaluation of ``cand``."""
        return str((cand.generation * self.population + cand.index) * self.repeats + repeat)


def propose(search: Search, gen: int) -> list[Candidate]:
    """Ask CMA-ES for a generation's points; mutate body plans (candidate 0 keeps it)."""
    cands = []
    for k, x in enumerate(search.es.ask()):
        cand_plan, op = search.plan, ""
        if k > 0 and search.rng.random() < search.structure_rate:
            cand_plan, op = search.plan.mutate(search.rng)
        data = genome_at(search, cand_plan, [float(v) for v in x])
        cands.append(Candidate(gen, k, np.asarray(x), cand_plan, op, data, _digest(data)))
    return cands


def genome_at(search: Search, plan: BodyPlan, x: Sequence[float]) -> dict[str, Any]:
    """The plain genome data of ``plan`` with the genes at normalised coordinates
    ``x`` (CMA-ES's point; a dummy last coordinate of a one-gene search is ignored)."""
    data = plain(search.base)
    plan.apply(data, rename=False)
    set_genes(data, search.genes, x[: len(search.genes)])
    plan.rename_groups(data)
    return data


def evaluate(run: SearchRun, search: Search, cands: Sequence[Candidate]) -> None:
    """Evaluate every candidate ``repeats`` times; set its ``rows`` and ``score``.

    Evaluations already in the table (``--resume``) are taken from it, after
    checking that they are of the genome this replay proposes.

    Raises:
        UsageError: a resumed row of another genome (the run is not the same).
    """
    specs, meta = [], {}
    for c in cands:
        cells = {"genome": c.digest, "operator": c.operator, "plan": c.plan.text(),
                 **{g.name: g.value(float(xi))
                    for g, xi in zip(search.genes, c.x, strict=False)}}
        for r in range(search.repeats):
            key = search.key(c, r)
            meta[key] = {"generation": c.generation, "candidate": c.index, "repeat": r,
                         "seed": search.seed_of(r), **cells}
            if run.table.done(key):
                if run.table.rows[key]["genome"] != c.digest:
                    raise UsageError(f"--resume {run.folder}: evaluation {key} of "
                                     "results.csv is of another genome than this replay "
                                     "proposes (the run is not the same)")
                continue
            specs.append(EvalSpec(key=key, genome=c.data, seed=search.seed_of(r),
                                  **search.spec))
    run.evaluate(specs, meta, batch=str(cands[0].generation) if cands else None)
    for c in cands:
        c.rows = [run.table.rows[search.key(c, r)] for r in range(search.repeats)]
    fitness = [[parse_float(r["fitness"]) if r["status"] == "ok" else math.nan
                for r in c.rows] for c in cands]
    for c, scores in zip(cands, fill_failed(fitness, search.failed_repeat), strict=True):
        c.score = math.nan if any(map(math.isnan, scores)) else reduce_repeats(scores,
                                                                               search.score)


def tell(search: Search, gen: int, cands: Sequence[Candidate]) -> None:
    """Tell CMA-ES the scores; adopt the best plan if it beats all; add the generation row.

    Failed candidates cost one more than the generation's worst success.
    """
    finite = [c.score for c in cands if not math.isnan(c.score)]
    worst = min(finite) if finite else 0.0
    search.es.tell([c.x for c in cands],
                   [-c.score if not math.isnan(c.score) else -worst + 1.0 for c in cands])
    top = max(cands, key=lambda c: -math.inf if math.isnan(c.score) else c.score)
    if not math.isnan(top.score) and top.score > search.best_ever:
        search.plan = top.plan
        search.best_ever = top.score
    for c in cands:
        if not math.isnan(c.score) and (c.digest not in search.ranking
                                        or search.ranking[c.digest].score < c.score):
            search.ranking[c.digest] = c
    lam = len(cands)
    search.history.append({"generation": gen, "evaluations": (gen + 1) * lam * search.repeats,
                           "best": max(finite) if finite else math.nan,
                           "mean": float(np.mean(finite)) if finite else math.nan,
                           "failed": lam - len(finite), "best_so_far": search.best_ever,
                           "sigma": float(search.es.sigma), "plan": search.plan.text()})


#: How a candidate's repeats make its score: their mean, lower quartile or worst.
SCORES = ("mean", "q25", "min")


#: What a failed repeat does: fail its candidate, or count as the generation's worst.
FAILED_REPEATS = ("fail", "worst")


def fill_failed(fitness: Sequence[Sequence[float]], failed_repeat: str) -> list[list[float]]:
    """A generation's fitness, one list of repeats per candidate (NaN: a failed
    repeat), with the failed repeats filled in for ``failed_repeat="worst"``:
    each becomes the lowest fitness of the generation's successful repeats. A
    candidate none of whose repeats succeeded keeps its NaNs (it has failed), and
    so does every failed repeat with ``"fail"``."""
    filled = [list(f) for f in fitness]
    ok = [v for f in filled for v in f if not math.isnan(v)]
    if failed_repeat == "fail" or not ok:
        return filled
    worst = min(ok)
    return [f if all(map(math.isnan, f)) else [worst if math.isnan(v) else v for v in f]
            for f in filled]


def reduce_repeats(fitness: Sequence[float], score: str) -> float:
    """One candidate's score from the fitness of its repeats (development seeds):
    ``mean``, ``q25`` (numpy's linear lower quartile) or ``min``."""
    if score == "mean":
        return float(np.mean(fitness))
    if score == "q25":
        return float(np.quantile(fitness, 0.25))
    return float(np.min(fitness))


def _check_settings(budget: int, sigma: float, repeats: int, structure_rate: float,
                    score: str, failed_repeat: str) -> None:
    """Refuse settings no search can run with.

    Raises:
        UsageError: naming the argument.
    """
    check_repeats(repeats)
    if score not in SCORES:
        raise UsageError(f"--score {score!r}: expected one of {', '.join(SCORES)}")
    if failed_repeat not in FAILED_REPEATS:
        raise UsageError(f"--failed-repeat {failed_repeat!r}: expected one of "
                         f"{', '.join(FAILED_REPEATS)}")
    if not 0 <= structure_rate <= 1:
        raise UsageError(f"--structure-rate must be in [0, 1], got {structure_rate}")
    if not sigma > 0:
        raise UsageError(f"--sigma must be > 0, got {sigma}")
    if budget < 2 * repeats:
        raise UsageError(f"--budget {budget}: at least two candidates of {repeats} "
                         "evaluations are needed")


def _strategy(genes: Sequence[Gene], sigma: float, population: int,
              rng: np.random.Generator) -> Any:
    """CMA-ES from the genome file's genes, sampling through ``rng``."""
    import cma

    opts = {"popsize": population, "bounds": [0.0, 1.0], "seed": np.nan, "verbose": -9,
            "randn": lambda *shape: rng.standard_normal(shape)}
    x0 = [g.coordinate() for g in genes]
    if len(genes) == 1:   # cma needs n >= 2: a dummy coordinate nobody reads
        x0 = [*x0, 0.5]
    return cma.CMAEvolutionStrategy(x0, sigma, opts)


def run_evolve(genome: str | Path, *, out: str | Path, task: str = "walk", budget: int = 64,
               population: int | None = None, sigma: float = 0.2, repeats: int = 1,
               score: str = "mean", failed_repeat: str = "fail",
               structure_rate: float = 0.25, seed: int = 0,
               split: str | None = None,
               params: Sequence[tuple[str, tuple[float, float] | None]] = (),
               fitness: str | None = None, seconds: float = 10.0,
               scheduler: str | None = None, workers: int | None = None, resume: bool = False,
               progress: bool = True, client: Any = None, keep: int = 3,
               plots: bool = True) -> EvolveOutcome:
    """Run (or resume) a search; see the module docstring.

    Each generation is :func:`propose`, :func:`evaluate`, :func:`tell`, then
    the best genomes so far are saved.

    Args:
        genome: the genome file (the starting point).
        out: the output folder.
        task, fitness, seconds: as for a sweep.
        budget: most evaluations (develop + behave runs).
        population: candidates per generation (default CMA-ES's 4 + 3 ln n,
            at most budget // repeats).
        sigma: initial CMA-ES step, as a fraction of each gene's range.
        repeats: evaluations (development seeds) per candidate.
        score: how the repeats make a candidate's score: ``mean``, ``q25`` or
            ``min`` (recorded in ``evolve.json`` unless ``mean``).
        failed_repeat: ``fail`` (a failed repeat fails its candidate) or
            ``worst`` (it counts as the generation's lowest successful
            fitness; recorded in ``evolve.json`` unless ``fail``).
        structure_rate: probability that a candidate's body plan is mutated.
        seed: seeds the run's one generator, and the first evaluation seed.
        split: score every candidate on the development seeds of this split of the
            held-out protocol (:func:`morphogen.protocol.split_seeds`, e.g.
            ``train+validate``: 48 seeds) instead: ``repeats`` becomes their number.
        params: gene patterns and ranges (:func:`morphogen.search.genes.parse_param`).
        scheduler, workers, client: where evaluations run (see the sweep).
        resume: go on with the run in ``out``.
        progress: the progress bar on stderr.
        keep: how many best genomes to save.
        plots: write ``evolve.png``.

    Raises:
        GenomeError: a bad genome file.
        UsageError: a bad argument (settings, ``--param``, task, fitness, a
        folder holding another run).
    """
    from morphogen.search.tasks import registry

    eval_seeds: tuple[int, ...] = ()
    if split is not None:
        from morphogen.protocol import split_seeds

        eval_seeds = tuple(split_seeds(split))
        repeats = len(eval_seeds)
    _check_settings(budget, sigma, repeats, structure_rate, score, failed_repeat)
    aliased, text = read_genome_data(genome)
    genes = find_genes(aliased, params)
    base = plain(aliased)
    label, scene, fit = registry().resolve(task, fitness)
    lam = population or 4 + int(3 * math.log(len(genes)))
    lam = max(2, min(lam, budget // repeats))
    description = describe("evolve", text, genes=[[list(g.paths), g.lo, g.hi] for g in genes],
                           task=label, scene=scene, fitness=fit, seconds=seconds,
                           budget=budget, population=lam, sigma=sigma, repeats=repeats,
                           structure_rate=structure_rate, seed=seed,
                           **({"score": score} if score != "mean" else {}),
                           **({"failed_repeat": failed_repeat}
                              if failed_repeat != "fail" else {}),
                           **({"split": split} if split is not None else {}))
    generations = budget // (lam * repeats)
    total = generations * lam * repeats
    with SearchRun(out, "evolve", description, evolve_columns(genes), resume=resume,
                   progress=progress, scheduler=scheduler, workers=workers,
                   client=client) as run:
        rng = np.random.default_rng(seed)
        search = Search(genes, base, lam, repeats, seed, structure_rate,
                        {"scene": scene, "fitness": fit, "seconds": seconds,
                         "source": str(genome)},
                        _strategy(genes, sigma, lam, rng), rng, BodyPlan.of(base),
                        score=score, failed_repeat=failed_repeat, eval_seeds=eval_seeds)
        run.start_progress(total, done=min(len(run.table.rows), total))
        best: dict[str, Path] = {}
        for gen in range(generations):
            if search.es.stop():
                break
            cands = propose(search, gen)
            evaluate(run, search, cands)
            tell(search, gen, cands)
            best = {**_save_best(run.folder, search.ranking, keep, label, fit, repeats),
                    "mean": _save_mean(run.folder, search)}
    files = run.finish()
    files["generations"] = _write_history(search.history, run.folder / "generations.csv")
    files.update(best)
    if plots and search.history:
        files["plot"] = _plot(search.history, run.folder / "evolve.png", label, fit)
    best_ever = search.best_ever
    return EvolveOutcome(best_score=best_ever if best_ever > -math.inf else math.nan,
                         best_file=best.get("best"), files=files,
                         generations=len(search.history),
                         evaluations=len(search.history) * lam * repeats,
                         evaluated=run.evaluated, per_minute=run.per_minute)


def _save_best(folder: Path, ranking: dict[str, Candidate], keep: int, task: str,
               fitness: str, repeats: int) -> dict[str, Path]:
    """Write the ``keep`` best distinct genomes as genome files (validated first)."""
    from morphogen.genome import load_genome

    order = sorted(ranking.values(), key=lambda c: (-c.score, c.generation, c.index))
    files: dict[str, Path] = {}
    for rank, c in enumerate(order[:keep], start=1):
        load_genome(c.data)  # a saved genome is a valid genome
        head = (f"# morphogen evolve: rank {rank}, {fitness} {c.score!r} on task {task} "
                f"(mean of {repeats} seed{'s' if repeats > 1 else ''}),\n"
                f"# generation {c.generation}, candidate {c.index}, genome {c.digest}; "
                f"body plan: {c.plan.text()}\n")
        path = folder / f"best_{rank}.yaml"
        text = head + yaml.safe_dump(c.data, sort_keys=False, allow_unicode=True)
        atomic_write_text(path, text)
        files[f"best_{rank}"] = path
        if rank == 1:
            atomic_write_text(folder / "best.yaml", text)
            files["best"] = folder / "best.yaml"
    return files


def _save_mean(folder: Path, search: Search) -> Path:
    """Write ``mean.yaml``: the genome at the search distribution's mean (see the
    module docstring), validated first."""
    from morphogen.genome import load_genome

    x = [float(v) for v in search.es.result.xfavorite][: len(search.genes)]
    data = genome_at(search, search.plan, x)
    load_genome(data)
    told = search.history[-1]
    values = "".join(f"#   {g.name}: {g.value(xi)!r}\n"
                     for g, xi in zip(search.genes, x, strict=True))
    head = (f"# morphogen evolve: the search distribution's mean after generation "
            f"{told['generation']} ({told['evaluations']} evaluations), never evaluated "
            f"itself; body plan: {search.plan.text()}; genes:\n{values}")
    path = folder / "mean.yaml"
    atomic_write_text(path, head + yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


def _write_history(history: list[dict[str, Any]], path: Path) -> Path:
    cols = ["generation", "evaluations", "best", "mean", "failed", "best_so_far", "sigma",
            "plan"]
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(cols)
    for h in history:
        w.writerow([repr(h[c]) if isinstance(h[c], float) else h[c] for c in cols])
    return atomic_write_text(path, buffer.getvalue())


def _plot(history: list[dict[str, Any]], path: Path, task: str, fitness: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    ev = [h["evaluations"] for h in history]
    ax.plot(ev, [h["best"] for h in history], "o-", label="generation best")
    ax.plot(ev, [h["mean"] for h in history], "s--", label="generation mean (successes)")
    ax.plot(ev, [h["best_so_far"] for h in history], "k-", label="best so far")
    ax.set_xlabel("evaluations")
    ax.set_ylabel(fitness)
    ax.set_title(f"evolve on {task}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
    return path
