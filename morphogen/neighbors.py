"""Neighbour links: Delaunay triangulation with a cut-off, and the link graph.

The graph keeps sparse incidence matrices so that per-link quantities are
gathered and scattered with one sparse product each (no Python loops, no
``np.add.at``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import Delaunay, QhullError


def delaunay_edges(points: np.ndarray) -> np.ndarray:
    """All edges of the Delaunay triangulation of ``points``.

    Args:
        points: (N, dim) positions, dim 2 or 3.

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
    tri = None
    for options in ("Qbb Qc Qz Q12", "QJ Qbb Q12"):
        try:
            tri = Delaunay(points, qhull_options=options)
            break
        except QhullError:
            continue
    if tri is None:
        return _all_pairs(n)
    indptr, indices = tri.vertex_neighbor_vertices
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    cols = indices.astype(np.int64)
    parts = [np.stack([rows, cols], axis=1)]
    if len(tri.coplanar):
        extra = tri.coplanar[:, [0, 2]].astype(np.int64)
        parts.append(np.concatenate([extra, extra[:, ::-1]]))
    pairs = np.concatenate(parts)
    pairs = pairs[pairs[:, 0] < pairs[:, 1]]
    return _unique_sorted(pairs, n)


def _all_pairs(n: int) -> np.ndarray:
    i, j = np.triu_indices(n, k=1)
    return np.stack([i, j], axis=1).astype(np.int64)


def _unique_sorted(pairs: np.ndarray, n: int) -> np.ndarray:
    key = np.unique(pairs[:, 0] * np.int64(n) + pairs[:, 1])
    return np.stack([key // n, key % n], axis=1)


@dataclass
class LinkGraph:
    """The current neighbour links and what is needed to use them fast.

    Attributes:
        links: (E, 2) int64 pairs ``i < j``.
        n_cells: N, the number of cells the graph was built for.
        reference: (N, dim) positions at build time (for the skin test).
        built_step: step of the build.
        gather: (E, N) sparse matrix, ``gather @ x`` = x[j] − x[i] per link.
        scatter: (N, E) sparse matrix, its transpose: ``-(scatter @ f)`` adds
            +f to cell i and −f to cell j of each link.
        cache: per-graph memo for plugins (e.g. per-link parameters).
    """

    links: np.ndarray
    n_cells: int
    reference: np.ndarray
    built_step: int = 0
    gather: sp.csr_matrix = field(init=False, repr=False)
    scatter: sp.csr_matrix = field(init=False, repr=False)
    cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        e = len(self.links)
        rows = np.concatenate([np.arange(e), np.arange(e)])
        cols = np.concatenate([self.links[:, 1], self.links[:, 0]])
        vals = np.concatenate([np.ones(e), -np.ones(e)])
        self.gather = sp.csr_matrix((vals, (rows, cols)), shape=(e, self.n_cells))
        self.scatter = self.gather.T.tocsr()

    def incidence(self) -> sp.csr_matrix:
        """(N, E) unsigned incidence: ``incidence() @ w`` sums w over each cell's links."""
        if "incidence" not in self.cache:
            self.cache["incidence"] = abs(self.scatter)
        return self.cache["incidence"]

    @property
    def n_links(self) -> int:
        return len(self.links)

    def vectors(self, positions: np.ndarray) -> np.ndarray:
        """(E, dim) link vectors x[j] − x[i]."""
        return np.asarray(self.gather @ positions)

    def degree(self, mask: np.ndarray | None = None) -> np.ndarray:
        """(N,) number of links per cell, counting only links where ``mask`` (E,) holds."""
        w = np.ones(self.n_links) if mask is None else mask.astype(np.float64)
        return (np.bincount(self.links[:, 0], w, self.n_cells)
                + np.bincount(self.links[:, 1], w, self.n_cells)).astype(np.int64)

    def max_displacement(self, positions: np.ndarray) -> float:
        """Largest distance any cell moved since the build."""
        if len(positions) == 0:
            return 0.0
        d = positions - self.reference
        return float(np.sqrt(np.max(np.einsum("ij,ij->i", d, d))))


def build_graph(positions: np.ndarray, cutoff: np.ndarray | float, module: np.ndarray,
                step: int) -> LinkGraph:
    """Delaunay links of ``positions`` with links longer than the cut-off removed.

    Args:
        positions: (N, dim).
        cutoff: scalar d, or (M, M) table of d per pair of module indices.
        module: (N,) module index of each cell (used with a table).
        step: the current step (stored in the graph).
    """
    edges = delaunay_edges(positions)
    if len(edges):
        vec = positions[edges[:, 1]] - positions[edges[:, 0]]
        length = np.sqrt(np.einsum("ij,ij->i", vec, vec))
        if np.ndim(cutoff) == 0:
            limit = float(cutoff)
        else:
            limit = np.asarray(cutoff)[module[edges[:, 0]], module[edges[:, 1]]]
        edges = edges[length <= limit]
    return LinkGraph(links=edges, n_cells=len(positions), reference=positions.copy(),
                     built_step=step)


def link_gradient(graph: LinkGraph, positions: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Local gradient of a per-cell scalar, by least squares over each cell's links.

    Solves (Σ_j Δx Δxᵀ) ∇c_i = Σ_j Δc Δx over the links of cell i, with
    Δx = x_j − x_i and Δc = c_j − c_i; exact for a linear field. Cells whose
    links do not span the space get the minimum-norm solution.

    Args:
        graph: the link graph.
        positions: (N, dim).
        values: (N,) per-cell values.

    Returns:
        (N, dim) gradient estimates; zero rows for cells without links.
    """
    n, dim = positions.shape
    vec = graph.vectors(positions)
    dc = np.asarray(graph.gather @ np.asarray(values, dtype=np.float64))
    inc = graph.incidence()
    outer = (vec[:, :, None] * vec[:, None, :]).reshape(len(vec), dim * dim)
    moment = np.asarray(inc @ outer).reshape(n, dim, dim)
    rhs = np.asarray(inc @ (vec * dc[:, None]))
    return np.einsum("nij,nj->ni", np.linalg.pinv(moment, hermitian=True), rhs)


def pair_values(graph: LinkGraph, module: np.ndarray, table: np.ndarray,
                name: str) -> float | np.ndarray:
    """A per-pair-of-modules parameter, looked up for every link.

    Args:
        graph: the link graph.
        module: (N,) module index per cell.
        table: (M, M) symmetric value per pair of module indices.
        name: cache key for this parameter.

    Returns:
        A float when there is one module, else (E,) values (memoised per graph
        and module assignment).
    """
    table = np.asarray(table, dtype=np.float64)
    if table.shape == (1, 1):
        return float(table[0, 0])
    key = (name, hash(module.tobytes()), hash(table.tobytes()))
    cached = graph.cache.get(key)
    if cached is None:
        cached = table[module[graph.links[:, 0]], module[graph.links[:, 1]]]
        graph.cache[key] = cached
    return cached


def mean_table(values: np.ndarray) -> np.ndarray:
    """(M, M) table of pairwise means of a (M,) per-module parameter."""
    values = np.asarray(values, dtype=np.float64)
    return 0.5 * (values[:, None] + values[None, :])
