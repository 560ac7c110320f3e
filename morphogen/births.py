"""Births without a rebuild: re-triangulate only the mothers' neighbourhood.

A division changes the Delaunay graph only near the mother: the daughter
appears δ/2 from the mother's old place and the mother moves δ/2 the other
way. :func:`insert_births` keeps every link of the previous graph that has
no end near a mother, and replaces the rest by the Delaunay links of a local
point set:

- the *core*: each mother, the cells within ``rings`` links of it in the
  previous graph, and the daughters; every link with an end in the core is
  taken from the local triangulation;
- the *context*: the core and one more ring of neighbours, so that the empty
  spheres of the core's links are tested against the cells around them.

The local triangulation holds a subset of the cells, so it has every
Delaunay link between its points and possibly a few more (a sphere empty of
the subset may hold a cell outside it); the cut-off d removes long ones.
The result is therefore not always the Delaunay graph of all current
positions: ``tests/test_births.py`` measures how far it drifts from a fresh
build (and ``docs/performance.md`` what that changes in a grown embryo). The
core cells' skin reference becomes their current position; the others keep
theirs, so the skin rule still bounds how stale any link is.
When the context would exceed ``max_fraction`` of the cells, a full rebuild
is cheaper and is done instead (the function returns None).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from morphogen.delaunay import delaunay_edges
from morphogen.neighbors import LinkGraph, within_cutoff


def adjacency(graph: LinkGraph) -> sp.csr_matrix:
    """(N, N) symmetric 0/1 adjacency of the graph's links (memoised per graph)."""
    memo = graph.memo("births")
    found = memo.get("adjacency")
    if found is None:
        n, e = graph.n_cells, graph.links
        data = np.ones(2 * len(e), dtype=np.int8)
        rows = np.concatenate([e[:, 0], e[:, 1]])
        cols = np.concatenate([e[:, 1], e[:, 0]])
        found = memo["adjacency"] = sp.csr_matrix((data, (rows, cols)), shape=(n, n))
    return found


def _grow(adj: sp.csr_matrix, mask: np.ndarray, rings: int) -> np.ndarray:
    """``mask`` (N,) bool widened by ``rings`` link rings."""
    for _ in range(rings):
        mask = mask | (adj @ mask.astype(np.int8) > 0)
    return mask


def insert_births(graph: LinkGraph, positions: np.ndarray, mothers: np.ndarray,
                  cutoff: np.ndarray | float, module: np.ndarray, step: int,
                  backend: str = "auto", rings: int = 2,
                  max_fraction: float = 0.5) -> LinkGraph | None:
    """The graph after births, re-triangulated around the mothers only.

    Args:
        graph: links of the cells before the births (``graph.n_cells`` of them).
        positions: (N, dim) positions now; cells ``graph.n_cells..N-1`` are the
            daughters.
        mothers: (N − graph.n_cells,) index of each daughter's mother.
        cutoff: scalar d, or (M, M) table of d per pair of module indices.
        module: (N,) module index of each cell (used with a table).
        step: the current step (stored in the graph).
        backend: Delaunay backend (:mod:`morphogen.delaunay`).
        rings: link rings around each mother that are re-triangulated.
        max_fraction: above this share of the cells in the local set, return None.

    Returns:
        The new :class:`LinkGraph`, or None when a full rebuild should be done.
    """
    n_old, n = graph.n_cells, len(positions)
    dim = positions.shape[1]
    if n_old < 8 * (dim + 1) or n <= n_old:
        return None
    adj = adjacency(graph)
    seeds = np.zeros(n_old, dtype=bool)
    seeds[mothers] = True
    core_old = _grow(adj, seeds, rings)
    context_old = _grow(adj, core_old, 1)
    if context_old.sum() + (n - n_old) > max_fraction * n:
        return None
    core = np.concatenate([core_old, np.ones(n - n_old, dtype=bool)])
    context = np.concatenate([context_old, np.ones(n - n_old, dtype=bool)])
    local_index = np.flatnonzero(context)
    local = local_index[delaunay_edges(positions[local_index], backend)]
    local = within_cutoff(positions, local[core[local[:, 0]] | core[local[:, 1]]], cutoff,
                          module)
    old = graph.links
    kept = old[~(core[old[:, 0]] | core[old[:, 1]])]
    lo = np.minimum(local[:, 0], local[:, 1])
    hi = np.maximum(local[:, 0], local[:, 1])
    key = np.concatenate([kept[:, 0] * np.int64(n) + kept[:, 1], lo * np.int64(n) + hi])
    key = np.unique(key)
    links = np.stack([key // n, key % n], axis=1)
    reference = np.empty_like(positions)
    reference[:n_old] = graph.reference
    reference[core] = positions[core]
    return LinkGraph(links=links, n_cells=n, reference=reference, built_step=step)
