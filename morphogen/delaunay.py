"""Delaunay edges of a point set, from Qhull (the reference) or TetGen (faster, 3D).

Two backends give the edge set of the Delaunay triangulation:

- ``qhull`` (scipy.spatial.Delaunay; BSD-style licence): 2D and 3D, always
  present, the reference.
- ``tetgen`` (TetGen through ``tetgenpy``; AGPL-3, so an optional extra,
  ``pip install morphogen[fast]``): 3D only, 3-5× faster than Qhull from a few
  hundred to 10^5 points (``tools/bench_delaunay.py``).

``auto`` (the default) takes TetGen for 3D inputs when it is installed and
Qhull otherwise. The environment variable ``MORPHOGEN_DELAUNAY=qhull`` forces
the reference everywhere.

The Delaunay graph of points in general position is unique, so both backends
give the same edges, and embryos grown with either are bit for bit the same.
Where it is not unique (points on a common sphere, a lattice, a flat layer,
coincident points) each library breaks the tie its own way; TetGen's result
is therefore checked and such inputs are handed to Qhull, so that the edges
stay Qhull's in every case:

- coincident points (TetGen drops all but one of them): some point is no
  vertex of any tetrahedron;
- a flat set (TetGen refuses it): the points' covariance has rank < 3;
- four points of a face and the fifth across it nearly on one sphere: for
  every pair of tetrahedra sharing a face, the opposite vertex's distance
  from the first one's circumsphere in the lifted space where the Delaunay
  test is a plane test (Qhull's), with the points scaled into the unit ball,
  is at most :data:`COSPHERICAL` (a compiled loop where the loops run, numpy
  elsewhere: the same operations in the same order). Rounding
  in Qhull's own tests is ~10^-15 there; nearly flat tetrahedra on the
  hull, with huge circumspheres, are not mistaken for ties as a test
  relative to the radius would.
"""

from __future__ import annotations

import os
from typing import Literal

import numpy as np

from morphogen import kernels

Backend = Literal["auto", "qhull", "tetgen"]
BACKENDS: tuple[str, ...] = ("auto", "qhull", "tetgen")

#: Lifted distance from a common sphere (unit-ball coordinates) below which TetGen's
#: tie-break is not used.
COSPHERICAL = 1e-12

_tetgen: object | None = None  # None: not tried; False: not installed; else the module


def _load_tetgen():
    global _tetgen
    if _tetgen is None:
        try:
            import tetgenpy
        except ImportError:
            _tetgen = False
        else:
            _tetgen = tetgenpy
    return _tetgen or None


def tetgen_available() -> bool:
    """Whether the TetGen backend can be used (``tetgenpy`` importable)."""
    return _load_tetgen() is not None


def forced_by_env() -> str | None:
    """``qhull`` or ``tetgen`` when ``MORPHOGEN_DELAUNAY`` names one, else None.

    Raises:
        ValueError: the variable names something else.
    """
    value = os.environ.get("MORPHOGEN_DELAUNAY", "").strip().lower()
    if value in ("", "auto"):
        return None
    if value not in ("qhull", "tetgen"):
        raise ValueError(f"MORPHOGEN_DELAUNAY={value!r}: expected auto, qhull or tetgen")
    return value


def resolve(backend: str, dim: int) -> str:
    """The backend that ``backend`` stands for with ``dim``-dimensional points.

    Raises:
        ValueError: an unknown name, ``tetgen`` for 2D, or ``tetgen`` asked for
            but not installed.
    """
    if backend not in BACKENDS:
        raise ValueError(f"Delaunay backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    forced = forced_by_env()
    if forced is not None:
        backend = forced
    if backend == "auto":
        return "tetgen" if dim == 3 and tetgen_available() else "qhull"
    if backend == "tetgen":
        if dim != 3:
            raise ValueError("the tetgen Delaunay backend is 3D only; use qhull for 2D")
        if not tetgen_available():
            raise ValueError("the tetgen Delaunay backend needs tetgenpy: "
                             "pip install 'morphogen[fast]'")
    return backend


def delaunay_edges(points: np.ndarray, backend: str = "auto") -> np.ndarray:
    """All edges of the Delaunay triangulation of ``points``.

    Args:
        points: (N, dim) positions, dim 2 or 3.
        backend: ``auto``, ``qhull`` or ``tetgen`` (see the module).

    Returns:
        (E, 2) int64 array of index pairs with ``i < j``, sorted by (i, j).
        With N ≤ dim + 1, or points in a degenerate (flat) configuration that
        Qhull cannot triangulate even jiggled, every pair is an edge. Points
        Qhull drops as coincident are linked to their nearest vertex.
    """
    points = np.asarray(points, dtype=np.float64)
    n, dim = points.shape
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    if n <= dim + 1:
        return _all_pairs(n)
    if resolve(backend, dim) == "tetgen":
        edges = tetgen_edges(points)
        if edges is not None:
            return edges
    return qhull_edges(points)


def qhull_edges(points: np.ndarray) -> np.ndarray:
    """Delaunay edges from Qhull (the reference); see :func:`delaunay_edges`."""
    from scipy.spatial import Delaunay, QhullError  # 0.2 s to import: not in every process

    n = len(points)
    tri = None
    for options in ("Qbb Qc Qz Q12", "QJ Qbb Q12"):
        try:
            tri = Delaunay(points, qhull_options=options)
            break
        except QhullError:
            continue
    if tri is None:
        return _all_pairs(n)
    # vertex_neighbor_vertices is a CSR adjacency: rows grouped and each row's
    # neighbours unique (unsorted), so keeping i < j and sorting the keys
    # i·n + j gives every edge once, in order, without np.unique.
    indptr, indices = tri.vertex_neighbor_vertices
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    cols = indices.astype(np.int64)
    upper = rows < cols
    key = rows[upper] * np.int64(n) + cols[upper]
    if len(tri.coplanar):
        extra = np.sort(tri.coplanar[:, [0, 2]].astype(np.int64), axis=1)
        extra = extra[extra[:, 0] < extra[:, 1]]
        key = np.sort(np.concatenate([key, extra[:, 0] * np.int64(n) + extra[:, 1]]))
        return _from_keys(key[np.concatenate([[True], key[1:] != key[:-1]])], n)
    return _from_keys(np.sort(key), n)


def tetgen_edges(points: np.ndarray) -> np.ndarray | None:
    """Delaunay edges of 3D points from TetGen, or None where the tie-break matters.

    Returns None (use Qhull) for coincident, flat or nearly cospherical
    inputs, where the Delaunay graph is not unique (see the module).

    Args:
        points: (N, 3) float64 positions, N ≥ 5.
    """
    tetgenpy = _load_tetgen()
    if tetgenpy is None:
        raise ValueError("the tetgen Delaunay backend needs tetgenpy: "
                         "pip install 'morphogen[fast]'")
    n = len(points)
    centred = points - points.mean(axis=0)
    spread = np.linalg.eigvalsh(centred.T @ centred)
    if spread[0] <= 1e-12 * spread[-1]:
        return None  # flat: TetGen refuses it
    io = tetgenpy.TetgenIO()
    io.setup_points(points)
    # the edges read from the tetrahedra by a compiled loop where it is cheaper than
    # TetGen's edge output: the same edges
    compiled = kernels.enabled(n)
    read_edges = compiled and n <= kernels.TET_EDGES_MAX_POINTS
    try:
        # Q quiet, z indices from 0, e edges, n tetrahedron neighbours, N no node output
        out = tetgenpy.tetrahedralize("QznN" if read_edges else "QzenN", io)
    except RuntimeError:
        return None
    tets = np.asarray(out.tetrahedra(), dtype=np.int64)
    if len(tets) == 0 or np.bincount(tets.reshape(-1), minlength=n).min() == 0:
        return None  # coincident points: some point is no vertex
    neighbours = np.asarray(out.neighbors(), dtype=np.int64)
    unit = centred / np.sqrt(np.max(np.einsum("ij,ij->i", centred, centred)))
    if compiled:  # the same operations in the same order: the same answer
        cospherical = kernels.nearly_cospherical(unit, tets, neighbours, COSPHERICAL)
    else:
        cospherical = _nearly_cospherical(unit, tets, neighbours)
    if cospherical:
        return None
    if read_edges:
        return kernels.tet_edges(tets, n)
    edges = np.asarray(out.edges(), dtype=np.int64).reshape(-1, 2)
    lo = np.minimum(edges[:, 0], edges[:, 1])
    hi = np.maximum(edges[:, 0], edges[:, 1])
    return _from_keys(np.sort(lo * np.int64(n) + hi), n)


def _nearly_cospherical(points: np.ndarray, tets: np.ndarray, neighbours: np.ndarray,
                        tolerance: float = COSPHERICAL) -> bool:
    """Whether some tetrahedron's neighbour across a face nearly lies on its circumsphere.

    The lifted distance of a point from the sphere of centre c and radius R is
    | |x − c|² − R² | / √(1 + 4|c|²); ties are distances ≤ :data:`COSPHERICAL`.

    Args:
        points: (N, 3) positions scaled into the unit ball about their mean.
        tets: (T, 4) vertex indices.
        neighbours: (T, 4) index of the tetrahedron opposite each vertex, −1 on the hull.
    """
    xyz = np.ascontiguousarray(points.T)                    # (3, N): one row per axis
    a = xyz[:, tets[:, 0]]
    b, c, d = (xyz[:, tets[:, k]] - a for k in (1, 2, 3))  # (3, T) each
    cd = _cross(c, d)
    volume6 = b[0] * cd[0] + b[1] * cd[1] + b[2] * cd[2]
    if not np.all(volume6):
        return True  # a flat tetrahedron: leave the decision to Qhull
    # circumcentre − a = (|b|² c×d + |c|² d×b + |d|² b×c) / (2 b·(c×d))
    offset = ((b * b).sum(axis=0) * cd + (c * c).sum(axis=0) * _cross(d, b)
              + (d * d).sum(axis=0) * _cross(b, c)) / (2.0 * volume6)
    centre = a + offset
    radius2 = (offset * offset).sum(axis=0)
    # each shared face once: the neighbour of higher index (−1, the hull, never is)
    tet, face = np.nonzero(neighbours > np.arange(len(tets))[:, None])
    total = tets.sum(axis=1)
    opposite = total[neighbours[tet, face]] - total[tet] + tets[tet, face]
    gap = xyz[:, opposite] - centre[:, tet]
    excess = (gap * gap).sum(axis=0) - radius2[tet]
    lift = np.sqrt(1.0 + 4.0 * (centre * centre).sum(axis=0))[tet]
    return bool(np.any(np.abs(excess) <= tolerance * lift))


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, T) cross products of (3, T) vectors."""
    return np.stack([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])


def _all_pairs(n: int) -> np.ndarray:
    i, j = np.triu_indices(n, k=1)
    return np.stack([i, j], axis=1).astype(np.int64)


def _from_keys(key: np.ndarray, n: int) -> np.ndarray:
    """(E, 2) pairs from sorted keys i·n + j."""
    pairs = np.empty((len(key), 2), dtype=np.int64)
    np.floor_divide(key, n, out=pairs[:, 0])
    np.subtract(key, pairs[:, 0] * np.int64(n), out=pairs[:, 1])
    return pairs
