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
    """Push linked pairs closer than r_c apart (see :func:`project_solid_core`)."""
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return None
    graph, _, r = _link_state(ctx)
    (r_c,) = _params(ctx, graph, "r_c")
    r_c = np.broadcast_to(np.asarray(r_c, dtype=np.float64), r.shape)
    if not (r < r_c).any():
        return None
    return project_solid_core(ctx.positions, graph, r_c, ctx.genome.numerics.core_iterations,
                              ctx.rng)


def project_solid_core(x: np.ndarray, graph, r_c: np.ndarray, max_sweeps: int,
                       rng: np.random.Generator, sweeps_per_pass: int = 8) -> np.ndarray:
    """Move cells so that no linked pair is closer than its r_c.

    Jacobi sweeps: each violated link moves both ends apart by half its
    shortfall (to r_c·(1 + 1e-9)); pushes on one cell add up. The constraint is
    one-sided (r ≥ r_c), so an overshoot only lengthens links. Each pass
    measures every link, then sweeps only the links near violation; passes
    repeat until nothing is violated or ``max_sweeps`` sweeps are spent.

    Args:
        x: (N, dim) positions (not modified).
        graph: the link graph.
        r_c: (E,) core radius per link.
        max_sweeps: most sweeps in all.
        rng: generator for the direction of exactly coincident pairs.
        sweeps_per_pass: sweeps over one candidate set before re-measuring.

    Returns:
        (N, dim) corrected positions.
    """
    x = x.copy()
    n, dim = x.shape
    links = graph.links
    sweeps = 0
    while sweeps < max_sweeps:
        vec = graph.vectors(x)
        r = np.sqrt(np.einsum("ij,ij->i", vec, vec))
        close = r < r_c
        if not close.any():
            break
        margin = float(np.max(r_c[close] - r[close]))
        cand = np.flatnonzero(r < r_c + 2.0 * margin)
        i, j, rc = links[cand, 0], links[cand, 1], r_c[cand]
        for _ in range(min(sweeps_per_pass, max_sweeps - sweeps)):
            sweeps += 1
            v = x[j] - x[i]
            rr = np.sqrt(np.einsum("ij,ij->i", v, v))
            b = np.flatnonzero(rr < rc)
            if not len(b):
                break
            u, rr_b = v[b], rr[b].copy()
            zero = rr_b == 0
            if zero.any():
                u[zero] = rng.standard_normal((int(zero.sum()), dim))
                rr_b[zero] = np.linalg.norm(u[zero], axis=1)
            push = (0.5 * (rc[b] * (1 + 1e-9) - rr[b]) / rr_b)[:, None] * u
            for a in range(dim):
                x[:, a] += np.bincount(j[b], push[:, a], n) - np.bincount(i[b], push[:, a], n)
    return x
