"""Neighbour links: Delaunay triangulation with a cut-off, and the link graph.

The triangulation itself is :mod:`morphogen.delaunay` (Qhull or TetGen).

The graph keeps sparse incidence matrices so that per-link quantities are
gathered and scattered with one sparse product each (no Python loops, no
``np.add.at``); where :func:`morphogen.kernels.enabled` (from ``kernels.MIN_CELLS``
cells on, or at any size once numba is loaded), link vectors are measured
and forces scattered by compiled loops instead, with the same bits
(:mod:`morphogen.kernels`). Link vectors and lengths
at given positions are memoised (:meth:`LinkGraph.measure`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from morphogen import kernels
from morphogen.bits import same_bits
from morphogen.delaunay import delaunay_edges
from morphogen.ordered import sequential_sum, squared_norms

__all__ = ["LinkGraph", "build_graph", "delaunay_edges", "link_gradient", "mean_table",
           "pair_values", "squared_moves", "within_cutoff"]


@dataclass
class LinkGraph:
    """The current neighbour links and what is needed to use them fast.

    Attributes:
        links: (E, 2) int64 pairs ``i < j``.
        n_cells: N, the number of cells the graph was built for.
        reference: (N, dim) positions at build time (for the skin test).
        built_step: step of the build.
        gather: (E, N) sparse matrix, ``gather @ x`` = x[j] − x[i] per link
            (built on first use).
        scatter: (N, E) sparse matrix, its transpose: ``-(scatter @ f)`` adds
            +f to cell i and −f to cell j of each link (built on first use).
        cache: per-graph memos, one dict per owner (a plugin's name, or
            ``graph`` for the graph's own): use :meth:`memo`.
        compiled: whether per-link loops of this graph run compiled
            (:mod:`morphogen.kernels`; see :func:`morphogen.kernels.enabled`).
    """

    links: np.ndarray
    n_cells: int
    reference: np.ndarray
    built_step: int = 0
    cache: dict = field(default_factory=dict, repr=False)
    _gather: sp.csr_matrix | None = field(default=None, init=False, repr=False, compare=False)
    _scatter: sp.csr_matrix | None = field(default=None, init=False, repr=False, compare=False)
    _measured: tuple | None = field(default=None, init=False, repr=False, compare=False)
    _compiled: bool | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def gather(self) -> sp.csr_matrix:
        if self._gather is None:
            e = len(self.links)
            data = np.tile(np.array([-1.0, 1.0]), e)
            indptr = np.arange(0, 2 * e + 1, 2, dtype=np.int64)
            indices = np.ascontiguousarray(self.links, dtype=np.int64).reshape(-1)
            self._gather = sp.csr_matrix((data, indices, indptr), shape=(e, self.n_cells))
        return self._gather

    @property
    def scatter(self) -> sp.csr_matrix:
        if self._scatter is None:
            self._scatter = self.gather.T.tocsr()
        return self._scatter

    @property
    def compiled(self) -> bool:
        if self._compiled is None:
            self._compiled = kernels.enabled(self.n_cells)
        return self._compiled

    def memo(self, owner: str) -> dict:
        """The memo of ``owner`` (a plugin's name) for this graph: what it computed from
        the links, dropped with the graph. Owners never see each other's keys."""
        found = self.cache.get(owner)
        if found is None:
            found = self.cache[owner] = {}
        return found

    def incidence(self) -> sp.csr_matrix:
        """(N, E) unsigned incidence: ``incidence() @ w`` sums w over each cell's links."""
        memo = self.memo("graph")
        if "incidence" not in memo:
            memo["incidence"] = abs(self.scatter)
        return memo["incidence"]

    @property
    def n_links(self) -> int:
        return len(self.links)

    def vectors(self, positions: np.ndarray) -> np.ndarray:
        """(E, dim) link vectors x[j] − x[i] (a new array)."""
        if self.compiled:
            return kernels.link_vectors(positions, self.links)[0]
        return self._differences(positions)

    def _differences(self, positions: np.ndarray) -> np.ndarray:
        """(E, dim) x[j] − x[i]: the values of ``gather @ x``, bit for bit.

        Each row of the sparse product is 0 + (−1)·x[i] + 1·x[j], which rounds
        as x[j] − x[i] does; two row gathers are cheaper than the product.
        """
        x = np.asarray(positions, dtype=np.float64)  # the product's dtype
        memo = self.memo("graph")
        ends = memo.get("ends")
        if ends is None:
            ends = memo["ends"] = (np.ascontiguousarray(self.links[:, 0]),
                                         np.ascontiguousarray(self.links[:, 1]))
        return x.take(ends[1], axis=0) - x.take(ends[0], axis=0)

    def measure(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(E, dim) link vectors x[j] − x[i] and (E,) their lengths, memoised.

        The last result is kept with a copy of the positions it was computed
        at, and returned again only for positions with the same bits
        (:func:`morphogen.bits.same_bits`), never for a different array that
        happens to be the same object. A step measures its links once at its new
        positions (core check, energy) and reuses that for the next step's
        forces. The arrays are read-only: copy them to modify.
        """
        x = np.asarray(positions)
        memo = self._measured
        if memo is not None and same_bits(memo[0], x):
            return memo[1], memo[2]
        if self.compiled:
            vec, r = kernels.link_vectors(x, self.links)
        else:
            vec = self._differences(x)
            r = np.sqrt(squared_norms(vec))
        vec.flags.writeable = False
        r.flags.writeable = False
        self._measured = (x.copy(), vec, r)
        return vec, r

    def degree(self, mask: np.ndarray | None = None) -> np.ndarray:
        """(N,) number of links per cell, counting only links where ``mask`` (E,) holds."""
        w = np.ones(self.n_links) if mask is None else mask.astype(np.float64)
        return (np.bincount(self.links[:, 0], w, self.n_cells)
                + np.bincount(self.links[:, 1], w, self.n_cells)).astype(np.int64)

    def max_displacement(self, positions: np.ndarray, relative: bool = False,
                         cells: np.ndarray | None = None) -> float:
        """Largest distance any cell moved since the build.

        Args:
            positions: (N, dim) current positions.
            relative: measure each cell's displacement relative to the mean
                displacement of all cells, so that moving the whole embryo
                (drift) counts for nothing. Either way, no two cells' separation
                changed by more than twice the result.
            cells: (N,) bool, the cells to measure (and to take the mean over);
                None: all.
        """
        if relative and cells is None and self.compiled and len(positions):
            return kernels.relative_max_move(positions, self.reference)
        d = positions - self.reference
        if cells is not None:
            d = d[cells]
        if len(d) == 0:
            return 0.0
        return float(np.sqrt(np.max(squared_moves(d, relative))))


def squared_moves(displacements: np.ndarray, relative: bool = True) -> np.ndarray:
    """(N,) |d_i|² of the (N, dim) ``displacements`` (N ≥ 1), each less the mean
    displacement when ``relative`` (each column summed in cell order): the skin test's
    measure of how far each cell moved, drift left out."""
    d = displacements
    if relative:
        d = d - np.array([sequential_sum(d[:, a]) for a in range(d.shape[1])]) / len(d)
    return squared_norms(d)


def build_graph(positions: np.ndarray, cutoff: np.ndarray | float, module: np.ndarray,
                step: int, backend: str = "auto") -> LinkGraph:
    """Delaunay links of ``positions`` with links longer than the cut-off removed.

    Args:
        positions: (N, dim).
        cutoff: scalar d, or (M, M) table of d per pair of module indices.
        module: (N,) module index of each cell (used with a table).
        step: the current step (stored in the graph).
        backend: Delaunay backend (:mod:`morphogen.delaunay`).
    """
    edges = within_cutoff(positions, delaunay_edges(positions, backend), cutoff, module)
    return LinkGraph(links=edges, n_cells=len(positions), reference=positions.copy(),
                     built_step=step)


def within_cutoff(positions: np.ndarray, edges: np.ndarray, cutoff: np.ndarray | float,
                  module: np.ndarray) -> np.ndarray:
    """The (E', 2) edges among (E, 2) ``edges`` no longer than their cut-off d.

    Args:
        positions: (N, dim).
        edges: (E, 2) index pairs.
        cutoff: scalar d, or (M, M) table of d per pair of module indices.
        module: (N,) module index of each cell (used with a table).
    """
    if not len(edges):
        return edges
    if kernels.enabled(len(positions)):
        length = kernels.link_vectors(positions, edges)[1]
    else:
        vec = positions[edges[:, 1]] - positions[edges[:, 0]]
        length = np.sqrt(squared_norms(vec))
    if np.ndim(cutoff) == 0:
        limit = float(cutoff)
    else:
        limit = np.asarray(cutoff)[module[edges[:, 0]], module[edges[:, 1]]]
    return edges[length <= limit]


def link_gradient(graph: LinkGraph, positions: np.ndarray, values: np.ndarray,
                  cells: np.ndarray | None = None) -> np.ndarray:
    """Local gradient of a per-cell scalar, by least squares over each cell's links.

    Solves (Σ_j Δx Δxᵀ) ∇c_i = Σ_j Δc Δx over the links of cell i, with
    Δx = x_j − x_i and Δc = c_j − c_i; exact for a linear field. Cells whose
    links do not span the space get the minimum-norm solution.

    Args:
        graph: the link graph.
        positions: (N, dim).
        values: (N,) per-cell values.
        cells: (K,) indices of the cells wanted, or None for all. Each cell's
            gradient is its own small solve: the same values either way.

    Returns:
        (N, dim) gradient estimates, or (K, dim) with ``cells``; zero rows for
        cells without links.
    """
    n, dim = positions.shape
    vec = graph.measure(positions)[0]
    values = np.asarray(values, dtype=np.float64)
    if cells is not None and graph.compiled:  # the same sums, the wanted rows only
        moment, rhs = kernels.link_moments(vec, graph.links, values, np.asarray(cells))
    else:
        dc = np.asarray(graph.gather @ values)
        inc = graph.incidence()
        outer = (vec[:, :, None] * vec[:, None, :]).reshape(len(vec), dim * dim)
        moment = np.asarray(inc @ outer).reshape(n, dim, dim)
        rhs = np.asarray(inc @ (vec * dc[:, None]))
        if cells is not None:
            moment, rhs = moment[cells], rhs[cells]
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
    modules = hash(module.tobytes())
    key = (name, modules, hash(table.tobytes()))
    memo = graph.memo("pair_values")
    cached = memo.get(key)
    if cached is None:
        # each link's entry of the flattened table: once per graph and modules
        entry = memo.get(("entry", modules, table.shape[1]))
        if entry is None:
            entry = memo[("entry", modules, table.shape[1])] = (
                module[graph.links[:, 0]].astype(np.int64) * table.shape[1]
                + module[graph.links[:, 1]])
        cached = memo[key] = table.reshape(-1)[entry]
    return cached


def mean_table(values: np.ndarray) -> np.ndarray:
    """(M, M) table of pairwise means of a (M,) per-module parameter."""
    values = np.asarray(values, dtype=np.float64)
    return 0.5 * (values[:, None] + values[None, :])
