"""numba-compiled hop counters over a region's CSR links (imported by
:mod:`morphogen.kernels` only, on demand).

One call does a module's whole step of :mod:`plugins.gradients`: one source
per axis and connected piece, the counters' synchronous hops (or exact
breadth-first distances), the sources' hops up their seek scores and the
quorum stop. Counters are integers and the scores are added term by term in
the order of the numpy path (``plugins.gradients._scores``), so the results
are the numpy path's bit for bit (see ``tests/test_gradients.py``).
No ``fastmath``; ``cache=True`` as in :mod:`morphogen._numba_kernels`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from morphogen._numba_kernels import squares3

#: As ``plugins.gradients.UNREACHED`` (the core does not import the plugins).
UNREACHED = np.iinfo(np.int32).max // 2


@njit(cache=True, nogil=True)
def build_region(links, inside, touching):  # pragma: no cover - compiled
    """A module's region over a graph's links, as ``plugins.gradients`` builds it.

    Args:
        links: (E, 2) int64 pairs i < j, sorted. inside: (N,) bool, the region's
            cells. touching: (E,) bool, the links kept, or (0,): all.

    Returns:
        cells (n,) int64, indptr (n + 1,) int32, indices (nnz,) int32 local
        neighbours (per row: the lower ends of its links, then the upper ones, each
        in link order, as the numpy path's stable sort leaves them), degree (n,)
        int64, outside (n,) int64 links leaving the region, and component (n,)
        int64 piece labels (numbered by each piece's lowest cell).
    """
    n_all = inside.shape[0]
    every = touching.shape[0] == 0
    local = np.full(n_all, -1, dtype=np.int64)
    n = 0
    for c in range(n_all):
        if inside[c]:
            local[c] = n
            n += 1
    cells = np.empty(n, dtype=np.int64)
    for c in range(n_all):
        if inside[c]:
            cells[local[c]] = c
    degree = np.zeros(n, dtype=np.int64)
    outside = np.zeros(n, dtype=np.int64)
    for e in range(links.shape[0]):
        i = links[e, 0]
        j = links[e, 1]
        if inside[i] and inside[j]:
            if every or touching[e]:
                degree[local[i]] += 1
                degree[local[j]] += 1
        elif inside[i]:
            outside[local[i]] += 1
        elif inside[j]:
            outside[local[j]] += 1
    indptr = np.zeros(n + 1, dtype=np.int32)
    for c in range(n):
        indptr[c + 1] = indptr[c] + degree[c]
    cursor = indptr[:n].copy()
    indices = np.empty(indptr[n], dtype=np.int32)
    for upper in (True, False):  # rows' lower neighbours first, then their upper ones
        for e in range(links.shape[0]):
            i = links[e, 0]
            j = links[e, 1]
            if inside[i] and inside[j] and (every or touching[e]):
                row, other = (local[j], local[i]) if upper else (local[i], local[j])
                indices[cursor[row]] = other
                cursor[row] += 1
    return cells, indptr, indices, degree, outside, components(indptr, indices, n)


@njit(cache=True, nogil=True)
def components(indptr, indices, n):  # pragma: no cover - compiled
    """(n,) int64 connected-piece labels over symmetric CSR links, numbered in the
    order of each piece's lowest cell."""
    label = np.full(n, -1, dtype=np.int64)
    stack = np.empty(max(n, 1), dtype=np.int64)
    pieces = 0
    for c in range(n):
        if label[c] >= 0:
            continue
        label[c] = pieces
        stack[0] = c
        top = 1
        while top:
            top -= 1
            v = stack[top]
            for e in range(indptr[v], indptr[v + 1]):
                u = indices[e]
                if label[u] < 0:
                    label[u] = pieces
                    stack[top] = u
                    top += 1
        pieces += 1
    return label


@njit(cache=True, nogil=True)
def _one_source_per_piece(component, src_in):  # pragma: no cover - compiled
    """``plugins.gradients._one_source_per_component``: per axis and piece, its lowest
    flagged cell, or its lowest cell when none is flagged."""
    n, n_axes = src_in.shape
    n_comp = 0
    for c in range(n):
        n_comp = max(n_comp, component[c] + 1)
    sources = np.zeros((n, n_axes), dtype=np.bool_)
    holder = np.empty(n_comp, dtype=np.int64)
    for a in range(n_axes):
        holder[:] = -1
        for c in range(n):  # the lowest flagged cell of each piece
            if src_in[c, a] and holder[component[c]] < 0:
                holder[component[c]] = c
        for c in range(n):  # pieces without one: their lowest cell
            if holder[component[c]] < 0:
                holder[component[c]] = c
        for p in range(n_comp):
            sources[holder[p], a] = True
    return sources


@njit(cache=True, nogil=True)
def _relax(indptr, indices, g, sources, hops):  # pragma: no cover - compiled
    """``plugins.gradients.relax`` on (n, A) int64 ``g`` (UNREACHED where unknown):
    ``hops`` synchronous hops, or exact breadth-first distances (``hops`` < 0)."""
    n, n_axes = g.shape
    if hops < 0:
        out = np.full((n, n_axes), UNREACHED, dtype=np.int64)
        queue = np.empty(max(n, 1), dtype=np.int64)
        for a in range(n_axes):
            head = 0
            tail = 0
            for c in range(n):
                if sources[c, a]:
                    out[c, a] = 0
                    queue[tail] = c
                    tail += 1
            while head < tail:
                v = queue[head]
                head += 1
                for e in range(indptr[v], indptr[v + 1]):
                    u = indices[e]
                    if out[u, a] == UNREACHED:
                        out[u, a] = out[v, a] + 1
                        queue[tail] = u
                        tail += 1
        return out
    g = g.copy()
    for c in range(n):
        for a in range(n_axes):
            if sources[c, a]:
                g[c, a] = 0
    new = np.empty_like(g)
    for _ in range(hops):
        for c in range(n):
            for a in range(n_axes):
                if sources[c, a]:
                    new[c, a] = 0
                    continue
                best = UNREACHED
                for e in range(indptr[c], indptr[c + 1]):
                    v = g[indices[e], a] + 1
                    if v < best:
                        best = v
                new[c, a] = best
        g, new = new, g
    return g


@njit(cache=True, nogil=True)
def _score(g, c, a, far, p, q, border, equator_weight, outside):  # pragma: no cover
    """``plugins.gradients._scores`` of cell ``c`` for axis ``a``: the same terms in
    the same order (index ``A`` is the padding column: 0, always known)."""
    n_axes = g.shape[1]
    s = 0.0
    known = True
    for t in range(far.shape[1]):
        b = far[a, t]
        if b < n_axes:
            if g[c, b] < UNREACHED:
                s += float(g[c, b])
            else:
                s += 0.0
                known = False
        else:
            s += 0.0
    for t in range(p.shape[1]):
        x = 0.0
        y = 0.0
        if p[a, t] < n_axes:
            if g[c, p[a, t]] < UNREACHED:
                x = float(g[c, p[a, t]])
            else:
                known = False
        if q[a, t] < n_axes:
            if g[c, q[a, t]] < UNREACHED:
                y = float(g[c, q[a, t]])
            else:
                known = False
        s -= equator_weight * max(abs(x - y) - 1.0, 0.0)
    s += border[a] * outside[c]
    return s if known else -np.inf


@njit(cache=True, nogil=True)
def _hop_sources(indptr, indices, g, sources, hops, far, p, q, border, equator_weight,
                 outside, bias, has_bias):  # pragma: no cover - compiled
    """``plugins.gradients._hop_sources`` (in place) with the scores of the cells it
    visits computed as it visits them."""
    n, n_axes = sources.shape
    occupied = np.zeros(n, dtype=np.bool_)
    for c in range(n):
        for a in range(n_axes):
            if sources[c, a]:
                occupied[c] = True
    starts = np.empty(n, dtype=np.int64)
    for a in range(n_axes):
        count = 0
        for c in range(n):  # this axis' sources before any of them moves
            if sources[c, a]:
                starts[count] = c
                count += 1
        for k in range(count):
            start = starts[k]
            s = start
            for _ in range(hops):
                here = _score(g, s, a, far, p, q, border, equator_weight, outside)
                if has_bias:
                    here += bias[s, a]
                best = -1
                best_score = 0.0
                for e in range(indptr[s], indptr[s + 1]):
                    u = indices[e]
                    if occupied[u]:
                        continue
                    value = _score(g, u, a, far, p, q, border, equator_weight, outside)
                    if has_bias:
                        value += bias[u, a]
                    if best < 0 or value > best_score or (value != value
                                                           and best_score == best_score):
                        best = u
                        best_score = value
                if best < 0 or best_score <= here:
                    break
                s = best
            if s != start:
                sources[start, a] = False
                sources[s, a] = True
                still = False
                for b in range(n_axes):
                    still = still or sources[start, b]
                occupied[start] = still
                occupied[s] = True


@njit(cache=True, nogil=True)
def module_step(indptr, indices, component, outside, g_in, src_in, stop_in, bias, has_bias,
                hops, source_hops, far, p, q, border, equator_weight, g_max,
                reversible):  # pragma: no cover - compiled
    """``plugins.gradients.counter_step`` in one call, bit for bit.

    Args:
        indptr, indices, component: the region's CSR links and piece labels.
        outside: (n,) links leaving the region per cell.
        g_in: (n, A) counters (−1 where unreached). src_in: (n, A) bool sources.
        stop_in: (n,) bool stops, read where ``g_max`` >= 0.
        bias: (n, A) added to the scores where ``has_bias``.
        hops: counter hops per step (< 0: exact distances). source_hops: hops a
            source may make (0: none).
        far, p, q, border: the seek rules' index tables (``_score_plan``);
            equator_weight: its penalty.
        g_max: the quorum threshold (< 0: none). reversible: the quorum's mode.

    Returns:
        (n, A) int64 counters (−1 where unreached), (n, A) bool sources, (n,)
        bool stops (empty without ``g_max``), and whether all three equal the
        inputs (a fixed point).
    """
    n, n_axes = g_in.shape
    g = np.empty((n, n_axes), dtype=np.int64)
    for c in range(n):
        for a in range(n_axes):
            g[c, a] = g_in[c, a] if g_in[c, a] >= 0 else UNREACHED
    sources = _one_source_per_piece(component, src_in)
    g = _relax(indptr, indices, g, sources, hops)
    if source_hops > 0:
        _hop_sources(indptr, indices, g, sources, source_hops, far, p, q, border,
                     equator_weight, outside, bias, has_bias)
    fixed = True
    if g_max >= 0:
        local = np.zeros(n, dtype=np.bool_)
        for c in range(n):
            for a in range(n_axes):
                if g[c, a] >= g_max and g[c, a] < UNREACHED:
                    local[c] = True
            if not reversible and stop_in[c]:
                local[c] = True
        stop_out = local
        for c in range(n):
            if stop_out[c] != stop_in[c]:
                fixed = False
    else:
        stop_out = np.zeros(0, dtype=np.bool_)
    for c in range(n):
        for a in range(n_axes):
            if g[c, a] >= UNREACHED:
                g[c, a] = -1
            if g[c, a] != g_in[c, a] or sources[c, a] != src_in[c, a]:
                fixed = False
    return g, sources, stop_out, fixed


@njit(cache=True, nogil=True)
def clear_outside(module, m, g_cols, src_cols):  # pragma: no cover - compiled
    """Set the counters (−1) and source flags (False) of the cells not of module ``m``
    in its (N,) columns ``g_cols`` and ``src_cols`` (tuples, one per axis); returns
    whether any cell is of module ``m``."""
    inside = False
    for c in range(module.shape[0]):
        if module[c] == m:
            inside = True
            continue
        for a in range(len(g_cols)):
            g_cols[a][c] = -1
            src_cols[a][c] = False
    return inside


@njit(cache=True, nogil=True)
def step_columns(cells, indptr, indices, component, outside, g_cols, src_cols, stopped,
                 bias, has_bias, hops, source_hops, far, p, q, border, equator_weight, g_max,
                 reversible, fixed_g, fixed_src, fixed_stop, fixed_known
                 ):  # pragma: no cover - compiled
    """:func:`module_step` on the region ``cells`` (n,) of the (N,) columns: reads the
    counters and source flags (tuples of columns, one per axis) and the stops
    (``stopped``, read where ``g_max`` >= 0), writes the results back; returns
    whether they equal what the columns held.

    ``fixed_g`` (n, A), ``fixed_src`` (n, A) and ``fixed_stop`` (n,) hold the inputs of
    the last step of this region and rule that was a fixed point, where ``fixed_known[0]``:
    inputs equal to them are a fixed point again (the step is a pure function of them),
    and are not stepped. A step that is a fixed point stores its inputs there.
    """
    n = cells.shape[0]
    n_axes = len(g_cols)
    g_in = np.empty((n, n_axes), dtype=np.int32)
    src_in = np.empty((n, n_axes), dtype=np.bool_)
    for a in range(n_axes):
        column = g_cols[a]
        flags = src_cols[a]
        for k in range(n):
            g_in[k, a] = column[cells[k]]
            src_in[k, a] = flags[cells[k]]
    stop_in = np.zeros(n if g_max >= 0 else 0, dtype=np.bool_)
    if g_max >= 0:
        for k in range(n):
            stop_in[k] = stopped[cells[k]]
    if fixed_known[0]:
        same = True
        for k in range(n):
            for a in range(n_axes):
                if g_in[k, a] != fixed_g[k, a] or src_in[k, a] != fixed_src[k, a]:
                    same = False
                    break
            if not same or (g_max >= 0 and stop_in[k] != fixed_stop[k]):
                same = False
                break
        if same:
            return True
    g, sources, stop_out, fixed = module_step(
        indptr, indices, component, outside, g_in, src_in, stop_in, bias, has_bias, hops,
        source_hops, far, p, q, border, equator_weight, g_max, reversible)
    if not fixed:
        for a in range(n_axes):
            column = g_cols[a]
            flags = src_cols[a]
            for k in range(n):
                column[cells[k]] = g[k, a]
                flags[cells[k]] = sources[k, a]
        if g_max >= 0:
            for k in range(n):
                stopped[cells[k]] = stop_out[k]
        fixed_known[0] = False
    elif fixed_g.shape[0] == n:
        fixed_g[:, :] = g_in
        fixed_src[:, :] = src_in
        if g_max >= 0:
            fixed_stop[:] = stop_in
        fixed_known[0] = True
    return fixed


@njit(cache=True, nogil=True)
def contacts(x, links, limit2):  # pragma: no cover - compiled
    """(E,) bool: |x[j] − x[i]|² <= ``limit2`` per link ((E,) or (1,): one for all),
    the squares added in column order (see ``squares3``)."""
    n_links = links.shape[0]
    dim = x.shape[1]
    step = 1 if limit2.shape[0] > 1 else 0
    out = np.empty(n_links, dtype=np.bool_)
    for e in prange(n_links):  # one link per iteration: the same on several threads
        i = links[e, 0]
        j = links[e, 1]
        if dim == 3:
            s = squares3(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2])
        else:
            s = 0.0
            for a in range(dim):
                d = x[j, a] - x[i, a]
                s += d * d
        out[e] = s <= limit2[e * step]
    return out
