"""Reproducibility of patterning: quorum-sensing sizes and the quadruped over seeds.

Two measurements, each over many seeds (different ``numpy.random.Generator``
streams, same genome):

1. Quorum sensing: genomes/gradients.yaml with ``g_max`` set, grown until no
   cell can divide; final cell count mean and coefficient of variation (CV)
   per ``g_max``.
2. The quadruped (genomes/quadruped.yaml): growth time with per-stage times,
   number of legs, their elongation, and the CV of every region's cell
   fraction (regions reproducible, cells not).

Writes ``DIR/patterning.json`` and prints Markdown tables.

    .venv/bin/python tools/patterning_report.py --out out/patterning
    .venv/bin/python tools/patterning_report.py --quick          # 4 seeds, 3 g_max
    .venv/bin/python tools/patterning_report.py --only quadruped # growth time, per stage
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import morphogen  # noqa: E402


def quorum_genome(g_max: int, links: str = "contact") -> dict[str, Any]:
    """genomes/gradients.yaml with ``g_max`` set, grown until no cell may divide."""
    genome = morphogen.load_genome(ROOT / "genomes" / "gradients.yaml").model_dump(
        exclude_unset=True)
    genome["development"]["limits"] = {"max_steps": 3000, "max_cells": 20000,
                                       "settle_speed": 100.0}
    body = genome["development"]["modules"]["body"]
    body["behaviours"]["gradients"] = {"g_max": g_max, "links": links}
    return genome


def quorum_size(args: tuple[int, int, str]) -> int:
    """Final cell count of the gradients genome with ``g_max`` for one seed.

    Raises:
        RuntimeError: growth did not stop by itself (max_steps or max_cells hit).
    """
    g_max, seed, links = args
    embryo = morphogen.develop(quorum_genome(g_max, links), seed=seed)
    if embryo.stop_reason != "settled":
        raise RuntimeError(f"g_max {g_max}, seed {seed}: growth did not stop "
                           f"({embryo.stop_reason}, {embryo.n_cells} cells)")
    return embryo.n_cells


def quadruped(seed: int) -> dict[str, Any]:
    """Grow the quadruped once and measure legs, regions and time."""
    t0 = time.perf_counter()
    embryo = morphogen.develop(ROOT / "genomes" / "quadruped.yaml", seed=seed)
    seconds = time.perf_counter() - t0
    limb = embryo.module > 0
    links, n = embryo.links, embryo.n_cells
    inside = limb[links[:, 0]] & limb[links[:, 1]]
    adj = sp.csr_matrix((np.ones(int(inside.sum())), (links[inside, 0], links[inside, 1])),
                        shape=(n, n))
    _, label = connected_components(adj, directed=False)
    ratios = []
    for k in np.unique(label[limb]):
        cells = np.flatnonzero((label == k) & limb)
        if len(cells) >= 5:
            ev = np.linalg.eigvalsh(np.cov(embryo.positions[cells].T))
            ratios.append(float(np.sqrt(ev[-1] / ev[-2])))
    counts = np.bincount(embryo.cell_type, minlength=len(embryo.type_names))
    module_cells = np.bincount(embryo.module, minlength=len(embryo.module_names))
    of_module = [module_cells[embryo.module_names.index(t.split(".")[0])]
                 for t in embryo.type_names]
    return {"seed": seed, "seconds": seconds, "steps": embryo.step, "cells": n,
            "legs": len(ratios), "ratios": ratios, "fractions": (counts / n).tolist(),
            "module_fractions": (counts / np.maximum(of_module, 1)).tolist(),
            "type_names": list(embryo.type_names), "timings": embryo.timings}


def triggered_types(genome_path: Path) -> set[str]:
    """Cell types ("module.identity") whose regions leave for a sub-module."""
    genome = morphogen.load_genome(genome_path)
    out = set()
    for name, module in genome.modules.items():
        grn = getattr(module.behaviours, "grn", None)
        for identity in (grn.triggers if grn is not None else {}):
            out.add(f"{name}.{identity}")
    return out


def cv_over_seeds(fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T,) CV over the runs of (runs, T) fractions, and (T,) bool: present (mean > 0)."""
    mean = fractions.mean(axis=0)
    present = mean > 0
    return np.where(present, fractions.std(axis=0) / np.where(present, mean, 1), 0), present


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/patterning"))
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--g-max", type=int, nargs="+", default=[8, 9, 10, 11])
    parser.add_argument("--links", default="contact", choices=["contact", "all"])
    parser.add_argument("--quick", action="store_true", help="4 seeds, g_max 4 5 6")
    parser.add_argument("--only", choices=["quorum", "quadruped"],
                        help="run only one of the two measurements")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds, args.g_max = 4, [4, 5, 6]
    args.out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {"seeds": args.seeds, "quorum": [], "quadruped": []}
    with ProcessPoolExecutor(args.workers) as pool:
        for g_max in args.g_max if args.only != "quadruped" else []:
            sizes = list(pool.map(quorum_size, [(g_max, s, args.links)
                                                for s in range(args.seeds)]))
            row = {"g_max": g_max, "mean": float(np.mean(sizes)),
                   "cv": float(np.std(sizes) / np.mean(sizes)), "sizes": sizes}
            report["quorum"].append(row)
            print(f"g_max {g_max}: {row['mean']:.0f} cells, CV {100 * row['cv']:.1f}%",
                  file=sys.stderr)
        if args.only != "quorum":
            report["quadruped"] = list(pool.map(quadruped, range(args.seeds)))
    (args.out / "patterning.json").write_text(json.dumps(report, indent=1) + "\n")

    if report["quorum"]:
        print(f"Quorum sensing (genomes/gradients.yaml, links: {args.links}, "
              f"{args.seeds} seeds)\n")
        print("| g_max | mean cells | CV |\n|---:|---:|---:|")
        for row in report["quorum"]:
            print(f"| {row['g_max']} | {row['mean']:.0f} | {100 * row['cv']:.1f}% |")
    runs = report["quadruped"]
    if not runs:
        return 0
    fractions = np.array([r["fractions"] for r in runs])
    names = runs[0]["type_names"]
    cv, present = cv_over_seeds(fractions)
    # regions as parts of their own module, leaving out those that became sub-modules
    left = triggered_types(ROOT / "genomes" / "quadruped.yaml")
    kept = present & np.array([t not in left for t in names])
    cv_module, _ = cv_over_seeds(np.array([r["module_fractions"] for r in runs]))
    legs = [r["legs"] for r in runs]
    ratios = [min(r["ratios"]) if r["ratios"] else 0 for r in runs]
    secs = [r["seconds"] for r in runs]
    print(f"\nQuadruped (genomes/quadruped.yaml, {args.seeds} seeds)\n")
    print("| measure | value |\n|---|---:|")
    print(f"| runs with exactly four legs | {sum(n == 4 for n in legs)} / {len(legs)} |")
    print(f"| runs whose legs all have axis ratio >= 2.5 | "
          f"{sum(r >= 2.5 for r in ratios)} / {len(ratios)} |")
    print(f"| cells (mean) | {np.mean([r['cells'] for r in runs]):.0f} |")
    print(f"| region fraction CV: median / max over {int(present.sum())} types | "
          f"{100 * np.median(cv[present]):.1f}% / {100 * cv[present].max():.1f}% "
          f"({names[int(np.argmax(np.where(present, cv, 0)))]}) |")
    print(f"| regions with CV <= 10% | {int((cv[present] <= 0.10).sum())} / "
          f"{int(present.sum())} |")
    print(f"| as fractions of their module, without the {len(left)} that became limbs: "
          f"median / max CV over {int(kept.sum())} types | "
          f"{100 * np.median(cv_module[kept]):.1f}% / {100 * cv_module[kept].max():.1f}% "
          f"({names[int(np.argmax(np.where(kept, cv_module, 0)))]}), "
          f"{int((cv_module[kept] <= 0.10).sum())} within 10% |")
    print(f"| growth time, median (min) | {np.median(secs):.2f} s ({min(secs):.2f} s) |")
    stages = {k: np.median([r["timings"][k] for r in runs]) for k in runs[0]["timings"]}
    print("| median seconds per stage | " + ", ".join(f"{k} {v:.2f}" for k, v in
                                                   stages.items() if v > 0) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
