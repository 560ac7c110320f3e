"""Delaunay edge sets from three libraries, timed on the same points, edges compared.

For uniform random points at each size (density one point per unit volume,
like a tissue at r_e = 1) times the best of a few calls of:

- ``qhull``: :func:`morphogen.delaunay.qhull_edges` (scipy's Qhull, the reference);
- ``tetgen``: :func:`morphogen.delaunay.tetgen_edges` (TetGen through tetgenpy,
  with its degeneracy checks);
- ``voro++``: Voronoi neighbours from ``pyvoro2`` in a box a margin larger than
  the points (Voronoi neighbours are the Delaunay neighbours when no cell of
  the diagram is cut by the box), when pyvoro2 is installed.

and says whether each gives Qhull's edges exactly. Writes DIR/bench_delaunay.json
and prints a markdown table.

    .venv/bin/python tools/bench_delaunay.py --out out/bench
    .venv/bin/python tools/bench_delaunay.py --sizes 443 2000 --tries 5
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from morphogen import delaunay


def best_ms(fn: Callable[[], object], tries: int) -> tuple[float, object]:
    """Fastest of ``tries`` calls in ms, and the last result."""
    times, result = [], None
    for _ in range(tries):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times), result


def voro_edges(points: np.ndarray) -> np.ndarray:
    """Voronoi neighbour pairs from Voro++ (pyvoro2), sorted like the Delaunay edges."""
    import pyvoro2

    lo, hi = points.min(axis=0) - 2.0, points.max(axis=0) + 2.0
    box = pyvoro2.Box(tuple(zip(lo.tolist(), hi.tolist(), strict=True)))
    cells = pyvoro2.compute(points, domain=box, return_vertices=False, return_faces=True,
                            return_adjacency=False, output="cells")
    pairs = [(c["id"], f["adjacent_cell"]) for c in cells for f in c["faces"]
             if f["adjacent_cell"] >= 0]
    e = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    n = len(points)
    key = np.unique(np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1]))
    return np.stack([key // n, key % n], axis=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[443, 2000, 10_000, 100_000])
    parser.add_argument("--tries", type=int, default=5, help="calls per timing (1 at 10^5)")
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    args = parser.parse_args(argv)
    if any(n < 5 for n in args.sizes) or args.tries < 1:
        parser.error("--sizes must be ≥ 5 and --tries ≥ 1")
    try:
        import pyvoro2  # noqa: F401
        have_voro = True
    except ImportError:
        have_voro = False
    rows = []
    for n in args.sizes:
        points = np.random.default_rng(n).uniform(0, n ** (1 / 3), (n, 3))
        tries = args.tries if n < 50_000 else 1
        q_ms, ref = best_ms(lambda p=points: delaunay.qhull_edges(p), tries)
        row: dict = {"points": n, "edges": len(ref), "qhull_ms": q_ms}
        if delaunay.tetgen_available():
            t_ms, e = best_ms(lambda p=points: delaunay.tetgen_edges(p), tries)
            row.update(tetgen_ms=t_ms, tetgen_same=bool(e is not None and np.array_equal(e, ref)))
        if have_voro:
            v_ms, e = best_ms(lambda p=points: voro_edges(p), tries)
            row.update(voro_ms=v_ms, voro_same=bool(np.array_equal(e, ref)))
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_delaunay.json").write_text(json.dumps(rows, indent=2))
    print("| points | edges | Qhull ms | TetGen ms (× faster, same edges) | Voro++ ms (same) |")
    print("|---:|---:|---:|---:|---:|")
    for r in rows:
        tg = (f"{r['tetgen_ms']:.1f} ({r['qhull_ms'] / r['tetgen_ms']:.1f}×, "
              f"{'yes' if r['tetgen_same'] else 'NO'})" if "tetgen_ms" in r else "–")
        vo = (f"{r['voro_ms']:.1f} ({'yes' if r['voro_same'] else 'NO'})"
              if "voro_ms" in r else "–")
        print(f"| {r['points']:,} | {r['edges']:,} | {r['qhull_ms']:.1f} | {tg} | {vo} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
