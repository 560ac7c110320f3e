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
