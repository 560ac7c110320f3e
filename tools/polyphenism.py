"""One genome, two worlds: limbs that grow toward a light (the environment's signal).

Grows ``genomes/phototropic.yaml`` (the quadruped whose limbs' division
heading also reads the environment's signal ``env:light``, each limb on one
shared heading) once in each environment file (as ``morphogen run
--environment`` does), over development seeds; measures each leg's heading
(base → tip; the base is the leg's three cells nearest the body's centre)
against the direction from its base to each world's light. Prints a table and
writes DIR/polyphenism.json.

    .venv/bin/python tools/polyphenism.py --jobs 2
    .venv/bin/python tools/polyphenism.py --seeds 0 --png docs/polyphenism.png
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from walk_seeds import seed_list

WORLDS = ("genomes/worlds/light_below.yaml", "genomes/worlds/light_ahead.yaml")
LIMBS = ("short_limb", "long_limb")


def light_of(world: str) -> np.ndarray:
    with open(world) as f:
        return np.asarray(yaml.safe_load(f)["signals"][0]["at"], float)


def grow(genome_path: str, world: str, seed: int) -> Any:
    """The genome grown in the world of the environment file ``world``."""
    from morphogen.plugins.environment import with_environment

    import morphogen

    return morphogen.develop(with_environment(genome_path, world), seed=seed)


def one(genome_path: str, world: str, seed: int) -> dict[str, Any]:
    from morphogen.expect import mean_angle_to, piece_headings

    embryo = grow(genome_path, world, seed)
    headings = piece_headings(embryo, list(LIMBS), 5)
    return {"world": world, "seed": seed, "cells": embryo.n_cells, "legs": len(headings),
            "regions": len({t for t in np.unique(embryo.cell_type)
                                if embryo.type_names[t].startswith("body.")}),
            "angle_to": {w: mean_angle_to(headings, light_of(w)) for w in WORLDS}}


def picture(genome_path: str, seed: int, path: Path) -> Path:
    """A PNG of one seed grown in each world: cells by module, the light's direction
    drawn from the body's centre."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from morphogen.atomic import atomic_savefig

    fig = plt.figure(figsize=(10, 5), dpi=100)
    colors = np.array(["#c8c8c8", "#d62728", "#1f77b4"])
    for k, world in enumerate(WORLDS):
        embryo = grow(genome_path, world, seed)
        centre = embryo.positions[embryo.module == 0].mean(axis=0)
        x = embryo.positions - centre
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=colors[np.minimum(embryo.module, 2)], s=8,
                   edgecolors="none")
        to = light_of(world) - centre
        to = 9.0 * to / np.linalg.norm(to)
        ax.quiver(0, 0, 0, *to, color="orange", linewidth=3, arrow_length_ratio=0.25)
        span = np.abs(x).max()
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(-span, span)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        ax.set_title(f"{Path(world).stem}: legs toward the light (arrow)")
    fig.suptitle(f"one genome, two worlds (seed {seed}): body grey, short legs red, "
                 "long legs blue")
    out = atomic_savefig(fig, path, bbox_inches="tight")
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genome", default="genomes/phototropic.yaml")
    parser.add_argument("--seeds", default="0-15")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("out/polyphenism"))
    parser.add_argument("--png", type=Path, default=None, metavar="FILE.png",
                        help="also picture the first seed in both worlds")
    args = parser.parse_args(argv)
    try:
        seeds = seed_list(args.seeds)
    except ValueError as exc:
        parser.error(str(exc))
    jobs = [(args.genome, w, s) for w in WORLDS for s in seeds]
    with ProcessPoolExecutor(max(args.jobs, 1)) as pool:
        rows = list(pool.map(one, *zip(*jobs, strict=True)))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "polyphenism.json").write_text(json.dumps(rows, indent=2))
    print("| grown in | legs (median) | body regions (median) | mean leg angle to its light "
          "(median over seeds) | to the other world's light | seeds within 20° of its light |")
    print("|---|---:|---:|---:|---:|---:|")
    for w in WORLDS:
        mine = [r for r in rows if r["world"] == w]
        other = next(o for o in WORLDS if o != w)
        own = [r["angle_to"][w] for r in mine]
        print(f"| {Path(w).stem} | {np.median([r['legs'] for r in mine]):.0f} | "
              f"{np.median([r['regions'] for r in mine]):.0f} | {np.median(own):.0f}° | "
              f"{np.median([r['angle_to'][other] for r in mine]):.0f}° | "
              f"{sum(a <= 20 for a in own)}/{len(own)} |")
    if args.png is not None:
        print(f"picture {picture(args.genome, seeds[0], args.png)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
