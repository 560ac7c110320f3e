"""numba loops over cells or links on several threads (imported by :mod:`morphogen.kernels`
only, on demand, for graphs of at least ``kernels.PARALLEL_MIN_CELLS`` cells).

Each loop gives the bits of its one-thread version in :mod:`morphogen._numba_kernels`
(or :mod:`morphogen._numba_hops`) on any number of threads: a thread owns whole rows
(a link, a cell, or a block of cells) and does that row's operations in the serial
loop's order; nothing is summed across threads. The spring forces, which the serial
loop scatters link by link, are scattered per block of cells: a block's thread goes
through the links that may touch its cells in link order (:func:`block_spans`) and
makes their additions to its own cells only, exactly the additions, in the order, that the
serial scatter makes to those cells. The
largest relative move takes a maximum over blocks, which is order-free; its mean
displacement stays one sequential sum per column.
No ``fastmath``; ``cache=True`` as in :mod:`morphogen._numba_kernels`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from morphogen._numba_kernels import squares3

#: Blocks of cells of :func:`relative_max_move`'s maximum (a fixed number: the result
#: does not depend on the threads).
MAX_BLOCKS = 64


@njit(cache=True, nogil=True, parallel=True)
def link_vectors(x, links):  # pragma: no cover - compiled
    """(E, dim) x[j] − x[i] and (E,) their lengths, one link per iteration."""
    n_links = links.shape[0]
    dim = x.shape[1]
    vec = np.empty((n_links, dim))
    r = np.empty(n_links)
    for e in prange(n_links):
        i = links[e, 0]
        j = links[e, 1]
        if dim == 3:
            u = x[j, 0] - x[i, 0]
            v = x[j, 1] - x[i, 1]
            w = x[j, 2] - x[i, 2]
            vec[e, 0] = u
            vec[e, 1] = v
            vec[e, 2] = w
            r[e] = np.sqrt(squares3(u, v, w))
        else:
            s = 0.0
            for a in range(dim):
                vec[e, a] = x[j, a] - x[i, a]
                s += vec[e, a] * vec[e, a]
            r[e] = np.sqrt(s)
    return vec, r


@njit(cache=True, nogil=True)
def block_spans(links, n_cells, n_blocks):  # pragma: no cover - compiled
    """(B, 2) int64: for each block of cells, the first link touching it and one past
    the last (0, 0 if none). Block b holds the cells from b·N // B up to (b + 1)·N // B.
    For links sorted by their first cell, a block's span is its cells' own links and
    those of the cells just before it that reach into it."""
    n_links = links.shape[0]
    block = np.empty(n_cells, dtype=np.int64)
    for b in range(n_blocks):
        block[b * n_cells // n_blocks:(b + 1) * n_cells // n_blocks] = b
    spans = np.zeros((n_blocks, 2), dtype=np.int64)
    seen = np.zeros(n_blocks, dtype=np.bool_)
    for e in range(n_links):
        for end in range(2):
            b = block[links[e, end]]
            if not seen[b]:
                seen[b] = True
                spans[b, 0] = e
            spans[b, 1] = e + 1
    return spans


@njit(cache=True, nogil=True, parallel=True)
def spring_forces(vec, r, links, n_cells, k, r_e, r_0, spans):  # pragma: no cover
    """(N, dim) forces of springs k (r − r_e) on links with r ≤ r_0, +f on i, −f on j,
    one block of cells per iteration (:func:`block_spans`).

    A block's thread goes through its span of links in link order and makes only the
    additions to its own cells: each cell gets the serial scatter's additions in the
    scatter's order, whatever the number of blocks.
    """
    dim = vec.shape[1]
    n_blocks = spans.shape[0]
    f = np.zeros((n_cells, dim))
    sk = 1 if k.shape[0] > 1 else 0
    se = 1 if r_e.shape[0] > 1 else 0
    s0 = 1 if r_0.shape[0] > 1 else 0
    for b in prange(n_blocks):
        lo = b * n_cells // n_blocks
        hi = (b + 1) * n_cells // n_blocks
        for e in range(spans[b, 0], spans[b, 1]):
            re = r[e]
            if re <= r_0[e * s0]:
                i = links[e, 0]
                j = links[e, 1]
                mine_i = lo <= i and i < hi
                mine_j = lo <= j and j < hi
                if not (mine_i or mine_j):
                    continue
                t = k[e * sk] * (re - r_e[e * se]) / max(re, 1e-300)
                if dim == 3:  # unrolled: the same operations, fewer loop branches
                    w0 = vec[e, 0] * t
                    w1 = vec[e, 1] * t
                    w2 = vec[e, 2] * t
                    if mine_i:
                        f[i, 0] += w0
                        f[i, 1] += w1
                        f[i, 2] += w2
                    if mine_j:
                        f[j, 0] -= w0
                        f[j, 1] -= w1
                        f[j, 2] -= w2
                else:
                    for a in range(dim):
                        w = vec[e, a] * t
                        if mine_i:
                            f[i, a] += w
                        if mine_j:
                            f[j, a] -= w
    return f


@njit(cache=True, nogil=True, parallel=True)
def relative_max_move(x, reference):  # pragma: no cover - compiled
    """max_i |d_i − mean(d)|², d = x − reference: the serial loop's value (the mean's
    columns summed in cell order; NaN if any square is NaN), the maximum over blocks."""
    n, dim = x.shape
    d = np.empty((n, dim))
    for i in prange(n):
        for a in range(dim):
            d[i, a] = x[i, a] - reference[i, a]
    mean = np.zeros(dim)
    for i in range(n):
        for a in range(dim):
            mean[a] += d[i, a]
    for a in range(dim):
        mean[a] /= n
    n_blocks = min(MAX_BLOCKS, n)
    best = np.zeros(n_blocks)
    for b in prange(n_blocks):
        lo = b * n // n_blocks
        hi = (b + 1) * n // n_blocks
        top = 0.0
        for i in range(lo, hi):
            if dim == 3:
                s = squares3(d[i, 0] - mean[0], d[i, 1] - mean[1], d[i, 2] - mean[2])
            else:
                s = 0.0
                for a in range(dim):
                    u = d[i, a] - mean[a]
                    s += u * u
            if s != s:
                top = s
                break
            if s > top:
                top = s
        best[b] = top
    worst = 0.0
    for b in range(n_blocks):
        if best[b] != best[b]:
            return best[b]
        if best[b] > worst:
            worst = best[b]
    return worst


@njit(cache=True, nogil=True, parallel=True)
def euler_update(x, h, mobility, force):  # pragma: no cover - compiled
    """x + (h · mobility[:, None]) · force, one cell per iteration."""
    n, dim = x.shape
    out = np.empty((n, dim))
    for i in prange(n):
        hm = h * mobility[i]
        for a in range(dim):
            out[i, a] = x[i, a] + hm * force[i, a]
    return out


@njit(cache=True, nogil=True, parallel=True)
def contacts(x, links, limit2):  # pragma: no cover - compiled
    """(E,) bool: |x[j] − x[i]|² <= ``limit2`` per link, one link per iteration."""
    n_links = links.shape[0]
    dim = x.shape[1]
    step = 1 if limit2.shape[0] > 1 else 0
    out = np.empty(n_links, dtype=np.bool_)
    for e in prange(n_links):
        i = links[e, 0]
        j = links[e, 1]
        if dim == 3:
            s = squares3(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2])
        else:
            s = 0.0
            for a in range(dim):
                dd = x[j, a] - x[i, a]
                s += dd * dd
        out[e] = s <= limit2[e * step]
    return out
