"""numba-compiled division fields (imported by :mod:`morphogen.kernels` only, on demand).

The leading tip of :func:`plugins.meristem.leading_tip` in one call: the
same link vectors, lengths and dot products, the squares and products added
in column order (as :mod:`morphogen.ordered` adds them for the numpy path),
then the tip and its widening in integers, so the cells are the numpy path's (see
``tests/test_limbs.py``). No ``fastmath``; ``cache=True`` as in
:mod:`morphogen._numba_kernels`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _dot(a0, a1, a2, b0, b1, b2, dim):  # pragma: no cover - compiled
    """a · b of 2- or 3-vectors, the products added in column order."""
    if dim == 2:
        return a0 * b0 + a1 * b1
    return (a0 * b0 + a1 * b1) + a2 * b2


@njit(cache=True, nogil=True)
def leading_tip(x, links, region, polarity, counter, width, radius, piece,
                ahead_cos):  # pragma: no cover - compiled
    """(N,) bool: ``plugins.meristem.leading_tip``'s cells, bit for bit.

    Args:
        x: (N, dim) positions, dim 2 or 3. links: (E, 2) int64. region: (N,) bool.
        polarity: (N, dim). counter: (N,) int. width, radius: the tip's.
        piece: (N,) int64 piece labels. ahead_cos: cos of the cone ahead.
    """
    n, dim = x.shape
    blocked = np.zeros(n, dtype=np.bool_)
    inner = np.zeros(links.shape[0], dtype=np.bool_)
    for e in range(links.shape[0]):
        i = links[e, 0]
        j = links[e, 1]
        if not (region[i] and region[j]):
            continue
        inner[e] = True
        d0 = x[j, 0] - x[i, 0]
        d1 = x[j, 1] - x[i, 1]
        d2 = x[j, 2] - x[i, 2] if dim == 3 else 0.0
        squares = d0 * d0 + d1 * d1
        if dim == 3:
            squares = squares + d2 * d2
        ahead = ahead_cos * (np.sqrt(squares) + 1e-12)
        p2 = polarity[i, 2] if dim == 3 else 0.0
        if _dot(d0, d1, d2, polarity[i, 0], polarity[i, 1], p2, dim) > ahead:
            blocked[i] = True
        q2 = polarity[j, 2] if dim == 3 else 0.0
        if _dot(-d0, -d1, -d2, polarity[j, 0], polarity[j, 1], q2, dim) > ahead:
            blocked[j] = True
    face = np.zeros(n, dtype=np.bool_)
    for c in range(n):
        if region[c] and not blocked[c]:
            for a in range(dim):
                if polarity[c, a] != 0:
                    face[c] = True
                    break
    n_pieces = 0
    for c in range(n):
        n_pieces = max(n_pieces, piece[c] + 1)
    top = np.full(n_pieces, -1, dtype=np.int64)
    values = np.full(n, -1, dtype=np.int64)
    for c in range(n):
        if face[c] and counter[c] >= 0:
            values[c] = counter[c]
        if values[c] > top[piece[c]]:
            top[piece[c]] = values[c]
    out = np.zeros(n, dtype=np.bool_)
    for c in range(n):
        out[c] = values[c] >= 0 and values[c] >= top[piece[c]] - width
    for _ in range(radius):
        grown = out.copy()
        for e in range(links.shape[0]):
            if not inner[e]:
                continue
            i = links[e, 0]
            j = links[e, 1]
            if face[i] and face[j]:
                if out[i]:
                    grown[j] = True
                if out[j]:
                    grown[i] = True
        out = grown
    return out


@njit(cache=True, nogil=True)
def region_pieces(links, region, n):  # pragma: no cover - compiled
    """(N,) int32 connected-piece label of every cell over the links with both ends in
    ``region``, numbered by each piece's lowest cell (scipy's ``connected_components``
    labels: a cell outside the region, or without such a link, is a piece of its own)."""
    parent = np.arange(n)
    for e in range(links.shape[0]):
        i = links[e, 0]
        j = links[e, 1]
        if region[i] and region[j]:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            while parent[j] != j:
                parent[j] = parent[parent[j]]
                j = parent[j]
            if i < j:
                parent[j] = i
            elif j < i:
                parent[i] = j
    label = np.full(n, -1, dtype=np.int32)
    count = 0
    for c in range(n):
        root = c
        while parent[root] != root:
            root = parent[root]
        if label[root] < 0:
            label[root] = count
            count += 1
        label[c] = label[root]
    return label


@njit(cache=True, nogil=True)
def link_moments(vec, links, values, cells):  # pragma: no cover - compiled
    """(K, dim, dim) Σ Δx Δxᵀ and (K, dim) Σ Δc Δx over the links of each of ``cells``
    (K,), each row's links added in link order from zero, as the sparse incidence
    product of ``neighbors.link_gradient`` adds them; Δc = c_j − c_i."""
    n_links, dim = vec.shape
    k = cells.shape[0]
    row = np.full(values.shape[0], -1, dtype=np.int64)
    for r in range(k):
        row[cells[r]] = r
    moment = np.zeros((k, dim, dim))
    rhs = np.zeros((k, dim))
    for e in range(n_links):
        i = links[e, 0]
        j = links[e, 1]
        if row[i] < 0 and row[j] < 0:
            continue
        dc = -values[i] + values[j]
        for end in range(2):
            r = row[i] if end == 0 else row[j]
            if r < 0:
                continue
            for a in range(dim):
                rhs[r, a] += vec[e, a] * dc
                for b in range(dim):
                    moment[r, a, b] += vec[e, a] * vec[e, b]
    return moment, rhs
