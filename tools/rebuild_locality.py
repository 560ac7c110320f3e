"""How local is a rebuild of the links? What moved, and what stopped being Delaunay.

A rebuild could re-triangulate only part of the cells (the ones that moved, or
the tetrahedra that are no longer Delaunay) if that part were small. This tool
runs a scene and, at every rebuild of the links, compares the positions at the
rebuild with those of the previous build:

- ``moved_half`` / ``moved_3q``: the share of cells whose move since the last
  build, relative to the mean move (the skin test's measure), exceeds half and
  three quarters of ``numerics.skin``: the seeds a re-triangulation of moved
  regions would start from;
- ``not_delaunay``: the share of the last build's tetrahedra (TetGen's, of the
  cells it linked) that are no longer Delaunay at the new positions (a shared
  face whose neighbour's opposite vertex lies inside the circumsphere, or the
  tetrahedron turned over), and ``touched``: the share of cells that are
  vertices of those: what a repair of the old triangulation would redo;
- ``born``: cells added since the last build.

Scenes: ``cubic`` and ``fcc`` are ``tools/bench_sa.py``'s lattices (a relaxing
cubic lattice and an fcc packing at rest, no division); a genome file grows
from one cell (births included).

    .venv/bin/python tools/rebuild_locality.py --scene cubic --cells 20000 --steps 200
    .venv/bin/python tools/rebuild_locality.py --scene genomes/quadruped.yaml --seeds 0 1

Results: a markdown table of the medians on stdout, every rebuild's row in
``OUT/rebuild_locality.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sa import LATTICES, scene_genome

from morphogen import Simulation
from morphogen.delaunay import circumspheres, shared_faces
from morphogen.neighbors import squared_moves


def triangulation(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TetGen's (T, 4) tetrahedra and (T, 4) neighbours (−1 on the hull) of ``points``."""
    import tetgenpy

    io = tetgenpy.TetgenIO()
    io.setup_points(np.ascontiguousarray(points, dtype=np.float64))
    out = tetgenpy.tetrahedralize("QznN", io)
    return (np.asarray(out.tetrahedra(), dtype=np.int64),
            np.asarray(out.neighbors(), dtype=np.int64))


def not_delaunay(points: np.ndarray, tets: np.ndarray, neighbours: np.ndarray,
                 sign: float) -> np.ndarray:
    """(T,) bool: tetrahedra turned over (orientation not ``sign``) or with a shared face
    whose neighbour's opposite vertex lies inside their circumsphere, at ``points``."""
    xyz = np.ascontiguousarray(points.T)
    volume6, centre, radius2 = circumspheres(xyz, tets, flat_too=True)
    turned = ~(sign * volume6 > 0)
    tet, _, other, opposite = shared_faces(tets, neighbours, each_once=False)
    gap = xyz[:, opposite] - centre[:, tet]
    inside = ((gap * gap).sum(axis=0) < radius2[tet]) & ~turned[tet]
    bad = turned.copy()
    bad[tet[inside]] = True
    bad[other[inside]] = True
    return bad


def relative_moves(reference: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(N,) each cell's move since ``reference``, relative to the mean move."""
    return np.sqrt(squared_moves(positions - reference))


def rebuild_rows(sim: Simulation, steps: int | None, skin: float) -> list[dict[str, Any]]:
    """Run ``sim`` (started) and measure every rebuild against the previous build."""
    rows: list[dict[str, Any]] = []
    last = {"graph": sim.graph}

    def on_step(s: Simulation) -> None:
        graph, before = s.graph, last["graph"]
        if graph is before or before is None or graph is None:
            return
        last["graph"] = graph
        old, n_old = before.reference, before.n_cells
        now = graph.reference[:n_old]  # the positions the new graph was built at
        if n_old < 5:
            return
        tets, neighbours = triangulation(old)
        a, b, c, d = (old[tets[0, k]] for k in range(4))
        sign = 1.0 if np.dot(b - a, np.cross(c - a, d - a)) > 0 else -1.0
        bad = not_delaunay(now, tets, neighbours, sign)
        touched = np.zeros(n_old, dtype=bool)
        touched[tets[bad].reshape(-1)] = True
        moves = relative_moves(old, now)
        rows.append({"step": s.step, "cells": graph.n_cells, "born": graph.n_cells - n_old,
                     "moved_half": float(np.mean(moves > 0.5 * skin)),
                     "moved_3q": float(np.mean(moves > 0.75 * skin)),
                     "not_delaunay": float(bad.mean()), "touched": float(touched.mean())})

    sim.run(steps=steps, progress=on_step)
    return rows


def summary(label: str, rows: list[dict[str, Any]]) -> str:
    """One markdown table row of medians over ``rows``."""
    if not rows:
        return f"| {label} | 0 | | | | | |"

    def med(key: str) -> float:
        return statistics.median(r[key] for r in rows)

    return (f"| {label} | {len(rows)} | {med('born'):.0f} | {med('moved_half'):.1%} | "
            f"{med('moved_3q'):.2%} | {med('not_delaunay'):.1%} | {med('touched'):.1%} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", default="cubic",
                        help="cubic, fcc (bench_sa's lattices) or a genome file (default cubic)")
    parser.add_argument("--cells", type=int, default=20000, help="lattice cells (default 20000)")
    parser.add_argument("--steps", type=int, default=200, help="lattice steps (default 200)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds (default 0)")
    parser.add_argument("--out", type=Path, default=Path("out/rebuild_locality"))
    args = parser.parse_args(argv)
    if args.cells < 100 or args.steps < 1:
        parser.error("--cells must be at least 100 and --steps at least 1")
    lines = ["| scene, seed | rebuilds | median born | moved > skin/2 | moved > 3/4 skin "
             "| tetrahedra no longer Delaunay | cells they touch |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    every: dict[str, list[dict[str, Any]]] = {}
    for seed in args.seeds:
        if args.scene in LATTICES:
            positions = LATTICES[args.scene](args.cells, seed=seed)
            genome: Any = scene_genome(positions, args.steps)
            label, steps = f"{args.scene} {args.cells}, {seed}", args.steps
        else:
            if not Path(args.scene).is_file():
                parser.error(f"--scene: {args.scene!r} is neither cubic, fcc nor a file")
            genome, label, steps = args.scene, f"{Path(args.scene).stem}, {seed}", None
        sim = Simulation(genome, seed=seed)
        if sim.model.genome.dimensions != 3:
            parser.error(f"--scene: {label.split(',')[0]} is {sim.model.genome.dimensions}D; "
                         "the tetrahedra measured here need 3D")
        sim.start()
        skin = sim.model.genome.development.numerics.skin
        rows = rebuild_rows(sim, steps, skin)
        every[label] = rows
        lines.append(summary(label, rows))
        print(f"[rebuild_locality] {label}: {len(rows)} rebuilds", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rebuild_locality.json").write_text(json.dumps(every, indent=1) + "\n",
                                                    encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
