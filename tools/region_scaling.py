"""How reproducible are the quadruped's 27 body regions, as a function of body size?

The body module of genomes/quadruped.yaml is grown alone (no limbs, no
skeleton, no physics) at several quorum thresholds ``g_max``, over many seeds.
Its segmentation thresholds were written for ``g_max`` 6; at other sizes they
are scaled by ``g_max / 6`` so that the three cuts of each axis stay at the
same relative places. For every size the tool reports the coefficient of
variation (CV, std / mean over seeds) of each region's fraction of the body
cells, read two ways:

- ``grn``: the cell types the genome's gene regulatory network gives (the model);
- ``planes``: a control with perfect positional information. Each axis is the
  line between its two source cells, and the GRN's cut ``g_b − g_a > θ`` is
  replaced by the plane at the matching relative position ``(1 − θ/D) / 2``,
  D being the hop distance between the sources. What noise is left is the
  cells' own: how many fall on each side of a fixed plane.

Counting noise sets a floor: a region of n cells whose cells are placed
independently has CV 1/√n. Writes ``DIR/region_scaling.json`` and
``DIR/region_scaling.png`` and prints a Markdown table.

    .venv/bin/python tools/region_scaling.py --out out/region_scaling
    .venv/bin/python tools/region_scaling.py --g-max 6 8 --seeds 4     # quick look
    .venv/bin/python tools/region_scaling.py --replot out/region_scaling/region_scaling.json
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
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import morphogen  # noqa: E402

SHIPPED_G_MAX = 6
PAIRS = (("W", "E"), ("N", "S"), ("F", "B"))


def log(message: str) -> None:
    """One progress line on stderr."""
    print(f"[region_scaling {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr,
          flush=True)


def body_genome(g_max: int) -> dict[str, Any]:
    """The quadruped's body module alone, its quorum threshold set to ``g_max``.

    Segmentation thresholds are scaled by ``g_max / 6``; the limb triggers,
    limb modules, adhesion table and the body, controller and physics sections are
    dropped.
    """
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    body = genome["development"]["modules"]["body"]
    behaviours = body["behaviours"]
    behaviours.pop("adhesion", None)
    behaviours["grn"].pop("triggers", None)
    for gene in behaviours["grn"]["segmentation"]:
        gene["threshold"] = gene["threshold"] * g_max / SHIPPED_G_MAX
    behaviours["gradients"]["g_max"] = g_max
    genome["development"]["modules"] = {"body": body}
    for section in ("body", "controller", "physics"):
        genome.pop(section, None)
    genome["name"] = f"quadruped body, g_max {g_max}"
    genome["development"].setdefault("limits", {}).update(max_cells=60000, max_steps=20000)
    return genome


def thresholds(genome: dict[str, Any]) -> dict[str, float]:
    """Segmentation threshold θ of the gene ``west``, ``north``, ``front`` per axis pair."""
    grn = genome["development"]["modules"]["body"]["behaviours"]["grn"]
    genes = {g["name"]: g for g in grn["segmentation"]}
    return {"W": genes["west"]["threshold"], "N": genes["north"]["threshold"],
            "F": genes["front"]["threshold"]}


def plane_regions(embryo: morphogen.Embryo, theta: dict[str, float]) -> np.ndarray:
    """(N,) region index 0..26 of each cell, from planes between the source cells.

    Digit per axis (W–E, N–S, F–B, most significant first): 0 at the first
    source's end, 1 in the middle, 2 at the second source's end.
    """
    x = embryo.positions
    region = np.zeros(len(x), dtype=np.int64)
    for a, b in PAIRS:
        ga, gb = embryo.gradients[a], embryo.gradients[b]
        xa, xb = x[np.flatnonzero(ga == 0)[0]], x[np.flatnonzero(gb == 0)[0]]
        hops = float(gb[np.flatnonzero(ga == 0)[0]])
        axis = xb - xa
        u = (x - xa) @ axis / (axis @ axis)
        cut = 0.5 * (1.0 - theta[a] / hops)
        region = 3 * region + np.where(u < cut, 0, np.where(u > 1.0 - cut, 2, 1))
    return region


def grn_regions(embryo: morphogen.Embryo) -> np.ndarray:
    """(N,) region index 0..26 of each cell from its GRN identity (−1: none).

    Identity names are three letters, W/M/E, N/M/S, F/M/B, mapped to the
    digits of :func:`plane_regions`.
    """
    digit = [{"W": 0, "M": 1, "E": 2}, {"N": 0, "M": 1, "S": 2}, {"F": 0, "M": 1, "B": 2}]
    code = np.full(len(embryo.type_names), -1, dtype=np.int64)
    for t, name in enumerate(embryo.type_names):
        ident = name.split(".")[-1]
        if "." in name and len(ident) == 3:
            code[t] = 9 * digit[0][ident[0]] + 3 * digit[1][ident[1]] + digit[2][ident[2]]
    return code[embryo.cell_type]


def grow(job: tuple[int, int]) -> dict[str, Any]:
    """Grow one body; its cell count, time and both region fraction vectors."""
    g_max, seed = job
    genome = body_genome(g_max)
    t0 = time.perf_counter()
    embryo = morphogen.develop(genome, seed=seed)
    seconds = time.perf_counter() - t0
    if embryo.stop_reason != "settled":
        raise RuntimeError(f"g_max {g_max}, seed {seed}: growth did not settle "
                           f"({embryo.stop_reason})")
    n = embryo.n_cells
    grn = grn_regions(embryo)
    planes = plane_regions(embryo, thresholds(genome))
    return {"g_max": g_max, "seed": seed, "cells": n, "seconds": seconds,
            "grn": (np.bincount(grn[grn >= 0], minlength=27) / n).tolist(),
            "planes": (np.bincount(planes, minlength=27) / n).tolist()}


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """CV per region over the runs of one size, for both readouts."""
    cells = np.array([r["cells"] for r in runs], dtype=np.float64)
    row: dict[str, Any] = {"g_max": runs[0]["g_max"], "seeds": len(runs),
                           "cells": float(cells.mean()),
                           "cells_cv": float(cells.std() / cells.mean()),
                           "seconds": float(np.median([r["seconds"] for r in runs]))}
    for readout in ("grn", "planes"):
        f = np.array([r[readout] for r in runs])
        mean = f.mean(axis=0)
        cv = np.where(mean > 0, f.std(axis=0) / np.where(mean > 0, mean, 1.0), np.inf)
        thirds = third_fractions(f)
        thirds_cv = thirds.std(axis=0) / thirds.mean(axis=0)
        row[readout] = {"cv": cv.tolist(), "mean_cells": (mean * cells.mean()).tolist(),
                        "cv_median": float(np.median(cv)), "cv_max": float(cv.max()),
                        "within_10pct": int((cv <= 0.10).sum()),
                        "smallest_region_cells": float(mean.min() * cells.mean()),
                        "thirds_cv": thirds_cv.tolist(), "thirds_cv_max": float(thirds_cv.max())}
    return row


def third_fractions(fractions: np.ndarray) -> np.ndarray:
    """(runs, 9) fraction in each third of each axis, from (runs, 27) region fractions.

    Columns: W, middle, E of the W–E axis, then N–S, then F–B (the domains of
    the segmentation genes and their middles).
    """
    index = np.arange(27)
    digits = (index // 9, (index // 3) % 3, index % 3)
    return np.stack([fractions[:, digits[a] == v].sum(axis=1)
                     for a in range(3) for v in range(3)], axis=1)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """CV against body size: median and worst region, both readouts, with the 1/√n floor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = np.array([r["cells"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for readout, colour in (("grn", "tab:blue"), ("planes", "tab:orange")):
        label = "GRN regions" if readout == "grn" else "planes (perfect positions)"
        ax.plot(cells, [r[readout]["cv_median"] for r in rows], "o-", color=colour,
                label=f"{label}: median region")
        ax.plot(cells, [r[readout]["cv_max"] for r in rows], "s--", color=colour,
                label=f"{label}: worst region")
    grid = np.geomspace(cells.min() * 0.8, cells.max() * 1.25, 50)
    ax.plot(grid, 1.0 / np.sqrt(grid / 27.0), ":", color="grey",
            label="1/√(cells/27): independent cells")
    ax.axhline(0.10, color="red", lw=0.8)
    ax.text(grid[0], 0.102, "CV 10%", color="red", fontsize=8, va="bottom")
    for r in rows:
        ax.annotate(f"g_max {r['g_max']}", (r["cells"], r["grn"]["cv_max"]),
                    textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ticks = [t for t in (300, 500, 1000, 2000, 3000, 5000, 10000, 20000)
             if grid[0] <= t <= grid[-1]]
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.set_xticks([], minor=True)
    ax.set_yticks([0.05, 0.1, 0.2, 0.3, 0.5, 0.7], ["5%", "10%", "20%", "30%", "50%", "70%"])
    ax.set_yticks([], minor=True)
    ax.set_xlabel("body cells (mean over seeds)")
    ax.set_ylabel("CV of a region's cell fraction over seeds")
    ax.set_title("Quadruped body: 27 regions, reproducibility against size")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def measure(sizes: list[int], seeds: int, workers: int) -> list[dict[str, Any]]:
    """Grow every size over ``seeds`` seeds; one summary row (with its runs) per size."""
    rows = []
    with ProcessPoolExecutor(workers) as pool:
        for g_max in sizes:
            runs = []
            for run in pool.map(grow, [(g_max, s) for s in range(seeds)]):
                runs.append(run)
                log(f"g_max {g_max}: seed {run['seed']} done, {run['cells']} cells, "
                    f"{run['seconds']:.1f} s ({len(runs)}/{seeds})")
            rows.append(summarise(runs) | {"runs": runs})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/region_scaling"))
    parser.add_argument("--g-max", type=int, nargs="+", default=[6, 8, 10, 12])
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--replot", type=Path, metavar="JSON",
                        help="redraw the picture and table of an earlier run's JSON")
    args = parser.parse_args(argv)
    if args.seeds < 2 or min(args.g_max) < 2:
        parser.error("need --seeds >= 2 and every --g-max >= 2")
    args.out.mkdir(parents=True, exist_ok=True)
    if args.replot is not None:
        try:
            rows = [summarise(row["runs"]) | {"runs": row["runs"]}
                    for row in json.loads(args.replot.read_text())]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            parser.error(f"--replot {args.replot}: not a region_scaling JSON ({exc})")
    else:
        rows = measure(args.g_max, args.seeds, args.workers)
        (args.out / "region_scaling.json").write_text(json.dumps(rows, indent=1) + "\n")
    plot(rows, args.out / "region_scaling.png")
    print(f"Quadruped body, 27 regions, {rows[0]['seeds']} seeds per size "
          "(CV of each region's fraction of the body cells)\n")
    print("| g_max | cells (CV) | growth s | smallest region, cells | GRN: median / worst CV "
          "| GRN regions <= 10% | planes: median / worst CV | axis thirds, worst CV: "
          "GRN / planes |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        g, p = r["grn"], r["planes"]
        print(f"| {r['g_max']} | {r['cells']:.0f} ({100 * r['cells_cv']:.1f}%) | "
              f"{r['seconds']:.1f} | {g['smallest_region_cells']:.1f} | "
              f"{100 * g['cv_median']:.0f}% / {100 * g['cv_max']:.0f}% | "
              f"{g['within_10pct']} / 27 | "
              f"{100 * p['cv_median']:.0f}% / {100 * p['cv_max']:.0f}% | "
              f"{100 * g['thirds_cv_max']:.1f}% / {100 * p['thirds_cv_max']:.1f}% |")
    written = [args.out / "region_scaling.png"]
    if args.replot is None:
        written.insert(0, args.out / "region_scaling.json")
    print("\nwrote " + " and ".join(map(str, written)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
