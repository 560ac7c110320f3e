"""numba-compiled per-link loops (imported by :mod:`morphogen.kernels` only, on demand).

Each loop does the operations of the numpy expression it replaces in the
same order: a vector's squares added in column order and sums over links
in link order (the orders :mod:`morphogen.ordered` fixes for the numpy
path), each cell's forces summed in link order like the sparse product, so
results are the numpy path's bit for bit (see ``tests/test_neighbors.py``).
No ``fastmath``: runs stay bit-reproducible.
``cache=True`` keeps the machine code in ``__pycache__`` after the first
compilation (a few seconds, once per installation and numba version).

Per-link parameters arrive as 1-D float64 arrays of length 1 (one value for
every link) or E (one per link).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True)
def squares3(u, v, w):  # pragma: no cover - compiled
    """(u² + v²) + w², as :func:`morphogen.ordered.squared_norms` adds them."""
    return (u * u + v * v) + w * w


@njit(cache=True, nogil=True)
def link_vectors(x, links):  # pragma: no cover - compiled
    """(E, dim) x[j] − x[i] and (E,) their lengths, the squares added in column order."""
    n_links = links.shape[0]
    dim = x.shape[1]
    vec = np.empty((n_links, dim))
    r = np.empty(n_links)
    for e in prange(n_links):  # one link per iteration: the same on several threads
        i = links[e, 0]
        j = links[e, 1]
        if dim == 3:  # unrolled: the same operations, fewer loop branches
            u = x[j, 0] - x[i, 0]
            v = x[j, 1] - x[i, 1]
            w = x[j, 2] - x[i, 2]
            vec[e, 0] = u
            vec[e, 1] = v
            vec[e, 2] = w
            s = squares3(u, v, w)
            r[e] = np.sqrt(s)
            continue
        s = 0.0
        for a in range(dim):
            vec[e, a] = x[j, a] - x[i, a]
            s += vec[e, a] * vec[e, a]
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
            if dim == 3:  # unrolled: the same operations, fewer loop branches
                w0 = vec[e, 0] * t
                w1 = vec[e, 1] * t
                w2 = vec[e, 2] * t
                f[i, 0] += w0
                f[i, 1] += w1
                f[i, 2] += w2
                f[j, 0] -= w0
                f[j, 1] -= w1
                f[j, 2] -= w2
            else:
                for a in range(dim):
                    w = vec[e, a] * t
                    f[i, a] += w
                    f[j, a] -= w
    return f



@njit(cache=True, nogil=True)
def tie_scan(points, tets, neighbours, tolerance, rounding, tied):  # pragma: no cover
    """The faces whose neighbour's opposite vertex nearly lies on a tetrahedron's sphere.

    ``points`` scaled into the unit ball; the lifted distance test. Marks the
    vertices of both tetrahedra of each tie (lifted distance ≤ ``tolerance``) in
    ``tied`` (N,) and returns 0, or returns 1 (uncertain) at a flat tetrahedron or a
    tie within ``rounding``. The loop of :func:`morphogen.delaunay._tie_scan`: the
    same operations in the same order, so the same lifted distances and answer.
    """
    for t in range(tets.shape[0]):
        ax, ay, az = points[tets[t, 0], 0], points[tets[t, 0], 1], points[tets[t, 0], 2]
        bx, by, bz = (points[tets[t, 1], 0] - ax, points[tets[t, 1], 1] - ay,
                      points[tets[t, 1], 2] - az)
        cx, cy, cz = (points[tets[t, 2], 0] - ax, points[tets[t, 2], 1] - ay,
                      points[tets[t, 2], 2] - az)
        dx, dy, dz = (points[tets[t, 3], 0] - ax, points[tets[t, 3], 1] - ay,
                      points[tets[t, 3], 2] - az)
        cdx, cdy, cdz = cy * dz - cz * dy, cz * dx - cx * dz, cx * dy - cy * dx
        dbx, dby, dbz = dy * bz - dz * by, dz * bx - dx * bz, dx * by - dy * bx
        bcx, bcy, bcz = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx
        volume6 = bx * cdx + by * cdy + bz * cdz
        if volume6 == 0.0:
            return 1
        b2 = bx * bx + by * by + bz * bz
        c2 = cx * cx + cy * cy + cz * cz
        d2 = dx * dx + dy * dy + dz * dz
        ox = (b2 * cdx + c2 * dbx + d2 * bcx) / (2.0 * volume6)
        oy = (b2 * cdy + c2 * dby + d2 * bcy) / (2.0 * volume6)
        oz = (b2 * cdz + c2 * dbz + d2 * bcz) / (2.0 * volume6)
        radius2 = ox * ox + oy * oy + oz * oz
        total = tets[t, 0] + tets[t, 1] + tets[t, 2] + tets[t, 3]
        for f in range(4):
            u = neighbours[t, f]
            if u <= t:
                continue
            opposite = (tets[u, 0] + tets[u, 1] + tets[u, 2] + tets[u, 3]) - total + tets[t, f]
            gx = points[opposite, 0] - (ax + ox)
            gy = points[opposite, 1] - (ay + oy)
            gz = points[opposite, 2] - (az + oz)
            cx_, cy_, cz_ = ax + ox, ay + oy, az + oz
            lift = np.sqrt(1.0 + 4.0 * (cx_ * cx_ + cy_ * cy_ + cz_ * cz_))
            near = abs(gx * gx + gy * gy + gz * gz - radius2)
            if near <= rounding * lift:
                return 1
            if near <= tolerance * lift:
                for k in range(4):
                    tied[tets[t, k]] = True
                    tied[tets[u, k]] = True
    return 0


@njit(cache=True, nogil=True)
def core_projection(x, links, rc, max_sweeps, sweeps, per_pass):  # pragma: no cover
    """The passes of :func:`plugins.adhesion.project_solid_core`, bit for bit, moving
    ``x`` (N, dim) in place from ``sweeps`` sweeps done until none is violated or
    ``max_sweeps`` are spent.

    A pass measures every link, takes the links within twice the worst
    shortfall of violation as candidates and sweeps them (Jacobi: each
    violated link moves both ends apart by half its shortfall, to
    target = r_c·(1 + 1e−9); each cell's pushes summed in link order from 0,
    then added to it at once) up to ``per_pass`` times or until none is
    violated. Returns (0, sweeps done, −, 0) when done, or (1, sweeps done,
    the pass's candidates, sweeps left in it) when a sweep met coincident
    ends: the caller draws their directions and finishes the pass.
    """
    n_links = links.shape[0]
    dim = x.shape[1]
    n_cells = x.shape[0]
    plus = np.zeros((n_cells, dim))
    minus = np.zeros((n_cells, dim))
    stamp = np.full(n_cells, -1, dtype=np.int64)
    tick = 0
    while sweeps < max_sweeps:
        margin = -1.0
        length = link_vectors(x, links)[1]
        for e in range(n_links):
            if length[e] < rc[e] and rc[e] - length[e] > margin:
                margin = rc[e] - length[e]
        if margin < 0.0:
            break
        cand = np.nonzero(length < rc + 2.0 * margin)[0]
        ends = links[cand]
        core = rc[cand]
        n_cand = len(cand)
        budget = min(per_pass, max_sweeps - sweeps)
        used = budget
        for done in range(1, budget + 1):
            # each candidate measured (link_vectors' operations) and, if violated,
            # pushed at once: the pushes of the two-loop sweep in its order; a
            # sweep that meets coincident ends returns before x is touched
            violated = 0
            for c in range(n_cand):
                i = ends[c, 0]
                j = ends[c, 1]
                if dim == 3:
                    u = x[j, 0] - x[i, 0]
                    v = x[j, 1] - x[i, 1]
                    w = x[j, 2] - x[i, 2]
                    length = np.sqrt(squares3(u, v, w))
                    if length < core[c]:
                        violated += 1
                        if length == 0.0:
                            return 1, sweeps + done - 1, cand, budget - done + 1
                        scale = 0.5 * (core[c] * (1 + 1e-9) - length) / length
                        push = scale * u
                        plus[j, 0] += push
                        minus[i, 0] += push
                        push = scale * v
                        plus[j, 1] += push
                        minus[i, 1] += push
                        push = scale * w
                        plus[j, 2] += push
                        minus[i, 2] += push
                    continue
                s = 0.0
                for a in range(dim):
                    d = x[j, a] - x[i, a]
                    s += d * d
                length = np.sqrt(s)
                if length < core[c]:
                    violated += 1
                    if length == 0.0:
                        return 1, sweeps + done - 1, cand, budget - done + 1
                    scale = 0.5 * (core[c] * (1 + 1e-9) - length) / length
                    for a in range(dim):
                        push = scale * (x[j, a] - x[i, a])
                        plus[j, a] += push
                        minus[i, a] += push
            if violated == 0:
                used = done
                break
            tick += 1
            for c in range(n_cand):
                for end in range(2):
                    cell = ends[c, end]
                    if stamp[cell] != tick:
                        stamp[cell] = tick
                        for a in range(dim):
                            x[cell, a] += plus[cell, a] - minus[cell, a]
                            plus[cell, a] = 0.0
                            minus[cell, a] = 0.0
        sweeps += used
    return 0, sweeps, np.empty(0, dtype=np.int64), 0


@njit(cache=True, nogil=True)
def spring_energy(r, half_k, r_e, r_0, floor):  # pragma: no cover - compiled
    """Σ half_k ((min(r, r_0) − r_e)² − floor) over the links, summed in link order."""
    n_links = r.shape[0]
    sk = 1 if half_k.shape[0] > 1 else 0
    se = 1 if r_e.shape[0] > 1 else 0
    s0 = 1 if r_0.shape[0] > 1 else 0
    sf = 1 if floor.shape[0] > 1 else 0
    total = 0.0
    for e in range(n_links):
        d = min(r[e], r_0[e * s0]) - r_e[e * se]
        total += half_k[e * sk] * (d * d - floor[e * sf])
    return total


#: Blocks of cells of :func:`relative_max_move`'s maximum (a fixed number: the result
#: does not depend on the threads).
MAX_BLOCKS = 64


@njit(cache=True, nogil=True)
def relative_max_move(x, reference):  # pragma: no cover - compiled
    """max_i |d_i − mean(d)|², d = x − reference, as the numpy path computes it: each
    column of d summed in cell order, the squares in column order; NaN if any square
    is NaN (as ``np.max``: the first in cell order). The maximum is taken within
    :data:`MAX_BLOCKS` blocks of cells, then over them (order-free), so that the blocks
    may run on several threads."""
    n, dim = x.shape
    mean = np.zeros(dim)
    for i in range(n):  # d = x − reference is formed again below: the same values
        for a in range(dim):
            mean[a] += x[i, a] - reference[i, a]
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
                s = squares3((x[i, 0] - reference[i, 0]) - mean[0],
                             (x[i, 1] - reference[i, 1]) - mean[1],
                             (x[i, 2] - reference[i, 2]) - mean[2])
            else:
                s = 0.0
                for a in range(dim):
                    u = (x[i, a] - reference[i, a]) - mean[a]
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


@njit(cache=True, nogil=True)
def euler_update(x, h, mobility, force):  # pragma: no cover - compiled
    """x + (h · mobility[:, None]) · force, as numpy evaluates the expression."""
    n, dim = x.shape
    out = np.empty((n, dim))
    for i in prange(n):  # one cell per iteration: the same on several threads
        hm = h * mobility[i]
        for a in range(dim):
            out[i, a] = x[i, a] + hm * force[i, a]
    return out


@njit(cache=True, nogil=True)
def tet_edges(tets, n):  # pragma: no cover - compiled
    """(E, 2) int64 edges i < j of the (T, 4) tetrahedra of ``n`` points, each once,
    sorted by (i, j): an (n, n) table of the pairs seen, read row by row."""
    seen = np.zeros((n, n), dtype=np.bool_)
    m = 0
    for r in range(tets.shape[0]):
        for a in range(3):
            for b in range(a + 1, 4):
                i = tets[r, a]
                j = tets[r, b]
                if i > j:
                    i, j = j, i
                if not seen[i, j]:
                    seen[i, j] = True
                    m += 1
    out = np.empty((m, 2), dtype=np.int64)
    k = 0
    for i in range(n):
        for j in range(i + 1, n):
            if seen[i, j]:
                out[k, 0] = i
                out[k, 1] = j
                k += 1
    return out


@njit(cache=True, nogil=True)
def all_finite(values):  # pragma: no cover - compiled
    """Whether every entry of the 1-D float array ``values`` is finite."""
    for k in range(values.shape[0]):
        v = values[k]
        if v - v != 0.0:   # NaN or ±inf: v − v is NaN
            return False
    return True


@njit(cache=True, nogil=True)
def same_words(a, b):  # pragma: no cover - compiled
    """Whether the 1-D uint64 arrays ``a`` and ``b`` (of one length) hold the same
    words, stopping at the first that differs."""
    for k in range(a.shape[0]):
        if a[k] != b[k]:
            return False
    return True


@njit(cache=True, nogil=True)
def fresh_cells(module, index, polarity):  # pragma: no cover - compiled
    """(N,) bool: the cells of module ``index`` whose (N, dim) polarity row is all zero
    (``(module == index) & ~any_nonzero(polarity)``), and how many there are."""
    n = module.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    count = 0
    for i in range(n):
        if module[i] != index:
            continue
        zero = True
        for a in range(polarity.shape[1]):
            if polarity[i, a] != 0.0:
                zero = False
                break
        if zero:
            out[i] = True
            count += 1
    return out, count
