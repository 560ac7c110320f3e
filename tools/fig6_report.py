"""The Fig. 6 sweep read as the paper reads it: heat maps, line plots, trends, statistics.

    .venv/bin/python tools/fig6_report.py out/fig6            # after tools/fig6_sweep.py

Reads ``DIR/results.csv`` of the body size x limb size sweep and writes

- ``DIR/fig6_heatmaps.png``: mean straightness (the ``straightness`` fitness:
  0 for a body whose centre of mass moved less than a quarter of its body
  length, so that standing still does not score), mean climb (COM rise from
  the settled height: its highest rise, m) and the share of bodies that moved, per
  body g_max (rows) x limb g_max (columns);
- ``DIR/fig6_lines.png``: the paper's two line plots, fitness against body
  size (one line per limb size) and against limb size (one line per body
  size), mean with a 95% confidence interval (t-based, over the seeds), and
  the same for the climb;
- ``DIR/fig6_report.md`` (also printed): the tables and the statistics:
  Spearman's rho and its p-value between body g_max and the fitness (all
  bodies, and per limb size), Kruskal-Wallis over limb sizes (pooled, and
  within each body size), the best limb size per body size.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

BODY = "development.modules.body.behaviours.gradients.g_max"
LIMB = "development.modules.short_limb.behaviours.gradients.g_max"
BODY_V1, LIMB_V1 = (path.removeprefix("development.") for path in (BODY, LIMB))


def read(folder: Path) -> list[dict[str, Any]]:
    """The successful evaluations of ``DIR/results.csv`` as typed rows."""
    with open(folder / "results.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    # a sweep of a version-1 genome names its columns by version-1 paths
    columns = next(((body, limb) for body, limb in ((BODY, LIMB), (BODY_V1, LIMB_V1))
                    if rows and body in rows[0] and limb in rows[0]), None)
    if columns is None:
        raise SystemExit(f"{folder}/results.csv: not a body x limb sweep (needs columns "
                         f"{BODY} and {LIMB})")
    body, limb = columns
    out = []
    for r in rows:
        if r["status"] != "ok":
            continue
        out.append({"body": int(float(r[body])), "limb": int(float(r[limb])),
                    "seed": int(r["seed"]), "fitness": float(r["fitness"]),
                    "climb": float(r["climb"] or "nan"),
                    "distance": float(r["distance"] or "nan"),
                    "climb_max": float(r["climb_max"] or "nan"),
                    "moved": r["moved"].lower() == "true", "cells": int(r["n_cells"]),
                    "steps": int(float(r["steps_reached"] or 0))})
    return out


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% t confidence interval."""
    from scipy import stats

    a = np.asarray(values, float)
    if len(a) < 2:
        return (float(a.mean()) if len(a) else math.nan), math.nan
    half = stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / math.sqrt(len(a))
    return float(a.mean()), float(half)


def cell(rows: list[dict[str, Any]], body: int, limb: int, key: str) -> list[float]:
    return [r[key] for r in rows if r["body"] == body and r["limb"] == limb]


def statistics(rows: list[dict[str, Any]], bodies: list[int], limbs: list[int],
               key: str) -> dict[str, Any]:
    """Spearman (body size), Kruskal-Wallis (limb size) and the best limb per body."""
    from scipy import stats

    out: dict[str, Any] = {}
    x = [r["body"] for r in rows]
    y = [r[key] for r in rows]
    rho, p = stats.spearmanr(x, y)
    out["spearman_all"] = (float(rho), float(p), len(x))
    out["spearman_by_limb"] = {}
    for limb in limbs:
        sub = [r for r in rows if r["limb"] == limb]
        rho, p = stats.spearmanr([r["body"] for r in sub], [r[key] for r in sub])
        out["spearman_by_limb"][limb] = (float(rho), float(p), len(sub))
    groups = [[r[key] for r in rows if r["limb"] == limb] for limb in limbs]
    out["kruskal_pooled"] = float(stats.kruskal(*groups).pvalue)
    out["kruskal_by_body"] = {}
    out["best_limb"] = {}
    for body in bodies:
        groups = [cell(rows, body, limb, key) for limb in limbs]
        if all(len(g) for g in groups) and len({v for g in groups for v in g}) > 1:
            out["kruskal_by_body"][body] = float(stats.kruskal(*groups).pvalue)
        else:
            out["kruskal_by_body"][body] = math.nan
        means = [np.mean(g) if g else -math.inf for g in groups]
        out["best_limb"][body] = limbs[int(np.argmax(means))]
    return out


def table(rows: list[dict[str, Any]], bodies: list[int], limbs: list[int], key: str,
          fmt: str) -> list[str]:
    head = "| body g_max \\ limb g_max | " + " | ".join(map(str, limbs)) + \
        " | all limbs | moved | cells |"
    lines = [head, "|" + "---:|" * (len(limbs) + 4)]
    for body in bodies:
        cells = []
        for limb in limbs:
            v = cell(rows, body, limb, key)
            cells.append(f"{np.mean(v):{fmt}} ± {np.std(v, ddof=1):{fmt}}" if len(v) > 1
                         else "–")
        mine = [r for r in rows if r["body"] == body]
        moved = sum(r["moved"] for r in mine) / max(len(mine), 1)
        lines.append(f"| {body} | " + " | ".join(cells)
                     + f" | {np.mean([r[key] for r in mine]):{fmt}} | {moved:.0%} | "
                     f"{int(np.median([r['cells'] for r in mine]))} |")
    return lines


def heatmaps(rows: list[dict[str, Any]], bodies: list[int], limbs: list[int],
             path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("fitness", "straightness (0 if it did not move)", "{:.2f}"),
              ("climb_max", "climb: highest COM rise, m", "{:.3f}"),
              ("moved", "share that moved ≥ ¼ body length", "{:.0%}"))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    for ax, (key, title, fmt) in zip(axes, panels, strict=True):
        grid = np.array([[np.mean([float(v) for v in cell(rows, b, limb, key)] or [np.nan])
                          for limb in limbs] for b in bodies])
        im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
        for i in range(len(bodies)):
            for j in range(len(limbs)):
                ax.text(j, i, fmt.format(grid[i, j]), ha="center", va="center",
                        color="white" if grid[i, j] < np.nanmean(grid) else "black",
                        fontsize=9)
        ax.set_xticks(range(len(limbs)), [str(v) for v in limbs])
        ax.set_yticks(range(len(bodies)), [str(v) for v in bodies])
        ax.set_xlabel("limb g_max")
        ax.set_ylabel("body g_max")
        ax.set_title(title)
        fig.colorbar(im, ax=ax, shrink=0.85)
    fig.suptitle("Fig. 6 on the stairs: mean over the seeds")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def lines(rows: list[dict[str, Any]], bodies: list[int], limbs: list[int],
          path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    for row, (key, label) in enumerate((("fitness", "straightness"),
                                        ("climb_max", "highest COM rise, m"))):
        for col, (xs, others, xname, oname, pick) in enumerate((
                (bodies, limbs, "body g_max", "limb", lambda b, o: (b, o)),
                (limbs, bodies, "limb g_max", "body", lambda limb, o: (o, limb)))):
            ax = axes[row, col]
            for o in others:
                stats_ = [mean_ci(cell(rows, *pick(x, o), key)) for x in xs]
                m = np.array([s[0] for s in stats_])
                h = np.nan_to_num(np.array([s[1] for s in stats_]))
                ax.plot(xs, m, marker="o", label=f"{oname} {o}")
                ax.fill_between(xs, m - h, m + h, alpha=0.12)
            ax.set_xlabel(xname)
            ax.set_ylabel(f"{label} (mean, 95% CI)")
            ax.set_xticks(xs)
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
    fig.suptitle("Fig. 6a-b: against body size (left) and limb size (right)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(rows: list[dict[str, Any]]) -> str:
    bodies = sorted({r["body"] for r in rows})
    limbs = sorted({r["limb"] for r in rows})
    reached = sum(r["steps"] > 0 for r in rows)
    out = [f"{len(rows)} successful evaluations; body g_max {bodies}, limb g_max {limbs}; "
           f"{reached} reached a step of the stairs", ""]
    for key, name, fmt in (("fitness", "Straightness (0 for a body that did not move)", ".2f"),
                           ("climb_max", "Climb (the highest COM rise over the settled "
                            "height, m)", ".3f"),
                           ("climb", "COM rise at the end (m; negative: it sank or fell)",
                            ".3f"),
                           ("distance", "Net distance (m)", ".2f")):
        out += [f"**{name}**, mean ± std over the seeds:", ""]
        out += table(rows, bodies, limbs, key, fmt)
        out.append("")
        if key in ("distance", "climb"):
            continue
        s = statistics(rows, bodies, limbs, key)
        rho, p, n = s["spearman_all"]
        out.append(f"- body size: Spearman rho = {rho:+.2f}, p = {p:.2g} (n = {n}); per limb "
                   "g_max: " + ", ".join(f"{limb}: {r:+.2f} (p = {q:.2g})" for limb, (r, q, _)
                                         in s["spearman_by_limb"].items()))
        with_legs = [r for r in rows if r["body"] > bodies[0]]
        if with_legs:
            from scipy import stats

            rho2, p2 = stats.spearmanr([r["body"] for r in with_legs],
                                       [r[key] for r in with_legs])
            out.append(f"- body size without the smallest body: rho = {rho2:+.2f}, "
                       f"p = {p2:.2g} (n = {len(with_legs)})")
        out.append(f"- limb size, pooled over bodies: Kruskal-Wallis p = "
                   f"{s['kruskal_pooled']:.2g}; within each body g_max: " + ", ".join(
                       f"{b}: p = {q:.2g}" for b, q in s["kruskal_by_body"].items()))
        out.append("- best limb g_max per body g_max: " + ", ".join(
            f"{b}: {limb}" for b, limb in s["best_limb"].items()))
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the sweep's --out folder")
    args = parser.parse_args(argv)
    if not (args.folder / "results.csv").is_file():
        parser.error(f"{args.folder}: no results.csv (the --out folder of "
                     "tools/fig6_sweep.py)")
    rows = read(args.folder)
    if not rows:
        parser.error(f"{args.folder}/results.csv: no successful evaluation")
    bodies = sorted({r["body"] for r in rows})
    limbs = sorted({r["limb"] for r in rows})
    heatmaps(rows, bodies, limbs, args.folder / "fig6_heatmaps.png")
    lines(rows, bodies, limbs, args.folder / "fig6_lines.png")
    text = report(rows)
    (args.folder / "fig6_report.md").write_text(text + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
