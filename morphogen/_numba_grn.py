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
