"""numba-compiled per-link loops (imported by :mod:`morphogen.kernels` only, on demand).

Each loop does the operations of the numpy expression it replaces, summing
each cell's forces in link order like the sparse product, so results agree
with the numpy path to the last bit or two (see ``tests/test_neighbors.py``).
No ``fastmath``: runs stay bit-reproducible.
``cache=True`` keeps the machine code in ``__pycache__`` after the first
compilation (a few seconds, once per installation and numba version).

Per-link parameters arrive as 1-D float64 arrays of length 1 (one value for
every link) or E (one per link).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def link_vectors(x, links):  # pragma: no cover - compiled
    """(E, dim) x[j] − x[i] and (E,) their lengths."""
    n_links = links.shape[0]
    dim = x.shape[1]
    vec = np.empty((n_links, dim))
    r = np.empty(n_links)
    for e in range(n_links):
        i = links[e, 0]
        j = links[e, 1]
        s = 0.0
        for a in range(dim):
            d = x[j, a] - x[i, a]
            vec[e, a] = d
            s += d * d
        r[e] = np.sqrt(s)
    return vec, r


@njit(cache=True, nogil=True)
def spring_forces(vec, r, links, n_cells, k, r_e, r_0):  # pragma: no cover - compiled
    """(N, dim) forces of springs k (r − r_e) on links with r ≤ r_0, +f on i, −f on j."""
    n_links, dim = vec.shape
    f = np.zeros((n_cells, dim))
    sk = 1 if k.shape[0] > 1 else 0
    se = 1 if r_e.shape[0] > 1 else 0
    s0 = 1 if r_0.shape[0] > 1 else 0
    for e in range(n_links):
        re = r[e]
        if re <= r_0[e * s0]:
            t = k[e * sk] * (re - r_e[e * se]) / max(re, 1e-300)
            i = links[e, 0]
            j = links[e, 1]
            for a in range(dim):
                w = vec[e, a] * t
                f[i, a] += w
                f[j, a] -= w
    return f

