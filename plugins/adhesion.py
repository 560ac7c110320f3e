"""Adhesion: the three-part potential V(r) between linked neighbours.

(i) r < r_c: solid core, enforced exactly by projection after each move
(linked pairs closer than r_c are pushed apart to r_c);
(ii) r_c ≤ r ≤ r_0: elastic, V = ½ k ((r − r_e)² − (r_0 − r_e)²), so that
F = −k (r − r_e) along the link: attraction beyond r_e, repulsion inside;
(iii) r > r_0: flat, V = 0, no force.
The constant shift makes V continuous at r_0, so links appearing or vanishing
beyond r_0 change neither forces nor energy. A link between two modules uses
the mean of their parameters.
"""

from __future__ import annotations

import numpy as np

from morphogen import Behaviour, hookimpl
from morphogen.neighbors import pair_parameter


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="adhesion", default=True,
                     description="Three-part adhesion potential: solid core r_c, spring "
                     "k around r_e, flat beyond r_0.")


def _link_state(ctx):
    graph, x = ctx.graph, ctx.positions
    vec = graph.vectors(x)
    r = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    return graph, vec, r


def _params(ctx, graph, *names):
    return [pair_parameter(graph, ctx.module, ctx.sa[n], n) for n in names]


@hookimpl
def cell_forces(ctx) -> np.ndarray | None:
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return None
    graph, vec, r = _link_state(ctx)
    k, r_e, r_0 = _params(ctx, graph, "k", "r_e", "r_0")
    tension = np.where(r <= r_0, k * (r - r_e) / np.maximum(r, 1e-300), 0.0)
    return -np.asarray(graph.scatter @ (vec * tension[:, None]))


@hookimpl
def potential_energy(ctx) -> float | None:
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return 0.0
    graph, _, r = _link_state(ctx)
    k, r_e, r_0 = _params(ctx, graph, "k", "r_e", "r_0")
    v = 0.5 * k * ((np.minimum(r, r_0) - r_e) ** 2 - (r_0 - r_e) ** 2)
    return float(np.sum(v))


@hookimpl
def constrain_positions(ctx) -> np.ndarray | None:
    """Push linked pairs closer than r_c apart.

    Jacobi sweeps over the links near violation: each violated link moves both
    ends apart by half the shortfall, pushes on one cell add up. The constraint
    is one-sided (r ≥ r_c), so an overshoot only lengthens links.
    """
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return None
    x = ctx.positions
    graph, _, r = _link_state(ctx)
    (r_c,) = _params(ctx, graph, "r_c")
    r_c = np.broadcast_to(np.asarray(r_c, dtype=np.float64), r.shape)
    close = r < r_c
    if not close.any():
        return None
    margin = float(np.max(r_c[close] - r[close]))
    cand = np.flatnonzero(r < r_c + 2.0 * margin)
    i, j = graph.links[cand, 0], graph.links[cand, 1]
    rc = r_c[cand]
    x = x.copy()
    n, dim = x.shape
    for _ in range(ctx.genome.numerics.core_iterations):
        v = x[j] - x[i]
        rr = np.sqrt(np.einsum("ij,ij->i", v, v))
        bad = rr < rc
        if not bad.any():
            break
        b = np.flatnonzero(bad)
        u = v[b]
        zero = rr[b] == 0
        if zero.any():
            u[zero] = ctx.rng.standard_normal((int(zero.sum()), dim))
            rr_b = rr[b].copy()
            rr_b[zero] = np.linalg.norm(u[zero], axis=1)
        else:
            rr_b = rr[b]
        push = (0.5 * (rc[b] * (1 + 1e-9) - rr[b]) / rr_b)[:, None] * u
        for a in range(dim):
            x[:, a] += np.bincount(j[b], push[:, a], n) - np.bincount(i[b], push[:, a], n)
    return x
