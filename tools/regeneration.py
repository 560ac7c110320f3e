"""Does a genome regrow what is cut away? One table over development seeds.

For each seed: grows the genome whole, and again with ``--cut SELECTOR`` made
when development has stopped (``morphogen run --ablate SELECTOR --at end``:
development then resumes). Compares the two embryos: cells, the limbs (the
connected pieces of the non-root modules, of at least 5 cells, sizes
sorted), the root module's regions present and the median difference of
the cell-type fractions. Prints a markdown table and the counts, writes
DIR/regeneration.json. "regrown / cut": the cells the selector names at the
end over the cells it cut. ``--set KEY=VALUE`` overrides a genome field as in
tools/walk_seeds.py.

    .venv/bin/python tools/regeneration.py --cut long_limb --walk --jobs 2
    .venv/bin/python tools/regeneration.py --cut long_limb --jobs 2 \\
      --set development.modules.body.behaviours.gradients.quorum=reversible
    .venv/bin/python tools/regeneration.py --genome genomes/regions.yaml --cut "x>0" \\
      --jobs 2 --seeds 0 --png docs/regeneration.png
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from walk_seeds import apply_override, seed_list

LIMB_CELLS = 5   # smaller pieces of a limb module are fragments, not limbs


def limbs(embryo: Any) -> list[int]:
    """Cell counts of the limbs (pieces of the non-root modules), sorted."""
    from morphogen.expect import module_pieces

    names = list(embryo.module_names[1:])
    return sorted(len(p) for p in module_pieces(embryo, names, LIMB_CELLS)) if names else []


def fractions(embryo: Any) -> np.ndarray:
    counts = np.bincount(embryo.cell_type, minlength=len(embryo.type_names))
    return counts / counts.sum()


def one_seed(genome: dict[str, Any], seed: int, cut: str, walk: bool = False
             ) -> dict[str, Any]:
    import morphogen
    from morphogen.ablation import develop_with_cuts, parse_cuts
    from morphogen.scheduler import Simulation

    whole = morphogen.develop(genome, seed=seed)
    sim = Simulation(genome, seed=seed)
    limit = sim.genome.development.limits.max_steps
    after, records = develop_with_cuts(sim, parse_cuts([cut], ["end"], limit))
    from morphogen.ablation import select

    regrown = int(select(sim, cut).sum())
    root = [i for i, t in enumerate(whole.type_names) if t.startswith(whole.module_names[0])]
    f0, f1 = fractions(whole), fractions(after)
    regions0 = {i for i in root if f0[i] > 0}
    regions1 = {i for i in root if f1[i] > 0}
    present = sorted(regions0)
    legs0, legs1 = limbs(whole), limbs(after)
    judged = {}
    if walk:
        from walk_seeds import stand_and_walk

        for name, embryo in (("whole", whole), ("regrown", after)):
            found = stand_and_walk(embryo, 0)
            judged.update({f"{name}_stands": found["stands"], f"{name}_walks": found["walks"],
                           f"{name}_distance_m": found["distance_m"]})
    return {**judged, "seed": seed, "cells": whole.n_cells, "cut": records[0]["cells_removed"],
            "cells_after": after.n_cells, "steps_after": records[0]["steps_after"],
            "limbs": legs0, "limbs_after": legs1,
            "limbs_again": len(legs1) == len(legs0),
            "regrown": regrown / max(records[0]["cells_removed"], 1),
            "regions": len(regions0), "regions_after": len(regions0 & regions1),
            "regions_again": regions0 <= regions1,
            "fraction_median_diff": float(np.median(np.abs(f0 - f1)[present]))
            if present else 0.0}


def triptych(genome: dict[str, Any], seed: int, cut: str, path: Path) -> Path:
    """A PNG of one seed: the embryo grown whole, just after the cut, and regrown
    (3D scatter, cells coloured by type, one view and scale for the three)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from morphogen.ablation import select
    from morphogen.atomic import atomic_savefig
    from morphogen.scheduler import Simulation

    sim = Simulation(genome, seed=seed)
    whole = sim.run()
    removed = sim.remove_cells(select(sim, cut))
    cut_now = sim.embryo()
    regrown = sim.run(sim.step + sim.genome.development.limits.max_steps)
    centre = whole.positions.mean(axis=0)
    lo, hi = whole.positions.min(axis=0) - centre, whole.positions.max(axis=0) - centre
    cmap = plt.get_cmap("gist_ncar" if len(whole.type_names) > 20 else "tab20")
    fig = plt.figure(figsize=(13, 4.6), dpi=100)
    panels = ((whole, f"grown: {whole.n_cells} cells"),
              (cut_now, f"cut {cut}: {removed} cells removed"),
              (regrown, f"regrown: {regrown.n_cells} cells, {regrown.step - whole.step} steps"))
    for k, (embryo, title) in enumerate(panels):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        x = embryo.positions - centre
        codes = embryo.cell_type
        colors = cmap(codes / max(len(embryo.type_names) - 1, 1))
        ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=colors, s=9, edgecolors="none")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.set_axis_off()
        ax.set_title(title)
    fig.suptitle(f"{whole.genome.name}, seed {seed}: cut, then development resumes")
    out = atomic_savefig(fig, path, bbox_inches="tight")
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genome", default="genomes/quadruped.yaml")
    parser.add_argument("--cut", required=True, metavar="SELECTOR",
                        help="what to ablate (a module, a cell type or a half-space: x>0)")
    parser.add_argument("--seeds", default="0-15")
    parser.add_argument("--jobs", type=int, default=1, help="seeds run at once (processes)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--out", type=Path, default=Path("out/regeneration"))
    parser.add_argument("--png", type=Path, default=None, metavar="FILE.png",
                        help="also picture the first seed: grown, cut, regrown")
    parser.add_argument("--walk", action="store_true",
                        help="also stand and walk the whole and the regrown creature "
                        "(tools/walk_seeds.py's criteria)")
    args = parser.parse_args(argv)
    try:
        seeds = seed_list(args.seeds)
        with open(args.genome) as f:
            genome = yaml.safe_load(f)
        genome.pop("expect", None)
        for assignment in args.set:
            genome = apply_override(genome, assignment)
    except (ValueError, OSError) as exc:
        parser.error(str(exc))
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: expected at least 1")
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(one_seed, [genome] * len(seeds), seeds, [args.cut] * len(seeds),
                            [args.walk] * len(seeds)):
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    summary = {"genome": args.genome, "cut": args.cut, "set": args.set, "rows": rows,
               "limbs_again": sum(r["limbs_again"] for r in rows),
               "regions_again": sum(r["regions_again"] for r in rows), "seeds": len(rows),
               "median_fraction_diff": statistics.median(r["fraction_median_diff"]
                                                         for r in rows)}
    if args.walk:
        for name in ("whole", "regrown"):
            summary[f"{name}_stands"] = sum(r[f"{name}_stands"] for r in rows)
            summary[f"{name}_walks"] = sum(r[f"{name}_walks"] for r in rows)
            summary[f"{name}_median_distance_m"] = statistics.median(
                r[f"{name}_distance_m"] for r in rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "regeneration.json").write_text(json.dumps(summary, indent=2))
    print("| seed | cells | cut | cells after | steps after | regrown / cut | limbs (cells) "
          "| limbs after | regions | regions after | fraction median diff |")
    print("|---:|---:|---:|---:|---:|---:|---|---|---:|---:|---:|")
    for r in rows:
        print(f"| {r['seed']} | {r['cells']} | {r['cut']} | {r['cells_after']} | "
              f"{r['steps_after']} | {r['regrown']:.2f} | {r['limbs']} | {r['limbs_after']} | "
              f"{r['regions']} | "
              f"{r['regions_after']} | {r['fraction_median_diff']:.3f} |")
    if args.png is not None:
        print(f"picture {triptych(genome, seeds[0], args.cut, args.png)}")
    print(f"\nlimbs again {summary['limbs_again']}/{len(rows)}, regions again "
          f"{summary['regions_again']}/{len(rows)}, median fraction difference "
          f"{summary['median_fraction_diff']:.3f}")
    if args.walk:
        for name in ("whole", "regrown"):
            print(f"{name}: stands {summary[f'{name}_stands']}/{len(rows)}, walks "
                  f"{summary[f'{name}_walks']}/{len(rows)}, median distance "
                  f"{summary[f'{name}_median_distance_m']:.2f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
