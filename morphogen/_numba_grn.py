"""numba-compiled layers of the gene network (imported by :mod:`morphogen.kernels` only,
on demand).

A layer's logits s · (Σ_c x_c w_jc − θ_j) for each cell, the products added from the
first input to the last as :func:`morphogen.ordered.row_products` adds them, so the
numpy path's bits; the logistic stays numpy's in both paths. No ``fastmath``;
``cache=True`` as in :mod:`morphogen._numba_kernels`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def row_logits(x, w, theta, s):  # pragma: no cover - compiled
    """(n, m) s · (x @ wᵀ − θ) of (n, k) ``x``, (m, k) ``w`` and (m,) ``theta``."""
    n, k = x.shape
    m = w.shape[0]
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for c in range(k):
                acc += x[i, c] * w[j, c]
            out[i, j] = s * (acc - theta[j])
    return out


@njit(cache=True, nogil=True)
def segmentation_logits(inputs, reached, w, theta, s):  # pragma: no cover - compiled
    """(n, m) logits of the segmentation genes, inputs an unreached axis as 0, and
    (n, m) bool: the genes reading an axis the cell is not reached by."""
    n, k = inputs.shape
    m = w.shape[0]
    x = np.zeros((n, k))
    off = np.zeros((n, m), dtype=np.bool_)
    for i in range(n):
        for c in range(k):
            if reached[i, c]:
                x[i, c] = inputs[i, c]
            else:
                for j in range(m):
                    if w[j, c] != 0.0:
                        off[i, j] = True
    return row_logits(x, w, theta, s), off


@njit(cache=True, nogil=True)
def identities(ident, min_expression, codes, fallback):  # pragma: no cover - compiled
    """(n,) cell types and (n,) identity gene (−1: none) of (n, n_I) identity levels:
    the first most expressed gene if it reaches ``min_expression``."""
    n, m = ident.shape
    types = np.empty(n, dtype=np.int64)
    identity = np.empty(n, dtype=np.int64)
    for i in range(n):
        top = 0
        for j in range(1, m):
            if ident[i, j] > ident[i, top]:
                top = j
        if ident[i, top] >= min_expression:
            types[i] = codes[top]
            identity[i] = top
        else:
            types[i] = fallback
            identity[i] = -1
    return types, identity
