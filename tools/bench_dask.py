"""Throughput of evaluations on Dask: evaluations per minute with 1, 2, ... workers.

    .venv/bin/python tools/bench_dask.py --out out/bench_dask            # quadruped, 2 s physics
    .venv/bin/python tools/bench_dask.py --evals 16 --seconds 10 --workers 1,2

For each worker count a fresh LocalCluster (processes, one thread each) is
started, every worker is warmed up with one short evaluation (imports,
pybullet), then the same ``--evals`` evaluations (seeds 0 ... evals-1, the
genome as in the file) run through :class:`morphogen.search.DaskRunner`;
evaluations per minute = evals / wall time x 60, and the scaling efficiency
of n workers is rate(n) / (n x rate(1)) (target: >= 80% at 2). The same
evaluations also run on a bare ``multiprocessing`` pool of n processes
(``--no-pool`` skips it): the ceiling the machine itself allows, so that what
Dask costs can be told from what the cores give. Writes
``DIR/bench_dask.json`` and prints a table. Not a test: the machine's other
load (``os.getloadavg`` is recorded) changes the numbers.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure(n_workers: int, genome: Path, evals: int, seconds: float, task: str,
            profile: bool = False) -> dict:
    """Evaluations per minute on a LocalCluster as DaskRunner starts it (profiler off
    unless ``profile``)."""
    from distributed import Client, LocalCluster

    from morphogen.search.evaluation import EvalSpec
    from morphogen.search.paths import read_genome_data
    from morphogen.search.runner import DaskRunner
    from morphogen.search.tasks import registry

    data, _ = read_genome_data(genome)
    _label, scene, fit = registry().resolve(task)
    import dask

    with dask.config.set({"distributed.worker.profile.enabled": profile}):
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", scheduler_port=0, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        with DaskRunner(client=client) as runner:
            warm = [EvalSpec(key=f"warm{i}", genome=data, seed=100 + i, scene=scene,
                             fitness=fit, seconds=0.05, source=str(genome))
                    for i in range(n_workers)]
            list(runner.run(warm, token=f"warm-{n_workers}"))
            specs = [EvalSpec(key=str(i), genome=data, seed=i, scene=scene, fitness=fit,
                              seconds=seconds, source=str(genome)) for i in range(evals)]
            load0 = os.getloadavg()[0]
            t0 = time.perf_counter()
            rows = list(runner.run(specs, token=f"bench-{n_workers}"))
            wall = time.perf_counter() - t0
            load1 = os.getloadavg()[0]
    finally:
        client.close()
        cluster.close()
    ok = [r for r in rows if r["status"] == "ok"]
    return {"workers": n_workers, "evals": evals, "wall_s": wall,
            "evals_per_min": 60 * evals / wall,
            "mean_develop_s": sum(r["develop_s"] for r in rows) / len(rows),
            "mean_behave_s": sum(r["behave_s"] for r in rows) / len(rows),
            "ok": len(ok), "loadavg_before": load0, "loadavg_after": load1,
            "workers_used": len({r["worker"] for r in rows})}


def measure_pool(n_workers: int, genome: Path, evals: int, seconds: float, task: str) -> dict:
    """The same evaluations on a bare multiprocessing pool (spawned, warmed up)."""
    import multiprocessing as mp

    from morphogen.search.evaluation import EvalSpec, evaluate_spec
    from morphogen.search.paths import read_genome_data
    from morphogen.search.tasks import registry

    data, _ = read_genome_data(genome)
    _label, scene, fit = registry().resolve(task)
    ctx = mp.get_context("spawn")
    with ctx.Pool(n_workers) as pool:
        warm = [EvalSpec(key=f"warm{i}", genome=data, seed=100 + i, scene=scene, fitness=fit,
                         seconds=0.05, source=str(genome)) for i in range(n_workers)]
        pool.map(evaluate_spec, warm, chunksize=1)
        specs = [EvalSpec(key=str(i), genome=data, seed=i, scene=scene, fitness=fit,
                          seconds=seconds, source=str(genome)) for i in range(evals)]
        t0 = time.perf_counter()
        rows = list(pool.imap_unordered(evaluate_spec, specs, chunksize=1))
        wall = time.perf_counter() - t0
    return {"workers": n_workers, "evals": evals, "wall_s": wall,
            "evals_per_min": 60 * evals / wall,
            "mean_develop_s": sum(r["develop_s"] for r in rows) / len(rows),
            "mean_behave_s": sum(r["behave_s"] for r in rows) / len(rows)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--genome", type=Path, default=ROOT / "genomes" / "quadruped.yaml")
    ap.add_argument("--evals", type=int, default=8, help="evaluations per worker count")
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated s per evaluation")
    ap.add_argument("--task", default="walk")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench_dask")
    ap.add_argument("--no-pool", action="store_true", help="skip the multiprocessing baseline")
    ap.add_argument("--profiler", action="store_true",
                    help="leave the Dask workers' statistical profiler on (Dask's default)")
    args = ap.parse_args(argv)
    counts = [int(w) for w in args.workers.split(",")]
    results = []
    for n in counts:
        r = measure(n, args.genome, args.evals, args.seconds, args.task, args.profiler)
        results.append(r)
        print(f"workers {n}: {r['evals']} evaluations in {r['wall_s']:.1f} s = "
              f"{r['evals_per_min']:.2f}/min (develop {r['mean_develop_s']:.2f} s, behave "
              f"{r['mean_behave_s']:.2f} s each; load {r['loadavg_before']:.2f})",
              file=sys.stderr)
    base = results[0]["evals_per_min"] / results[0]["workers"]
    for r in results:
        r["efficiency"] = r["evals_per_min"] / (r["workers"] * base)
    pool: list[dict] = []
    if not args.no_pool:
        for n in counts:
            pool.append(measure_pool(n, args.genome, args.evals, args.seconds, args.task))
        pbase = pool[0]["evals_per_min"] / pool[0]["workers"]
        for r in pool:
            r["efficiency"] = r["evals_per_min"] / (r["workers"] * pbase)
    args.out.mkdir(parents=True, exist_ok=True)
    info = {"genome": str(args.genome), "seconds": args.seconds, "task": args.task,
            "worker_profiler": args.profiler,
            "cpu_count": os.cpu_count(), "results": results, "multiprocessing": pool}
    (args.out / "bench_dask.json").write_text(json.dumps(info, indent=2) + "\n")
    print("| engine | workers | evaluations | wall s | evaluations/min | efficiency "
          "| mean develop s | mean behave s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for engine, rows in (("dask LocalCluster", results), ("multiprocessing pool", pool)):
        for r in rows:
            print(f"| {engine} | {r['workers']} | {r['evals']} | {r['wall_s']:.1f} "
                  f"| {r['evals_per_min']:.2f} | {100 * r['efficiency']:.0f}% "
                  f"| {r['mean_develop_s']:.2f} | {r['mean_behave_s']:.2f} |")
    print(f"wrote {args.out / 'bench_dask.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
