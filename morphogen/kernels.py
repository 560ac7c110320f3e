"""Per-link hot loops, compiled with numba for large graphs.

Measuring every link (x[j] − x[i] and its length) and scattering spring forces
back to cells are the inner loops of the mechanics. Below :data:`MIN_CELLS`
cells they run as numpy/scipy.sparse expressions; from :data:`MIN_CELLS` on,
as numba-compiled loops (``morphogen._numba_kernels``), about twice as fast
for the whole mechanics at 10^5 cells. They do the same operations without
``fastmath``; link vectors are identical, lengths and forces agree to the last
bit or two (numpy's einsum adds the squares in another order; see
``tests/test_neighbors.py``).

numba is imported on the first use above the threshold only, so small runs
(growing ``genomes/blob.yaml`` to 600 cells) never import it. The choice
depends on the number of cells alone, so a run takes the same path at every
step with the same cell count, and a genome and seed give bit-identical
results run to run. Without numba installed, or with the environment
variable ``MORPHOGEN_NUMBA=0``, the numpy path is used at every size.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

#: Graphs of at least this many cells use the compiled loops.
MIN_CELLS = 10_000

_compiled: Any = None  # None: not tried yet; False: unavailable; else the module
#: Seconds spent importing numba and loading (or compiling) the kernels, once.
load_seconds: float | None = None


def disabled_by_env() -> bool:
    """Whether the environment variable ``MORPHOGEN_NUMBA`` turns numba off (0/no/off/false)."""
    return os.environ.get("MORPHOGEN_NUMBA", "").strip().lower() in ("0", "no", "off", "false")


def _load() -> Any:
    global _compiled, load_seconds
    if _compiled is None:
        t0 = time.perf_counter()
        if disabled_by_env():
            _compiled = False
        else:
            try:
                from morphogen import _numba_kernels
            except Exception:  # not installed, or an installation numba refuses
                _compiled = False
            else:
                _compiled = _numba_kernels
        load_seconds = time.perf_counter() - t0
    return _compiled or None


def available() -> bool:
    """Whether the compiled loops can be used (numba importable and not disabled)."""
    return _load() is not None


def enabled(n_cells: int) -> bool:
    """Whether a graph of ``n_cells`` cells uses the compiled loops (imports numba if so)."""
    return n_cells >= MIN_CELLS and _load() is not None


def _params(value: Any) -> np.ndarray:
    return np.ascontiguousarray(np.atleast_1d(np.asarray(value, dtype=np.float64)))


def link_vectors(x: np.ndarray, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, dim) link vectors x[j] − x[i] and (E,) lengths, compiled.

    Args:
        x: (N, dim) positions.
        links: (E, 2) int64 pairs.
    """
    mod = _load()
    return mod.link_vectors(np.ascontiguousarray(x, dtype=np.float64),
                            np.ascontiguousarray(links, dtype=np.int64))


def spring_forces(vec: np.ndarray, r: np.ndarray, links: np.ndarray, n_cells: int, k: Any,
                  r_e: Any, r_0: Any) -> np.ndarray:
    """(N, dim) forces of the springs k (r − r_e) on links with r ≤ r_0, compiled.

    Each link adds f = k (r − r_e) / r · (x_j − x_i) to cell i and −f to cell j.

    Args:
        vec: (E, dim) link vectors. r: (E,) their lengths.
        links: (E, 2) int64 pairs. n_cells: N.
        k, r_e, r_0: floats or (E,) per-link values.
    """
    mod = _load()
    return mod.spring_forces(np.ascontiguousarray(vec), np.ascontiguousarray(r),
                             np.ascontiguousarray(links, dtype=np.int64), int(n_cells),
                             _params(k), _params(r_e), _params(r_0))



def nearly_cospherical(points: np.ndarray, tets: np.ndarray, neighbours: np.ndarray,
                       tolerance: float) -> bool:
    """Compiled :func:`morphogen.delaunay._nearly_cospherical` (same arguments, tolerance)."""
    mod = _load()
    return bool(mod.nearly_cospherical(np.ascontiguousarray(points, dtype=np.float64),
                                       np.ascontiguousarray(tets, dtype=np.int64),
                                       np.ascontiguousarray(neighbours, dtype=np.int64),
                                       float(tolerance)))
