"""numba-compiled per-link loops (imported by :mod:`morphogen.kernels` only, on demand).

Each loop does the operations of the numpy expression it replaces in the
same order: squares added as numpy's einsum adds them on this machine
(probed by :func:`morphogen.kernels.einsum_middle_last`), each cell's forces
summed in link order like the sparse product, so results are the numpy
path's bit for bit (see ``tests/test_neighbors.py``).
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
def squares3(u, v, w, middle_last):  # pragma: no cover - compiled
    """u² + v² + w² in the order numpy's einsum adds a 3-vector's squares
    (``middle_last``: (u² + w²) + v²; else in order)."""
    return (u * u + w * w) + v * v if middle_last else (u * u + v * v) + w * w


@njit(cache=True, nogil=True)
def link_vectors(x, links, middle_last):  # pragma: no cover - compiled
    """(E, dim) x[j] − x[i] and (E,) their lengths, the squares added as numpy's
    einsum adds them (``middle_last``: (x² + z²) + y² in 3D; else in order)."""
    n_links = links.shape[0]
    dim = x.shape[1]
    vec = np.empty((n_links, dim))
    r = np.empty(n_links)
    for e in range(n_links):
        i = links[e, 0]
        j = links[e, 1]
        if dim == 3:  # unrolled: the same operations, fewer loop branches
            u = x[j, 0] - x[i, 0]
            v = x[j, 1] - x[i, 1]
            w = x[j, 2] - x[i, 2]
            vec[e, 0] = u
            vec[e, 1] = v
            vec[e, 2] = w
            s = squares3(u, v, w, middle_last)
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
def nearly_cospherical(points, tets, neighbours, tolerance):  # pragma: no cover - compiled
    """Whether some face-neighbour's opposite vertex nearly lies on a tetrahedron's sphere.

    ``points`` scaled into the unit ball; the lifted distance test.
    The loop of :func:`morphogen.delaunay._nearly_cospherical`: the same test,
    not the same rounding (a tolerance test, so the answer agrees).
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
            return True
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
            if abs(gx * gx + gy * gy + gz * gz - radius2) <= tolerance * lift:
                return True
    return False


@njit(cache=True, nogil=True)
def core_projection(x, links, rc, max_sweeps, sweeps, per_pass, middle_last):  # pragma: no cover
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
        length = link_vectors(x, links, middle_last)[1]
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
            violated = 0
            vec, length = link_vectors(x, ends, middle_last)
            for c in range(n_cand):
                if length[c] < core[c]:
                    violated += 1
                    if length[c] == 0.0:
                        return 1, sweeps + done - 1, cand, budget - done + 1
            if violated == 0:
                used = done
                break
            for c in range(n_cand):
                if length[c] < core[c]:
                    scale = 0.5 * (core[c] * (1 + 1e-9) - length[c]) / length[c]
                    for a in range(dim):
                        push = scale * vec[c, a]
                        plus[ends[c, 1], a] += push
                        minus[ends[c, 0], a] += push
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
def _block_sum(a, lo, n):  # pragma: no cover - compiled
    """Σ a[lo:lo + n], n ≤ 128, as numpy's pairwise sum adds a block: from 0 below 8
    values, else eight running sums, combined pairwise, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def _pairwise_sum(a, lo, n):  # pragma: no cover - compiled
    """Σ a[lo:lo + n] as ``np.sum`` adds a float64 array: blocks of at most 128
    (:func:`_block_sum`), larger spans split in halves at a multiple of 8 and the
    halves' sums added. numpy's recursion, run on an explicit stack (numba cannot
    cache a recursive function)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    start = np.empty(64, dtype=np.int64)
    size = np.empty(64, dtype=np.int64)
    half = np.empty(64, dtype=np.int64)
    stage = np.zeros(64, dtype=np.int64)   # 0 new, 1 left half running, 2 right half
    left = np.empty(64)
    top = 0
    start[0], size[0] = lo, n
    while True:
        m = size[top]
        if m > 128:
            h = m // 2
            h -= h % 8
            half[top], stage[top] = h, 1
            top += 1
            start[top], size[top], stage[top] = start[top - 1], h, 0
            continue
        value = _block_sum(a, start[top], m)
        top -= 1
        while top >= 0 and stage[top] == 2:
            value = left[top] + value
            top -= 1
        if top < 0:
            return value
        left[top], stage[top] = value, 2
        top += 1
        start[top] = start[top - 1] + half[top - 1]
        size[top] = size[top - 1] - half[top - 1]
        stage[top] = 0


@njit(cache=True, nogil=True)
def spring_energy(r, half_k, r_e, r_0, floor):  # pragma: no cover - compiled
    """Σ half_k ((min(r, r_0) − r_e)² − floor) over the links, summed as ``np.sum``."""
    n_links = r.shape[0]
    sk = 1 if half_k.shape[0] > 1 else 0
    se = 1 if r_e.shape[0] > 1 else 0
    s0 = 1 if r_0.shape[0] > 1 else 0
    sf = 1 if floor.shape[0] > 1 else 0
    v = np.empty(n_links)
    for e in range(n_links):
        d = min(r[e], r_0[e * s0]) - r_e[e * se]
        v[e] = half_k[e * sk] * (d * d - floor[e * sf])
    return _pairwise_sum(v, 0, n_links)


@njit(cache=True, nogil=True)
def relative_max_move(x, reference, middle_last):  # pragma: no cover - compiled
    """max_i |d_i − mean(d)|², d = x − reference, as numpy computes it: the column sums
    of d pairwise (``np.sum`` of each column), the squares in einsum's order; NaN if
    any square is NaN (as ``np.max``)."""
    n, dim = x.shape
    d = np.empty((n, dim))
    for i in range(n):
        for a in range(dim):
            d[i, a] = x[i, a] - reference[i, a]
    mean = np.empty(dim)
    for a in range(dim):
        mean[a] = _pairwise_sum(d[:, a], 0, n) / n
    best = 0.0
    for i in range(n):
        if dim == 3:
            u = d[i, 0] - mean[0]
            v = d[i, 1] - mean[1]
            w = d[i, 2] - mean[2]
            s = squares3(u, v, w, middle_last)
        else:
            s = 0.0
            for a in range(dim):
                u = d[i, a] - mean[a]
                s += u * u
        if s != s:
            return s
        if s > best:
            best = s
    return best


@njit(cache=True, nogil=True)
def euler_update(x, h, mobility, force):  # pragma: no cover - compiled
    """x + (h · mobility[:, None]) · force, as numpy evaluates the expression."""
    n, dim = x.shape
    out = np.empty((n, dim))
    for i in range(n):
        hm = h * mobility[i]
        for a in range(dim):
            out[i, a] = x[i, a] + hm * force[i, a]
    return out
