"""Where Qhull's Delaunay edges leave the exact ones near a tie, against the tie thresholds.

Random points about a cube's corner and its three neighbours, the opposite corner
moved off their common sphere by a fraction t of its radius (t from 1e-15 to 1e-7,
both ways), the whole set shifted by an offset. For each offset the table gives
the largest lifted distance from the sphere (unit-ball coordinates, the measure of
:mod:`morphogen.delaunay`) at which Qhull's edges differ from TetGen's (exact
predicates), whether Qhull kept a point as coplanar, and the thresholds that
:func:`morphogen.delaunay.tie_thresholds` gives those points. The tie threshold
must lie above Qhull's differences for the backends to agree.

    .venv/bin/python tools/tie_zone.py --seeds 6
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from morphogen import delaunay

CORNERS = np.array([[3, 3, 3], [3.5, 3, 3], [3, 3.5, 3], [3, 3, 3.5], [3.5, 3.5, 3.5]], float)


def exact_edges(points: np.ndarray) -> np.ndarray:
    """(E, 2) sorted edges of TetGen's triangulation of ``points``, with no tie scan."""
    import tetgenpy

    io = tetgenpy.TetgenIO()
    io.setup_points(points)
    out = tetgenpy.tetrahedralize("QzenN", io)
    pairs = np.sort(np.asarray(out.edges(), dtype=np.int64).reshape(-1, 2), axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def lifted_gap(points: np.ndarray, five: np.ndarray) -> float:
    """Lifted distance of ``points[five[4]]`` from the sphere through the other four,
    with ``points`` (N, 3) scaled into the unit ball about their mean."""
    centred = points - points.mean(axis=0)
    unit = centred / np.sqrt(np.max(np.einsum("ij,ij->i", centred, centred)))
    a, b, c, d, e = unit[five]
    rows = np.array([b - a, c - a, d - a])
    centre = np.linalg.solve(rows, 0.5 * np.array([b @ b - a @ a, c @ c - a @ a, d @ d - a @ a]))
    return float(abs((e - centre) @ (e - centre) - (a - centre) @ (a - centre))
                 / np.sqrt(1 + 4 * centre @ centre))


def zone(offset: float, seeds: int) -> dict[str, float]:
    """The largest lifted distance where Qhull differs, and where it kept a coplanar
    point (0 where never), over ``seeds`` random backgrounds; and the thresholds."""
    from scipy.spatial import Delaunay

    differs = coplanar = 0.0
    points = CORNERS
    for seed in range(seeds):
        base = np.random.default_rng(seed).uniform(0, 6, (300, 3))
        base = base[np.min(np.abs(base - 3.25), axis=1) > 1.0]
        five = np.arange(len(base), len(base) + 5)
        for t in 10.0 ** np.arange(-15, -6.9, 0.25):
            for sign in (1, -1):
                corners = CORNERS.copy()
                corners[4] = 3.25 + (corners[4] - 3.25) * (1 + sign * t)
                points = np.concatenate([base, corners]) + offset
                gap = lifted_gap(points, five)
                if len(Delaunay(points, qhull_options="Qbb Qc Qz Q12").coplanar):
                    coplanar = max(coplanar, gap)
                if not np.array_equal(delaunay._qhull(points)[0], exact_edges(points)):
                    differs = max(differs, gap)
    tie, rounding = delaunay.tie_thresholds(points)
    return {"offset": offset, "differs": differs, "coplanar": coplanar, "tie": tie,
            "rounding": rounding}


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=6, help="random backgrounds (default 6)")
    parser.add_argument("--offsets", type=float, nargs="+", default=[0.0, 10.0, 100.0, 1000.0],
                        help="shifts of the points from the origin (default 0 10 100 1000)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds {args.seeds}: expected at least 1")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if not delaunay.tetgen_available():
        print("tie_zone needs tetgenpy (pip install 'morphogen[fast]')", file=sys.stderr)
        return 2
    print("| offset | Qhull differs up to | Qhull coplanar up to | tie threshold | margin |"
          " exact-tie threshold |")
    print("|---:|---:|---:|---:|---:|---:|")
    for offset in args.offsets:
        row = zone(offset, args.seeds)
        margin = row["tie"] / row["differs"] if row["differs"] else float("inf")
        print(f"| {offset:g} | {row['differs']:.1e} | {row['coplanar']:.1e} | {row['tie']:.1e} |"
              f" {margin:.0f}× | {row['rounding']:.1e} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
