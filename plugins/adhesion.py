"""Adhesion: the three-part potential V(r) between linked neighbours.

(i) r < r_c: solid core, enforced exactly by projection after each move
(linked pairs closer than r_c are pushed apart to r_c);
(ii) r_c ≤ r ≤ r_0: elastic, V = ½ k ((r − r_e)² − (r_0 − r_e)²), so that
F = −k (r − r_e) along the link: attraction beyond r_e, repulsion inside;
(iii) r > r_0: flat, V = 0, no force.
The constant shift makes V continuous at r_0, so links appearing or vanishing
beyond r_0 change neither forces nor energy.

Differential adhesion: a link between two modules uses the mean of their
parameters, unless one of them lists the other under
``behaviours.adhesion.heterotypic``; then the listed values apply (the module
listed first in the genome wins when both do). Setting r_0 = r_e there makes
the pair repulsive only (no attraction between the two tissues).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from pydantic import ConfigDict, Field, model_validator

from morphogen import Behaviour, hookimpl, kernels
from morphogen.genome import radius_problems
from morphogen.neighbors import mean_table, pair_values
from morphogen.ordered import sequential_sum, squared_norms
from morphogen.rows import any_true
from morphogen.strict import StrictModel

PARAMETERS = ("k", "r_e", "r_0", "r_c")


class PairAdhesion(StrictModel):
    """Potential parameters for links between this module and another one."""

    model_config = ConfigDict(populate_by_name=True)

    with_module: str = Field(alias="with", description="Name of the other module.")
    k: float | None = Field(default=None, gt=0, description="Stiffness; default: the mean.")
    r_e: float | None = Field(default=None, gt=0, description="Equilibrium distance; "
                              "default: the mean.")
    r_0: float | None = Field(default=None, gt=0, description="Range; r_0 = r_e makes the "
                              "pair repulsive only. Default: the mean.")
    r_c: float | None = Field(default=None, gt=0, description="Solid core; default: the mean.")

    @model_validator(mode="after")
    def _order(self) -> PairAdhesion:
        problems = radius_problems(self.r_c, self.r_e, self.r_0, pair=True)
        if problems:
            name, problem = problems[0]
            other = {"r_c": "r_e", "r_e": "r_0"}[name]
            raise ValueError(f"need {name} {'<' if name == 'r_c' else '<='} {other}, got "
                             f"{name}={getattr(self, name)} ({problem})")
        return self


class AdhesionParams(StrictModel):
    """Differential adhesion of a module."""

    heterotypic: list[PairAdhesion] = Field(
        default_factory=list,
        description="Overrides for links between this module's cells and another module's.")


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="adhesion", default=True, params=AdhesionParams,
                     description="Three-part adhesion potential: solid core r_c, spring "
                     "k around r_e, flat beyond r_0.")


def _link_state(ctx):
    graph = ctx.graph
    vec, r = graph.measure(ctx.positions)  # memoised per positions; read-only arrays
    return graph, vec, r


def _tables(genome) -> tuple[dict[str, np.ndarray], list[str]]:
    """(M, M) table per potential parameter per pair of module indices, and problems."""
    names = list(genome.module_names)
    modules = list(genome.modules.values())
    sa = {p: np.array([getattr(m.sa, p) for m in modules]) for p in PARAMETERS}
    tables = {p: mean_table(sa[p]) for p in PARAMETERS}
    problems: list[str] = []
    done: set[tuple[int, int]] = set()
    for a, module in enumerate(modules):
        params = module.behaviours.adhesion
        for index, pair in enumerate(params.heterotypic if params is not None else ()):
            where = f"development.modules.{names[a]}.behaviours.adhesion.heterotypic.{index}"
            if pair.with_module not in names:
                problems.append(f"{where}.with: {pair.with_module!r} is not a module "
                                f"(modules: {', '.join(names)})")
                continue
            b = names.index(pair.with_module)
            if (min(a, b), max(a, b)) in done:
                continue
            done.add((min(a, b), max(a, b)))
            for p in PARAMETERS:
                value = getattr(pair, p)
                if value is not None:
                    tables[p][a, b] = tables[p][b, a] = value
            _, r_e, r_0, r_c = (tables[p][a, b] for p in PARAMETERS)
            if radius_problems(r_c, r_e, r_0, pair=True):
                problems.append(f"{where}: the pair needs 0 < r_c < r_e <= r_0, got "
                                f"r_c={r_c}, r_e={r_e}, r_0={r_0}")
    return tables, problems


@hookimpl
def check_genome(genome) -> list[str] | None:
    return _tables(genome)[1] or None


def pair_tables(ctx) -> dict[str, np.ndarray]:
    """(M, M) table per potential parameter, per pair of module indices."""
    return _tables(ctx.genome)[0]


def link_parameters(ctx, graph) -> dict[str, float | np.ndarray]:
    """Potential parameters seen by every link: a float each, or (E,) arrays.

    Besides ``PARAMETERS``: ``half_k`` = 0.5 k and ``floor`` = (r_0 − r_e)², the
    constant parts of the energy.
    """
    key = ("link_parameters", hash(ctx.module.tobytes()))
    memo = graph.memo("adhesion")
    found = memo.get(key)
    if found is None:
        tables = ctx.memo.get("adhesion_tables")  # a function of the genome: once per run
        if tables is None:
            tables = ctx.memo["adhesion_tables"] = pair_tables(ctx)
        found = {p: pair_values(graph, ctx.module, tables[p], p) for p in PARAMETERS}
        found["half_k"] = 0.5 * found["k"]
        found["floor"] = (found["r_0"] - found["r_e"]) ** 2
        memo[key] = found
    return found


def _params(ctx, graph, *names):
    values = link_parameters(ctx, graph)
    return [values[n] for n in names]


@hookimpl
def cell_forces(ctx) -> np.ndarray | None:
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return None
    graph, vec, r = _link_state(ctx)
    k, r_e, r_0 = _params(ctx, graph, "k", "r_e", "r_0")
    if graph.compiled:  # large graphs: the same sum as one compiled loop
        return kernels.spring_forces(vec, r, graph.links, graph.n_cells, k, r_e, r_0)
    tension = np.where(r <= r_0, k * (r - r_e) / np.maximum(r, 1e-300), 0.0)
    return -np.asarray(graph.scatter @ (vec * tension[:, None]))


@hookimpl
def potential_energy(ctx) -> float | None:
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return 0.0
    graph, _, r = _link_state(ctx)
    half_k, r_e, r_0, floor = _params(ctx, graph, "half_k", "r_e", "r_0", "floor")
    if graph.compiled:
        return kernels.spring_energy(r, half_k, r_e, r_0, floor)
    v = half_k * ((np.minimum(r, r_0) - r_e) ** 2 - floor)
    return sequential_sum(v)


@hookimpl
def force_jacobian(ctx):
    """J ≈ ∂F/∂x of the springs: minus the projected (Gauss–Newton) Hessian of V.

    Per link with unit vector u and length r_c ≤ r ≤ r_0 the exact Hessian of
    ½k(r − r_e)² is H = k[u uᵀ + (1 − r_e/r)(I − u uᵀ)], indefinite when the
    link is compressed (r < r_e). The transverse factor is clamped at 0, so H,
    and K = −J, are positive semi-definite (the implicit step's matrix Γ/h + K
    is then SPD); links beyond r_0 contribute nothing. Per-link k, r_e, r_0
    come from :func:`link_parameters` (differential adhesion included).

    Returns:
        (N·dim, N·dim) ``scipy.sparse.bsr_matrix`` with (dim, dim) blocks,
        index ``cell·dim + axis``; None without links.
    """
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return None
    graph, vec, r = _link_state(ctx)
    k, r_e, r_0 = _params(ctx, graph, "k", "r_e", "r_0")
    n, dim = ctx.positions.shape
    inv_r = 1.0 / np.maximum(r, 1e-300)
    u = vec * inv_r[:, None]
    on = np.where(r <= r_0, k, 0.0)
    c = np.clip(1.0 - r_e * inv_r, 0.0, None)
    h = np.einsum("ei,ej->eij", u * (on * (1.0 - c))[:, None], u)
    transverse = on * c
    for a in range(dim):
        h[:, a, a] += transverse
    return _assemble_blocks(graph, h, n, dim)


def _assemble_blocks(graph, h: np.ndarray, n: int, dim: int):
    """−Σ_links G_eᵀ H_e G_e as a block-sparse matrix, G_e x = x_j − x_i.

    Args:
        graph: the link graph (its block pattern is cached per graph).
        h: (E, dim, dim) symmetric blocks per link.
        n: number of cells. dim: dimensions.
    """
    memo = graph.memo("adhesion")
    pattern = memo.get("jacobian_pattern")
    if pattern is None:
        links, e = graph.links, graph.n_links
        rows = np.concatenate([links[:, 0], links[:, 1], np.arange(n)])
        cols = np.concatenate([links[:, 1], links[:, 0], np.arange(n)])
        order = np.lexsort((cols, rows))
        slot = np.empty(len(order), dtype=np.int64)
        slot[order] = np.arange(len(order))
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
        pattern = (cols[order], indptr, slot[:e], slot[e:2 * e], slot[2 * e:])
        memo["jacobian_pattern"] = pattern
    indices, indptr, ij, ji, diag = pattern
    data = np.empty((len(indices), dim, dim))
    data[ij] = h
    data[ji] = h
    data[diag] = -np.asarray(graph.incidence() @ h.reshape(len(h), dim * dim)).reshape(
        n, dim, dim)
    return sp.bsr_matrix((data, indices, indptr), shape=(n * dim, n * dim))


@hookimpl
def constrain_positions(ctx) -> np.ndarray | None:
    """Push linked pairs closer than r_c apart (see :func:`project_solid_core`)."""
    graph = ctx.graph
    if graph is None or graph.n_links == 0:
        return None
    graph, _, r = _link_state(ctx)
    values = link_parameters(ctx, graph)
    r_c = values.get("r_c per link")
    if not isinstance(r_c, np.ndarray):  # (E,) r_c of every link, kept with the graph's
        r_c = values["r_c per link"] = np.broadcast_to(
            np.asarray(values["r_c"], dtype=np.float64), r.shape)
    if not any_true(r < r_c):
        return None
    return project_solid_core(ctx.positions, graph, r_c,
                              ctx.genome.development.numerics.core_iterations, ctx.rng)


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
    x = np.array(x, dtype=np.float64, order="C")
    links = graph.links
    sweeps = 0
    if kernels.enabled(len(x)):
        while sweeps < max_sweeps:
            status, sweeps, cand, left = kernels.core_projection(
                x, links, r_c, max_sweeps, sweeps, sweeps_per_pass)
            if status == 0:
                break
            # a sweep met coincident ends: the rest of its pass draws their directions
            sweeps += _sweep_candidates(x, links, cand, r_c, left, rng)
        return x
    while sweeps < max_sweeps:
        # through the graph's memo: the first pass reuses the trial positions'
        # measure, the last one is the measure the step's core check reuses
        r = graph.measure(x)[1]
        close = r < r_c
        if not close.any():
            break
        margin = float(np.max(r_c[close] - r[close]))
        cand = np.flatnonzero(r < r_c + 2.0 * margin)
        sweeps += _sweep_candidates(x, links, cand, r_c,
                                    min(sweeps_per_pass, max_sweeps - sweeps), rng)
    return x


def _sweep_candidates(x: np.ndarray, links: np.ndarray, cand: np.ndarray, r_c: np.ndarray,
                      sweeps: int, rng: np.random.Generator) -> int:
    """:func:`_core_sweeps` over links ``cand`` of ``x`` (moved in place); returns the
    sweeps run. A pass moves only the candidates' ends: it sweeps a copy of just those."""
    cells, ends = np.unique(links[cand], return_inverse=True)
    local = x[cells]
    done = _core_sweeps(local, ends.reshape(-1, 2), r_c[cand], sweeps, rng)
    x[cells] = local
    return done


def _core_sweeps(x: np.ndarray, pairs: np.ndarray, rc: np.ndarray, sweeps: int,
                 rng: np.random.Generator) -> int:
    """Up to ``sweeps`` Jacobi sweeps over some links, moving ``x`` in place.

    Args:
        x: (K, dim) positions of the links' ends (modified).
        pairs: (L, 2) indices into ``x`` of each link's ends (i, j).
        rc: (L,) core radius per link.
        sweeps: most sweeps.
        rng: generator for the direction of exactly coincident pairs.

    Returns:
        The number of sweeps run (the last one may have found nothing to do).
    """
    k, dim = x.shape
    i, j = pairs[:, 0], pairs[:, 1]
    target = rc * (1 + 1e-9)
    # flat indices cell·dim + axis of both ends, for one bincount per end
    axis = np.arange(dim)
    at_j, at_i = (j[:, None] * dim + axis).ravel(), (i[:, None] * dim + axis).ravel()
    for done in range(1, sweeps + 1):
        v = x.take(j, axis=0) - x.take(i, axis=0)
        rr = np.sqrt(squared_norms(v))
        violated = rr < rc
        if not violated.any():
            return done
        length = rr
        if not rr.all():  # coincident ends (always violated): a random direction
            zero = rr == 0
            length = rr.copy()
            v[zero] = rng.standard_normal((int(zero.sum()), dim))
            length[zero] = np.linalg.norm(v[zero], axis=1)
        # links not violated push by exactly ±0, which leaves every sum below as it
        # would be without them: the pushes summed in link order per cell and axis
        # (as a bincount per axis would), all axes in one bincount over cell·dim + axis
        push = (np.where(violated, 0.5 * (target - rr) / length, 0.0)[:, None] * v).ravel()
        x += (np.bincount(at_j, push, k * dim) - np.bincount(at_i, push, k * dim)
              ).reshape(k, dim)
    return sweeps
