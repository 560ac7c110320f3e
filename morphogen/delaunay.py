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
coincident points) each library breaks the tie its own way, and Qhull's
rounding may also break a near tie wrongly; TetGen's predicates are exact.
Both backends' triangulations are therefore scanned for ties, and what they
give is one edge set, the same from either:

- coincident points (TetGen drops all but one of them, Qhull keeps them as
  coplanar), a flat set (TetGen refuses it), a flat tetrahedron, or an exact
  tie (within :data:`ROUNDING`: a lattice, a symmetric set): Qhull's edges of
  the whole set, as Qhull breaks such ties;
- ties (:data:`COSPHERICAL`): for every pair of tetrahedra sharing a face, the
  opposite vertex's distance from the first one's circumsphere in the lifted
  space where the Delaunay test is a plane test (Qhull's), with the points
  scaled into the unit ball. Both tetrahedra's vertices are *tied*; their
  edges are taken from Qhull on the tied points and their Delaunay neighbours
  (in index order), all other edges from the whole triangulation. A tied
  point's neighbours in that subset are its neighbours in the whole set (its
  Voronoi cell is bounded by them alone), so only the tie-break is local, and
  a tie costs a triangulation of its neighbourhood, not of the whole set.

Qhull's rounding grows with the points' distance from the origin against
their spread: both thresholds are multiplied by ``max(1, (max |x| / R)²)``,
with R the largest distance from the points' mean (:func:`tie_thresholds`).
Measured with one face of random points moved off a tie (``tools/tie_zone.py``),
Qhull broke it against the exact predicates up to a lifted distance of
8·10⁻¹⁴ with the points about the origin, 2.5·10⁻¹¹ at 100 spreads from it
and 1.6·10⁻⁹ at 1000: 19-38 times below the tie threshold there.
The scan is a compiled loop where the loops run, numpy elsewhere: the same
operations in the same order. Nearly flat tetrahedra on the hull, with huge
circumspheres, are not mistaken for ties as a test relative to the radius
would.
"""

from __future__ import annotations

import os
from typing import Literal

import numpy as np

from morphogen import kernels

Backend = Literal["auto", "qhull", "tetgen"]
BACKENDS: tuple[str, ...] = ("auto", "qhull", "tetgen")

#: Lifted distance from a common sphere (unit-ball coordinates, for points about the
#: origin) at or below which a face is a tie, broken by Qhull on its neighbourhood.
COSPHERICAL = 1e-12
#: Ties at or below this lifted distance (the same units) are exact ties (a lattice, a
#: symmetric set): the whole set's edges are Qhull's.
ROUNDING = 1e-14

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
    edges, tri = _qhull(points)
    if tri is None or points.shape[1] != 3 or len(tri.simplices) == 0:
        return edges
    tied = _ties(points, np.asarray(tri.simplices, dtype=np.int64),
                 np.asarray(tri.neighbors, dtype=np.int64))
    if tied is None or not tied.any():
        return edges
    return _tie_broken_locally(points, edges, tied)


def _qhull(points: np.ndarray):
    """(E, 2) Qhull edges of ``points`` and its triangulation: None where it failed,
    was joggled (flat input) or kept coincident points as coplanar."""
    from scipy.spatial import Delaunay, QhullError  # 0.2 s to import: not in every process

    n = len(points)
    if n <= points.shape[1] + 1:
        return _all_pairs(n), None
    tri = None
    for options in ("Qbb Qc Qz Q12", "QJ Qbb Q12"):
        try:
            tri = Delaunay(points, qhull_options=options)
            break
        except QhullError:
            continue
    if tri is None:
        return _all_pairs(n), None
    exact = not options.startswith("QJ")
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
        return _from_keys(key[np.concatenate([[True], key[1:] != key[:-1]])], n), None
    return _from_keys(np.sort(key), n), tri if exact else None


def tetgen_edges(points: np.ndarray) -> np.ndarray | None:
    """Delaunay edges of 3D points from TetGen, or None where the tie-break matters.

    Returns None (use Qhull's edges of the whole set) for coincident or flat
    inputs, a flat tetrahedron or an exact tie; other ties are broken as Qhull
    breaks them on their neighbourhood (see the module).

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
    tied = _ties(points, tets, neighbours)
    if tied is None:
        return None
    if read_edges:
        edges = kernels.tet_edges(tets, n)
    else:
        pairs = np.asarray(out.edges(), dtype=np.int64).reshape(-1, 2)
        lo = np.minimum(pairs[:, 0], pairs[:, 1])
        hi = np.maximum(pairs[:, 0], pairs[:, 1])
        edges = _from_keys(np.sort(lo * np.int64(n) + hi), n)
    if tied.any():
        return _tie_broken_locally(points, edges, tied)
    return edges


def tie_thresholds(points: np.ndarray) -> tuple[float, float]:
    """(tie, rounding) lifted distances for ``points`` (N, 3): :data:`COSPHERICAL` and
    :data:`ROUNDING` times ``max(1, (max |x| / R)²)``, R the largest distance from the
    points' mean (Qhull's rounding grows with the coordinates against the spread)."""
    centred = points - points.mean(axis=0)
    return _thresholds(points, float(np.max(np.einsum("ij,ij->i", centred, centred))))


def _thresholds(points: np.ndarray, radius2: float) -> tuple[float, float]:
    """:func:`tie_thresholds` of ``points`` whose squared radius about their mean is
    ``radius2``."""
    far = float(np.max(np.abs(points)))
    factor = max(1.0, far * far / radius2) if radius2 > 0 else 1.0
    return COSPHERICAL * factor, ROUNDING * factor


def _ties(points: np.ndarray, tets: np.ndarray, neighbours: np.ndarray) -> np.ndarray | None:
    """(N,) bool: the vertices of tied faces of a triangulation, or None where the
    whole set's edges are Qhull's (a flat tetrahedron, or an exact tie); see the
    module."""
    centred = points - points.mean(axis=0)
    radius2 = np.max(np.einsum("ij,ij->i", centred, centred))
    unit = centred / np.sqrt(radius2)
    tolerance, rounding = _thresholds(points, float(radius2))
    if kernels.enabled(len(points)):  # the same operations in the same order
        return kernels.tie_scan(unit, tets, neighbours, tolerance, rounding)
    return _tie_scan(unit, tets, neighbours, tolerance, rounding)


def _tie_scan(points: np.ndarray, tets: np.ndarray, neighbours: np.ndarray,
              tolerance: float, rounding: float) -> np.ndarray | None:
    """The vertices of both tetrahedra of every face whose opposite vertex nearly lies
    on the first one's circumsphere, or None at a flat tetrahedron or a tie within
    ``rounding``.

    The lifted distance of a point from the sphere of centre c and radius R is
    | |x − c|² − R² | / √(1 + 4|c|²); ties are distances ≤ ``tolerance``.

    Args:
        points: (N, 3) positions scaled into the unit ball about their mean.
        tets: (T, 4) vertex indices.
        neighbours: (T, 4) index of the tetrahedron opposite each vertex, −1 on the hull.

    Returns:
        (N,) bool, or None.
    """
    xyz = np.ascontiguousarray(points.T)                    # (3, N): one row per axis
    found = circumspheres(xyz, tets)
    if found is None:
        return None  # a flat tetrahedron: leave the decision to Qhull
    _, centre, radius2 = found
    tet, _, other, opposite = shared_faces(tets, neighbours)
    gap = xyz[:, opposite] - centre[:, tet]
    near = np.abs((gap * gap).sum(axis=0) - radius2[tet])
    lift = np.sqrt(1.0 + 4.0 * (centre * centre).sum(axis=0))[tet]
    if np.any(near <= rounding * lift):
        return None
    tie = near <= tolerance * lift
    tied = np.zeros(len(points), dtype=np.bool_)
    tied[tets[tet[tie]].reshape(-1)] = True
    tied[tets[other[tie]].reshape(-1)] = True
    return tied


def circumspheres(xyz: np.ndarray, tets: np.ndarray, flat_too: bool = False
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(T,) 6 × signed volume, (3, T) circumcentre and (T,) squared circumradius of each
    of the (T, 4) ``tets`` over the (3, N) points ``xyz`` (one row per axis); None when
    one is flat, unless ``flat_too`` (then a flat one's sphere is not a number)."""
    a = xyz[:, tets[:, 0]]
    b, c, d = (xyz[:, tets[:, k]] - a for k in (1, 2, 3))  # (3, T) each
    cd = _cross(c, d)
    volume6 = b[0] * cd[0] + b[1] * cd[1] + b[2] * cd[2]
    if not np.all(volume6):
        if not flat_too:
            return None
        volume6 = np.where(volume6 == 0, np.nan, volume6)
    # circumcentre − a = (|b|² c×d + |c|² d×b + |d|² b×c) / (2 b·(c×d))
    offset = ((b * b).sum(axis=0) * cd + (c * c).sum(axis=0) * _cross(d, b)
              + (d * d).sum(axis=0) * _cross(b, c)) / (2.0 * volume6)
    return volume6, a + offset, (offset * offset).sum(axis=0)


def shared_faces(tets: np.ndarray, neighbours: np.ndarray, each_once: bool = True
                 ) -> tuple[np.ndarray, ...]:
    """The shared faces of a triangulation: (F,) tetrahedron, face (the index of the
    vertex off it), the neighbour across it and that neighbour's vertex off it. Each
    face once (from the tetrahedron of lower index), or from both sides."""
    across = (neighbours > np.arange(len(tets))[:, None] if each_once  # −1, the hull,
              else neighbours >= 0)                                   # never is
    tet, face = np.nonzero(across)
    total = tets.sum(axis=1)
    other = neighbours[tet, face]
    return tet, face, other, total[other] - total[tet] + tets[tet, face]


def _tie_broken_locally(points: np.ndarray, edges: np.ndarray, tied: np.ndarray) -> np.ndarray:
    """``edges`` (E, 2) of a triangulation of ``points`` (N, 3) with those that touch a
    tied point (``tied``, (N,) bool) taken from Qhull on the tied points and their
    neighbours, in index order: the same edges from either backend's triangulation."""
    n = len(points)
    touching = tied[edges[:, 0]] | tied[edges[:, 1]]
    near = tied.copy()
    near[edges[touching].reshape(-1)] = True
    index = np.flatnonzero(near)
    local = index[_qhull(points[index])[0]]
    local = local[tied[local[:, 0]] | tied[local[:, 1]]]
    kept = edges[~touching]
    key = np.concatenate([kept[:, 0] * np.int64(n) + kept[:, 1],
                          local[:, 0] * np.int64(n) + local[:, 1]])
    return _from_keys(np.sort(key), n)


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
