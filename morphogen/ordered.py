"""Sums in an order the project fixes, for the numpy paths that compiled loops mirror.

numpy leaves the order of a reduction to itself: ``einsum("ij,ij->i")`` adds a
3-vector's squares as (x² + z²) + y² where its SIMD loop runs, and ``np.sum``
adds pairwise in blocks of eight. A compiled loop that must give the numpy
path's bits would have to follow those internals, which a numpy release may
change. These functions fix the order instead: a row's terms from the first
column to the last, an array's from the first entry to the last. The compiled
loops (``morphogen/_numba_*.py``) add in the same order with plain loops, so
both paths give the same bits on any numpy.
"""

from __future__ import annotations

import numpy as np


def squared_norms(v: np.ndarray) -> np.ndarray:
    """(E,) |v_e|² of the rows of (E, dim) ``v``: ((v_0² + v_1²) + v_2²), in column order."""
    out = v[:, 0] * v[:, 0]
    for a in range(1, v.shape[1]):
        out += v[:, a] * v[:, a]
    return out


def row_dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(E,) a_e · b_e of the rows of (E, dim) ``a`` and ``b``, the products added in
    column order."""
    out = a[:, 0] * b[:, 0]
    for k in range(1, a.shape[1]):
        out += a[:, k] * b[:, k]
    return out


def row_products(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(n, m) x @ wᵀ of (n, k) ``x`` and (m, k) ``w``, each entry's k products added
    from the first column to the last; a row of the result depends only on that row
    of ``x`` (a matrix product's blocking may not keep that)."""
    out = np.zeros((x.shape[0], w.shape[0]))
    for c in range(x.shape[1]):
        out += x[:, c:c + 1] * w[:, c]
    return out


def sequential_sum(v: np.ndarray) -> float:
    """Σ v over the (E,) array ``v``, added from the first entry to the last (0 if empty)."""
    if not len(v):
        return 0.0
    return float(np.add.accumulate(v)[-1])
