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
        for a in range(dim):
            vec[e, a] = x[j, a] - x[i, a]
        if dim == 3 and middle_last:
            s = (vec[e, 0] * vec[e, 0] + vec[e, 2] * vec[e, 2]) + vec[e, 1] * vec[e, 1]
        else:
            s = 0.0
            for a in range(dim):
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
def core_sweeps(x, links, cand, target, rc, sweeps, middle_last):  # pragma: no cover
    """Up to ``sweeps`` Jacobi sweeps of the solid-core projection over links ``cand``.

    The loop of :func:`plugins.adhesion._core_sweeps`, bit for bit: lengths as
    numpy's einsum adds the squares (``middle_last``: (x² + z²) + y² in 3D),
    each cell's pushes summed in link order from 0, then added to it at once.
    ``x`` (N, dim) is moved in place. Returns the sweeps run, or −(sweeps run
    + 1) when a sweep found coincident ends (the caller draws their direction).
    """
    dim = x.shape[1]
    n_cand = cand.shape[0]
    vec = np.empty((n_cand, dim))
    length = np.empty(n_cand)
    plus = np.zeros((x.shape[0], dim))
    minus = np.zeros((x.shape[0], dim))
    stamp = np.full(x.shape[0], -1, dtype=np.int64)
    for done in range(1, sweeps + 1):
        violated = 0
        for c in range(n_cand):
            i = links[cand[c], 0]
            j = links[cand[c], 1]
            for a in range(dim):
                vec[c, a] = x[j, a] - x[i, a]
            if dim == 3 and middle_last:
                s = (vec[c, 0] * vec[c, 0] + vec[c, 2] * vec[c, 2]) + vec[c, 1] * vec[c, 1]
            else:
                s = 0.0
                for a in range(dim):
                    s += vec[c, a] * vec[c, a]
            length[c] = np.sqrt(s)
            if length[c] < rc[c]:
                violated += 1
                if length[c] == 0.0:
                    return -done
        if violated == 0:
            return done
        for c in range(n_cand):
            if length[c] < rc[c]:
                i = links[cand[c], 0]
                j = links[cand[c], 1]
                scale = 0.5 * (target[c] - length[c]) / length[c]
                for a in range(dim):
                    push = scale * vec[c, a]
                    plus[j, a] += push
                    minus[i, a] += push
        for c in range(n_cand):
            for end in range(2):
                cell = links[cand[c], end]
                if stamp[cell] != done:
                    stamp[cell] = done
                    for a in range(dim):
                        x[cell, a] += plus[cell, a] - minus[cell, a]
                        plus[cell, a] = 0.0
                        minus[cell, a] = 0.0
    return sweeps
