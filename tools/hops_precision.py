"""Accuracy knob of the gradients: hops of message passing per step.

Grows genomes/regions.yaml (gradients + GRN) with ``hops_per_step`` in
{1, 2, 4, full} over several seeds and measures, against ``full`` relaxation
(exact breadth-first counters every step) with the same seed:

- gradient error during growth: mean |g − g_exact| over cells and axes, where
  g_exact are the BFS distances from the current sources over the current
  links, averaged over the steps of the run;
- the final gradient error the same way;
- region fractions: L1 distance of the cell-type fractions to the ``full``
  run of the same seed (the seed-to-seed spread of ``full`` itself is given
  for scale);
- final cell count, and seconds spent in the signals stage.

Writes ``DIR/hops_precision.json`` and prints a Markdown table.

    .venv/bin/python tools/hops_precision.py --out out/hops
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse.csgraph import shortest_path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from morphogen.plugins.gradients import region_graph  # noqa: E402

from morphogen.scheduler import Simulation  # noqa: E402

AXES = ("W", "E", "N", "S", "F", "B")


def _error(sim: Simulation) -> float:
    """Mean |g − BFS distance from the current source| over cells and axes."""
    ctx = sim.contexts["gradients"]
    region = region_graph(ctx, 0, contact=ctx.params.links == "contact")
    errors = []
    for axis in AXES:
        src = np.flatnonzero(sim.state.column(f"source:{axis}"))
        if not len(src):
            continue
        exact = shortest_path(region.matrix, unweighted=True, indices=src[:1])[0]
        g = sim.state.column(axis)[region.cells].astype(float)
        ok = np.isfinite(exact) & (g >= 0)
        errors.append(np.abs(g[ok] - exact[ok]).mean())
    return float(np.mean(errors)) if errors else 0.0


def run(hops: int | str, seed: int) -> dict[str, Any]:
    genome = Simulation(ROOT / "genomes" / "regions.yaml").genome.model_dump(
        exclude_unset=True)
    genome["development"]["modules"]["body"]["behaviours"]["gradients"]["hops_per_step"] = hops
    sim = Simulation(genome, seed=seed)
    sim.start()
    errors = []
    while True:
        reason = sim.step_once()
        if sim.step % 10 == 0:
            errors.append(_error(sim))
        if reason:
            break
    embryo = sim.embryo()
    counts = np.bincount(embryo.cell_type, minlength=len(embryo.type_names))
    return {"hops": hops, "seed": seed, "cells": embryo.n_cells, "steps": embryo.step,
            "growth_error": float(np.mean(errors)), "final_error": _error(sim),
            "fractions": (counts / embryo.n_cells).tolist(),
            "signals_s": embryo.timings["signals"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/hops"))
    parser.add_argument("--seeds", type=int, default=4)
    args = parser.parse_args(argv)
    settings: list[int | str] = [1, 2, 4, "full"]
    rows = []
    for hops in settings:
        for seed in range(args.seeds):
            rows.append(run(hops, seed))
            print(f"hops {hops} seed {seed}: done", file=sys.stderr)
    full = {r["seed"]: np.array(r["fractions"]) for r in rows if r["hops"] == "full"}
    for r in rows:
        r["region_l1_vs_full"] = float(np.abs(np.array(r["fractions"]) - full[r["seed"]]).sum())
    spread = np.mean([np.abs(full[a] - full[b]).sum() for a in full for b in full if a < b])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "hops_precision.json").write_text(
        json.dumps({"rows": rows, "full_seed_spread_l1": float(spread)}, indent=1) + "\n")
    print(f"genomes/regions.yaml, {args.seeds} seeds; region L1 between seeds of 'full': "
          f"{spread:.3f}\n")
    print("| hops_per_step | mean gradient error during growth (hops) | final error | "
          "region L1 vs full | cells | signals s |\n|---|---:|---:|---:|---:|---:|")
    for hops in settings:
        sel = [r for r in rows if r["hops"] == hops]
        print(f"| {hops} | {np.mean([r['growth_error'] for r in sel]):.3f} "
              f"| {np.mean([r['final_error'] for r in sel]):.3f} "
              f"| {np.mean([r['region_l1_vs_full'] for r in sel]):.3f} "
              f"| {np.mean([r['cells'] for r in sel]):.0f} "
              f"| {np.mean([r['signals_s'] for r in sel]):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
