"""Benchmark of the physics representations on the grown quadruped.

The quadruped of ``genomes/quadruped.yaml`` (``--seed``, default 0) is grown
once; for each representation (its genome's ``physics`` settings with the
row's overrides): a 2 s standing run (muscles off) on the floor scene, then
``--walk`` s of the genome's gait, then (first row only) a ``--long`` s run
checked for NaN or explosion. Reports ms per frame (1/240 s of
simulated time, all substeps), simulated seconds per wall second, the largest
bone strain and the height retention at rest (final / start COM height).
Then every acceptance check of the physical phase on the default
representation (skeleton, starfish, walking, ball, long run), each with its
measured value and whether it holds. Writes ``OUT/bench_physics.json`` and
``OUT/bench_physics.png`` and prints both tables.

    .venv/bin/python tools/bench_physics.py --out out/bench_physics
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from morphogen.physics import compile_body, load_scene
from morphogen.pipeline import behave, develop

ROWS = {
    "constraints, free cells parked (the genome's settings)": {},
    "constraints, every cell in PyBullet (exact_reads)": {"exact_reads": True},
    "constraints, 8 substeps": {"substeps": 8},
    "constraints, 2 substeps": {"substeps": 2},
    "softbody (spheres + FIXED bone, 50 it.)": {"backend": "softbody",
                                                "solver_iterations": 50},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench_physics")
    ap.add_argument("--walk", type=float, default=10.0, help="seconds of walking per row")
    ap.add_argument("--long", type=float, default=60.0, help="seconds of the long run")
    ap.add_argument("--seed", type=int, default=0, help="development seed")
    ap.add_argument("--seeds", type=int, default=8, help="behave seeds of the walk's "
                    "robustness table")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    embryo = develop(Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml",
                     seed=args.seed)
    rows = []
    base = embryo.genome.physics
    reference = behave(embryo, "floor", seconds=args.walk,
                       settings=base.model_copy(update={"exact_reads": True}))
    nudged = behave(embryo, "floor", seconds=args.walk, settings=base.model_copy(
        update={"exact_reads": True, "jitter": base.jitter * (1 + 1e-9)}))
    chaos = float(np.abs(nudged.com - reference.com).max())
    for index, (name, over) in enumerate(ROWS.items()):
        print(f"[{index + 1}/{len(ROWS)}] {name}", file=sys.stderr, flush=True)
        s = base.model_copy(update=over)
        rest = behave(embryo, "floor", seconds=2.0, muscles=False, settings=s).metrics
        run = behave(embryo, "floor", seconds=args.walk, settings=s)
        walk = run.metrics
        same = len(run.com) == len(reference.com)
        deviation = float(np.abs(run.com - reference.com).max()) if same else float("nan")
        frames = walk["steps"]
        rows.append({
            "representation": name, "cells": walk["cells"],
            "ms_per_frame": 1000 * walk["wall_seconds"] / frames if frames else float("nan"),
            "sim_s_per_wall_s": walk["sim_seconds"] / walk["wall_seconds"]
            if walk["wall_seconds"] > 0 else float("nan"),
            "bone_max_strain": rest["bone_max_strain"],
            "height_retention_at_rest": rest["com_final_height"] / rest["com_start"][2],
            "walk_distance_m": walk["distance"],
            "walk_final_height_ratio": walk["com_final_height"] / walk["com_start"][2],
            "nan_or_explosion": walk["nan_or_explosion"] or rest["nan_or_explosion"],
            "walk_com_deviation_from_exact_m": deviation,
        })
        if index == 0 and args.long > 0:
            long = behave(embryo, "floor", seconds=args.long, settings=s).metrics
            rows[-1]["long_run_s"] = long["sim_seconds"]
            rows[-1]["long_run_nan_or_explosion"] = long["nan_or_explosion"]
    checks = acceptance(embryo, rows[0])
    walks = [behave(embryo, "floor", seconds=10.0, seed=k).metrics for k in range(args.seeds)]
    robust = [{"behave_seed": k, "distance_m": m["distance"], "body_length_m": m["body_length"],
               "height_kept": m["com_final_height"] / m["com_start"][2],
               "holds": m["distance"] >= m["body_length"]
               and m["com_final_height"] >= 0.8 * m["com_start"][2]}
              for k, m in enumerate(walks)]
    (out / "bench_physics.json").write_text(json.dumps(
        {"seed": args.seed, "rows": rows, "acceptance": checks, "walk_seeds": robust,
         "chaos_floor_m": chaos}, indent=2))
    head = f"{'representation':56s} {'ms/frame':>8s} {'sim s/wall s':>12s} " \
           f"{'bone strain':>11s} {'height kept':>11s} {'walk m':>7s} {'COM dev m':>9s}"
    print(head)
    for r in rows:
        print(f"{r['representation']:56s} {r['ms_per_frame']:8.2f} "
              f"{r['sim_s_per_wall_s']:12.2f} {r['bone_max_strain']:11.2e} "
              f"{r['height_retention_at_rest']:11.2f} {r['walk_distance_m']:7.3f} "
              f"{r['walk_com_deviation_from_exact_m']:9.3f}")
    print(f"(COM dev: largest distance of the walk's COM from the exact_reads run's; "
          f"a 1e-9 change of the start jitter alone moves it {chaos:.3f} m)")
    print(f"\nthe walk over behave seeds 0-{args.seeds - 1} (development seed {args.seed}):")
    for r in robust:
        print(f"  seed {r['behave_seed']}: {r['distance_m']:.3f} m "
              f"(body {r['body_length_m']:.3f} m), height kept {r['height_kept']:.0%}"
              f"{'' if r['holds'] else '  (below a body length or fell)'}")
    print(f"\nacceptance (seed {args.seed}, default representation)")
    for c in checks:
        print(f"  {'holds' if c['holds'] else 'FAILS':5s}  {c['check']:58s} {c['value']}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(12, 3.5), dpi=100)
    names = [r["representation"] for r in rows]
    for a, key, label in zip(ax, ("sim_s_per_wall_s", "bone_max_strain",
                                  "height_retention_at_rest"),
                             ("sim s per wall s", "bone max strain", "height kept at rest"),
                             strict=True):
        a.barh(names, [r[key] for r in rows])
        a.set_title(label)
    ax[0].axvline(1.0, color="k", lw=1)
    for a in ax[1:]:
        a.set_yticklabels([])
    fig.tight_layout()
    fig.savefig(out / "bench_physics.png")


def acceptance(embryo, first_row: dict) -> list[dict]:
    """The physical phase's acceptance checks, measured on the grown embryo's body."""
    stand = behave(embryo, "floor", seconds=2.0, muscles=False).metrics
    skeleton = behave(embryo, "floor", seconds=2.0, dissolve_flesh=True, muscles=False).metrics
    starfish = behave(embryo, "floor", seconds=2.0, body=compile_body(embryo, bone=False),
                      muscles=False).metrics
    walk = behave(embryo, "floor", seconds=10.0).metrics
    again = behave(embryo, "floor", seconds=10.0).metrics
    ball = behave(embryo, "ball", seconds=10.0).metrics
    kept = skeleton["com_final_height"] / skeleton["com_start"][2]
    low = starfish["com_final_height"] / stand["com_final_height"]
    spread = starfish["footprint_area"] / max(stand["footprint_area"], 1e-12)
    diameter = 2 * load_scene("ball").ball.radius
    rows = [
        ("skeleton: bone strain <= 1%", f"{skeleton['bone_max_strain']:.2e}",
         skeleton["bone_max_strain"] <= 0.01),
        ("skeleton: final COM height >= 80% of start", f"{kept:.1%}", kept >= 0.8),
        ("starfish: final COM height <= 50% of the with-bone run", f"{low:.1%}", low <= 0.5),
        ("starfish: footprint area >= 1.5x the with-bone run", f"{spread:.2f}x", spread >= 1.5),
        ("walking 10 s: distance >= body length",
         f"{walk['distance']:.3f} m vs {walk['body_length']:.3f} m",
         walk["distance"] >= walk["body_length"]),
        ("walking: straightness (reported)", f"{walk['straightness']:.2f}", True),
        ("walking: same seed, same trajectory", str(walk["com_end"] == again["com_end"]),
         walk["com_end"] == again["com_end"]),
        ("ball: moved >= its diameter", f"{ball['ball_displacement']:.3f} m vs {diameter} m",
         (ball["ball_displacement"] or 0) >= diameter),
        ("long run: no NaN or explosion",
         f"{first_row.get('long_run_s', 0):g} s, exploded: "
         f"{first_row.get('long_run_nan_or_explosion')}",
         first_row.get("long_run_nan_or_explosion") is False),
        ("real time: sim s per wall s >= 1", f"{first_row['sim_s_per_wall_s']:.2f}",
         first_row["sim_s_per_wall_s"] >= 1.0),
    ]
    return [{"check": c, "value": v, "holds": bool(h)} for c, v, h in rows]


if __name__ == "__main__":
    main()
