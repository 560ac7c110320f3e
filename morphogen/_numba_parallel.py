"""numba loops over cells or links on several threads (imported by :mod:`morphogen.kernels`
only, on demand, for graphs of at least ``kernels.PARALLEL_MIN_CELLS`` cells).

Each loop gives the bits of its one-thread version in :mod:`morphogen._numba_kernels`
(or :mod:`morphogen._numba_hops`) on any number of threads: a thread owns whole rows
(a link, a cell, or a block of cells) and does that row's operations in the serial
loop's order; nothing is summed across threads. The spring forces, which the serial
loop scatters link by link, are scattered per block of cells: a block's thread goes
through the links that may touch its cells in link order (:func:`block_spans`) and
makes their additions to its own cells only, exactly the additions, in the order, that the
serial scatter makes to those cells. The other loops are their one-thread versions'
source compiled with ``parallel=True`` (their rows in ``prange``; the largest relative
move's maximum over fixed blocks, which is order-free, its mean one sequential sum per
column). No ``fastmath``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from morphogen import _numba_hops, _numba_kernels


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


#: The loops that are one row per iteration in their one-thread versions (``prange``,
#: which a one-thread loop runs as ``range``), compiled again for several threads: the
#: same source, the same operations per row. Not cached: numba's cache would key both
#: compilations of one function alike; they compile once per process, at 10^6 cells.
link_vectors = njit(nogil=True, parallel=True)(_numba_kernels.link_vectors.py_func)
relative_max_move = njit(nogil=True, parallel=True)(_numba_kernels.relative_max_move.py_func)
euler_update = njit(nogil=True, parallel=True)(_numba_kernels.euler_update.py_func)
contacts = njit(nogil=True, parallel=True)(_numba_hops.contacts.py_func)
