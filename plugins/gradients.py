"""Positional information (PF-I): hop-counter gradients, self-placing sources, quorum.

Per module that enables ``gradients``, each axis has one source cell holding
g = 0; every other cell of the module's region (the cells whose module it
is) holds 1 + the smallest value among its linked neighbours in the region.
Values travel ``hops_per_step`` hops per step by synchronous message passing
(``full``: exact breadth-first distances every step), so the wave follows the
swarm as it grows and moves. Cells outside the region, or not reached yet,
hold −1. The concentration reading is c = exp(−κ g).

Sources are not placed by hand: all start on one cell of the region and each
hops, one link per step, to the neighbour that scores higher on its seek
rule: the sum of the counters it must stay far from, minus
``equator_weight`` × (|g_a − g_b| − 1)⁺ for the pairs whose equatorial set
|g_a − g_b| ≤ 1 it must keep to, plus ``border`` × its number of links
leaving the region.

Counters travel over the links between cells in contact (no longer than
r_0) by default, so that one hop is about one cell diameter.

Size by quorum sensing: with ``g_max`` set, a cell whose counter reaches it
stops dividing for good (with ``quorum: reversible``, only while it is there:
a body that loses cells grows back). Each cell stops on its own counters (a stop
signal spreading over the region measured a less reproducible final size).

Axis names end in the source letter; the root module's axes are bare
(``W``), a sub-module's are prefixed (``limb.S``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
import scipy.sparse as sp
from pydantic import Field, model_validator
from scipy.sparse.csgraph import connected_components, shortest_path

from morphogen import Behaviour, Column, hookimpl, kernels
from morphogen.neighbors import mean_table, pair_values
from morphogen.ordered import squared_norms
from morphogen.rows import all_true, any_nonzero, any_true
from morphogen.strict import StrictModel

UNREACHED = np.iinfo(np.int32).max // 2
OPPOSITE = {"W": "E", "E": "W", "N": "S", "S": "N", "F": "B", "B": "F"}


class Seek(StrictModel):
    """Where a source hops to: the local maximum of its score."""

    far_from: list[str] = Field(default_factory=list, description="Axes (source letters of "
                                "this module) whose counters the source maximises.")
    equator: list[tuple[str, str]] = Field(default_factory=list, description="Pairs of axes "
                                           "whose equator |g_a - g_b| the source keeps to.")
    border: float = Field(default=0.0, ge=0, description="Weight of the number of links "
                          "leaving the region (draws the source to the region's boundary).")
    parent: dict[str, float] = Field(
        default_factory=dict, description="Root-module gradient letter -> weight, for a "
        "sub-module's source: adds the weighted sum of the root's counters averaged over the "
        "cell's links to root cells (cells not touching the root get the region's lowest "
        "such value), so the source keeps to a side of the junction, e.g. {N: -2}: the side "
        "nearest the root's N pole.")


class Axis(StrictModel):
    """One gradient axis: its source letter and the source's seek rule."""

    source: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", description="Source name, "
                        "usually one of W E N S F B; the axis is named after it.")
    seek: Seek = Field(default_factory=Seek, description="Seek rule of the source.")


@functools.lru_cache(maxsize=4)
def default_axes(dimensions: int) -> list[Axis]:
    """The paper's sources: (W, E), (N, S) and in 3D (F, B), each pair apart,
    N/S on the W–E equator, F/B on both equators."""
    axes = [Axis(source="W", seek=Seek(far_from=["E"])),
            Axis(source="E", seek=Seek(far_from=["W"])),
            Axis(source="N", seek=Seek(far_from=["S"], equator=[("W", "E")])),
            Axis(source="S", seek=Seek(far_from=["N"], equator=[("W", "E")]))]
    if dimensions == 3:
        both = [("W", "E"), ("N", "S")]
        axes += [Axis(source="F", seek=Seek(far_from=["B"], equator=both)),
                 Axis(source="B", seek=Seek(far_from=["F"], equator=both))]
    return axes


class GradientParams(StrictModel):
    """Hop-counter gradients of a module."""

    axes: list[Axis] | None = Field(default=None, description="Gradient axes; default: "
                                    "(W,E),(N,S) and in 3D (F,B), self-placing.")
    hops_per_step: int | Literal["full"] = Field(default=1, description="Hops the counters "
                                                 "and the stop signal travel per step (1 as "
                                                 "in the paper) or 'full' relaxation.")
    source_hops_per_step: int = Field(default=1, ge=0, description="Hops a source may make "
                                      "per step (0: sources stay where they are).")
    equator_weight: float = Field(default=1.0, ge=0, description="Penalty per hop a "
                                  "source strays outside an equatorial set |g_a - g_b| <= 1 "
                                  "it must keep to.")
    kappa: float = Field(default=0.25, gt=0, description="Decay of the concentration "
                         "reading c = exp(-kappa g).")
    g_max: int | None = Field(default=None, ge=1, description="Quorum threshold: a cell whose "
                              "counter reaches it stops dividing and the stop spreads over "
                              "the region. Null: no size control.")
    quorum: Literal["once", "reversible"] = Field(
        default="once", description="'once': a cell that reached g_max stops dividing for "
        "good; 'reversible': it stops while a counter is at g_max or beyond, and divides "
        "again when the counters fall back (cells were lost: regeneration).")
    compute: Literal["auto", "always"] = Field(
        default="auto", description="'auto': compute the module's counters only when "
        "something reads them (its GRN, g_max, a division field naming one of its axes, or "
        "a run recording); 'always': every step (e.g. to look at them).")
    freeze_sources: Literal["triggered", "never"] = Field(
        default="triggered", description="'triggered': once the module has triggered its "
        "sub-modules (its GRN's triggers fired), its sources stay where they are, so the "
        "cells leaving for the sub-modules do not re-pattern it; 'never': they keep "
        "seeking.")
    links: Literal["contact", "all"] = Field(
        default="contact", description="Links that carry the counters: 'contact' those no "
        "longer than r_0 (cells in contact), 'all' every neighbour link.")

    @model_validator(mode="after")
    def _hops(self) -> GradientParams:
        if isinstance(self.hops_per_step, int) and self.hops_per_step < 1:
            raise ValueError("hops_per_step must be >= 1 or 'full'")
        return self


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="gradients", params=GradientParams,
                     columns=(Column("stopped", np.bool_, False, "copy"),),
                     description="Hop-counter gradients with self-placing sources and "
                     "quorum-sensing size control (PF-I).")


def axes_of(genome: Any, module: str) -> list[Axis]:
    params = genome.modules[module].behaviours.gradients
    if params is None:
        return []
    return params.axes if params.axes is not None else default_axes(genome.dimensions)


def axis_name(genome: Any, module: str, source: str) -> str:
    """Name of an axis (and of its column): bare for the root module, else prefixed."""
    return source if module == genome.module_names[0] else f"{module}.{source}"


def source_column(axis: str) -> str:
    return f"source:{axis}"


@hookimpl
def genome_columns(genome) -> list[Column]:
    columns = []
    for module in genome.module_names:
        for axis in axes_of(genome, module):
            name = axis_name(genome, module, axis.source)
            columns.append(Column(name, np.int32, -1, "copy", gradient=True))
            columns.append(Column(source_column(name), np.bool_, False, "fill"))
    return columns


@hookimpl
def check_genome(genome) -> list[str] | None:
    problems = []
    for module in genome.module_names:
        axes = axes_of(genome, module)
        letters = [a.source for a in axes]
        where = f"development.modules.{module}.behaviours.gradients.axes"
        if len(set(letters)) != len(letters):
            problems.append(f"{where}: two axes share a source name ({', '.join(letters)})")
        for i, axis in enumerate(axes):
            named = [*axis.seek.far_from, *(x for pair in axis.seek.equator for x in pair)]
            for other in named:
                if other not in letters:
                    problems.append(f"{where}.{i}.seek: {other!r} is not an axis of module "
                                    f"{module} (axes: {', '.join(letters)})")
            if axis.seek.parent and module == genome.module_names[0]:
                problems.append(f"{where}.{i}.seek.parent: the root module has no parent")
            root = [a.source for a in axes_of(genome, genome.module_names[0])]
            for other in axis.seek.parent:
                if other not in root:
                    problems.append(f"{where}.{i}.seek.parent: {other!r} is not an axis of "
                                    f"the root module ({', '.join(root) or 'it has none'})")
    return problems or None


@dataclass
class RegionGraph:
    """Links inside one module's region, as CSR adjacency over region-local indices."""

    cells: np.ndarray      # (n,) global indices of the region's cells
    indptr: np.ndarray     # (n + 1,)
    indices: np.ndarray    # (nnz,) local neighbour indices
    degree: np.ndarray     # (n,)
    outside: np.ndarray    # (n,) links leaving the region per cell
    #: (n, n) adjacency, or None: built from indptr and indices on first use (:attr:`matrix`)
    csr: sp.csr_matrix | None
    component: np.ndarray  # (n,) connected component label per cell
    #: (D, n) the neighbour table of :func:`neighbour_min` (built on first use)
    padded: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def matrix(self) -> sp.csr_matrix:
        """(n, n) adjacency (ones)."""
        if self.csr is None:
            n = len(self.cells)
            self.csr = sp.csr_matrix((np.ones(len(self.indices)), self.indices, self.indptr),
                                     shape=(n, n))
        return self.csr


def region_graph(ctx, module_index: int, contact: bool = False) -> RegionGraph:
    """The links inside a module's region, memoised per graph, cells and kept links.

    Args:
        ctx: the stage context.
        module_index: the module.
        contact: keep only links no longer than r_0 (cells in contact).
    """
    graph = ctx.graph
    touching = _contacts(ctx) if contact else None
    inside = ctx.module == module_index
    if graph.compiled:
        return compiled_region(graph, module_index, inside, touching)
    base = region_base(graph, module_index, inside)
    kept = None if touching is None else touching[base.entry_link]
    # the region depends only on its cells and the links kept inside it (so that
    # contacts changing elsewhere keep it); the latest one is kept per module
    key = (base.key, None if kept is None else hash(kept.tobytes()))
    slot = ("region", module_index, contact)
    memo = graph.memo("gradients")
    cached = memo.get(slot)
    if cached is not None and cached[0] == key:
        return cached[1]
    region = base.region(kept)
    memo[slot] = (key, region)
    return region


def compiled_region(graph, module_index: int, inside: np.ndarray,
                     touching: np.ndarray | None) -> RegionGraph:
    """:func:`region_graph` built by one compiled loop (:func:`morphogen.kernels.build_region`:
    the same links in the same order, the same pieces), memoised per graph, cells and
    kept links."""
    key = (hash(inside.tobytes()), None if touching is None else hash(touching.tobytes()))
    slot = ("compiled region", module_index, touching is not None)
    memo = graph.memo("gradients")
    cached = memo.get(slot)
    if cached is not None and cached[0] == key:
        return cached[1]
    cells, indptr, indices, degree, outside, component = kernels.build_region(
        graph.links, inside, touching)
    region = RegionGraph(cells, indptr, indices, degree, outside, None, component)
    memo[slot] = (key, region)
    return region


@dataclass
class _RegionBase:
    """Every link inside a region of a graph, as CSR entries to filter by the links kept.

    Links are sorted by (i, j) with i < j and local indices keep that order, so
    the entries of a row, lower neighbours then upper ones each in link order,
    are sorted; dropping entries keeps them sorted: the CSR of any subset of the
    links is the subset of these entries.
    """

    key: int               # hash of the (N,) region mask it was built for
    cells: np.ndarray      # (n,) global indices of the region's cells
    entry_link: np.ndarray  # (2L,) link index of each CSR entry (two per inner link)
    entry_row: np.ndarray  # (2L,) local row of each entry
    indices: np.ndarray    # (2L,) int32 local neighbour of each entry
    outside: np.ndarray    # (n,) links leaving the region per cell

    def region(self, kept: np.ndarray | None) -> RegionGraph:
        """The region over the entries ``kept`` (2L,) bool, or over every link (None)."""
        n = len(self.cells)
        rows, indices = self.entry_row, self.indices
        if kept is not None:
            rows, indices = rows[kept], indices[kept]
        degree = np.bincount(rows, minlength=n)
        indptr = np.zeros(n + 1, dtype=np.int32)
        np.cumsum(degree, out=indptr[1:])
        matrix = sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
        # the matrix is symmetric: its strong components are its connected pieces
        # (labels serve only to group cells), found without scipy's symmetrising copy
        _, component = connected_components(matrix, directed=True, connection="strong")
        return RegionGraph(self.cells, indptr, indices, degree, self.outside, matrix,
                           component)


def region_base(graph, module_index: int, inside: np.ndarray) -> _RegionBase:
    """The :class:`_RegionBase` of the cells ``inside`` (N,) bool, memoised per graph."""
    key = hash(inside.tobytes())
    slot = ("region base", module_index)
    memo = graph.memo("gradients")
    cached = memo.get(slot)
    if cached is not None and cached.key == key:
        return cached
    i, j = graph.links[:, 0], graph.links[:, 1]
    in_i, in_j = inside[i], inside[j]
    cells = np.flatnonzero(inside)
    n = len(cells)
    local = np.full(len(inside), -1, dtype=np.int64)
    local[cells] = np.arange(n)
    inner = np.flatnonzero(in_i & in_j)
    li, lj = local[i[inner]], local[j[inner]]
    rows = np.concatenate([lj, li])
    # a stable sort by row (as int16 where the rows fit: numpy sorts those by radix)
    order = np.argsort(rows.astype(np.int16) if n <= np.iinfo(np.int16).max else rows,
                       kind="stable")
    leaving = in_i ^ in_j
    if leaving.any():
        outside = (np.bincount(i[leaving & in_i], minlength=len(inside))
                   + np.bincount(j[leaving & in_j], minlength=len(inside)))[cells]
    else:
        outside = np.zeros(n, dtype=np.int64)
    base = _RegionBase(key, cells, np.concatenate([inner, inner])[order], rows[order],
                       np.concatenate([li, lj])[order].astype(np.int32), outside)
    memo[slot] = base
    return base


def _contacts(ctx) -> np.ndarray:
    """(E,) bool: links no longer than their r_0 at the current positions (once per step)."""
    graph = ctx.graph
    memo = graph.memo("gradients")
    found = memo.get("contacts")
    if found is None or found[0] != ctx.step:
        if graph.compiled:
            touching = kernels.contacts(ctx.positions, graph.links, _r_0_squared(ctx))
        else:
            v = graph.measure(ctx.positions)[0]  # the same vectors, memoised per positions
            r_0 = pair_values(graph, ctx.module, mean_table(ctx.sa["r_0"]), "r_0")
            touching = squared_norms(v) <= np.square(r_0)
        found = memo["contacts"] = (ctx.step, touching)
    return found[1]


def _r_0_squared(ctx) -> float | np.ndarray:
    """r_0² of every link (a float with one module, else (E,)), memoised per graph and
    module assignment."""
    key = ("r_0 squared", hash(ctx.module.tobytes()))
    memo = ctx.graph.memo("gradients")
    found = memo.get(key)
    if found is None:
        table = ctx.memo.get("r_0 table")
        if table is None:
            table = ctx.memo["r_0 table"] = mean_table(ctx.sa["r_0"])
        found = memo[key] = np.square(pair_values(ctx.graph, ctx.module, table, "r_0"))
    return found


def neighbour_min(region: RegionGraph, values: np.ndarray) -> np.ndarray:
    """(n, A) smallest value over each cell's region neighbours (UNREACHED if none).

    One minimum over a padded (D, n) neighbour table (:func:`_neighbour_table`).
    """
    if not len(region.indices):
        return np.full(values.shape, UNREACHED, dtype=values.dtype)
    table = _neighbour_table(region)
    # padding points at an extra row holding the largest value: it never wins a minimum
    top = np.iinfo(values.dtype).max if values.dtype.kind in "iu" else np.inf
    extended = np.concatenate([values, np.full((1, *values.shape[1:]), top, values.dtype)])
    reduced = extended.take(table, axis=0).min(axis=0)
    has = region.degree > 0
    if not has.all():
        reduced[~has] = UNREACHED
    return reduced


def _neighbour_table(region: RegionGraph) -> np.ndarray:
    """(D, n) row d: each cell's d-th region neighbour, or n (padding) past its degree."""
    if region.padded is None:
        n = len(region.cells)
        degree = np.asarray(region.degree)
        table = np.full((int(degree.max()) if n else 0, n), n, dtype=np.intp)
        rows = np.repeat(np.arange(n), degree)
        slot = np.arange(len(region.indices)) - np.repeat(region.indptr[:-1], degree)
        table[slot, rows] = region.indices
        region.padded = table
    return region.padded


def relax(region: RegionGraph, counters: np.ndarray, sources: np.ndarray,
          hops: int | str) -> np.ndarray:
    """Propagate hop counters over the region.

    Args:
        region: the region's links.
        counters: (n, A) int64 current values (UNREACHED where unknown).
        sources: (n, A) bool, one True per column (or none).
        hops: synchronous hops to run, or ``"full"`` for exact BFS distances.

    Returns:
        (n, A) new counters: g = 0 at the source, 1 + min over neighbours
        elsewhere; UNREACHED where no value arrived.
    """
    if hops == "full":
        out = np.full(counters.shape, UNREACHED, dtype=np.int64)
        for a in range(counters.shape[1]):
            src = np.flatnonzero(sources[:, a])
            if len(src):
                dist = shortest_path(region.matrix, method="D", unweighted=True,
                                     indices=src).min(axis=0)
                ok = np.isfinite(dist)
                out[ok, a] = dist[ok].astype(np.int64)
        return out
    g = counters.copy()
    g[sources] = 0
    for _ in range(int(hops)):
        g = np.minimum(neighbour_min(region, g) + 1, UNREACHED)
        g[sources] = 0
    return g


#: Seek-rule index tables by axes list (a genome's, shared by all its runs in a process,
#: e.g. a sweep's); bounded: cleared once past 64 plans.
_PLANS: dict[tuple[int, tuple[str, ...]], tuple[list[Axis], tuple]] = {}


def _score_plan(axes: list[Axis], letters: tuple[str, ...]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Index tables of the seek rules, padded with a column that is always 0 and known.

    Memoised per axes list (kept alive with its plan, so its id is not reused).

    Returns:
        far (A, F) axis indices summed, p and q (A, E) equator pairs, border (A,).
    """
    found = _PLANS.get((id(axes), letters))
    if found is not None and found[0] is axes:
        return found[1]
    if len(_PLANS) > 64:
        _PLANS.clear()
    plan = _make_plan(axes, letters)
    _PLANS[(id(axes), letters)] = (axes, plan)
    return plan


def _make_plan(axes: list[Axis], letters: tuple[str, ...]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    pad = len(letters)
    width_f = max([len(a.seek.far_from) for a in axes] + [0])
    width_e = max([len(a.seek.equator) for a in axes] + [0])
    far = np.full((len(axes), width_f), pad)
    p = np.full((len(axes), width_e), pad)
    q = np.full((len(axes), width_e), pad)
    for a, axis in enumerate(axes):
        for t, other in enumerate(axis.seek.far_from):
            far[a, t] = letters.index(other)
        for t, (x, y) in enumerate(axis.seek.equator):
            p[a, t], q[a, t] = letters.index(x), letters.index(y)
    return far, p, q, np.array([a.seek.border for a in axes], dtype=np.float64)


def _scores(axes: list[Axis], letters: list[str], g: np.ndarray, region: RegionGraph,
            equator_weight: float, rows: np.ndarray | None = None) -> np.ndarray:
    """(n, A) seek score of every region cell for every axis' source (−inf if unknown).

    A source's score is the sum of the counters it must stay far from, minus
    ``equator_weight`` × (|g_a − g_b| − 1)⁺ per equator it keeps to, plus
    ``border`` × its links leaving the region; the terms are added in that
    order for all axes at once (padding terms add exactly 0). With ``rows``,
    only those cells' scores, (len(rows), A): the same values.
    """
    if rows is not None:
        g = g[rows]
    far, p, q, border = _score_plan(axes, tuple(letters))
    valid = np.ones((len(g), g.shape[1] + 1), dtype=bool)
    valid[:, :-1] = g < UNREACHED
    gf = np.zeros(valid.shape)
    gf[:, :-1] = np.where(valid[:, :-1], g, 0)
    outside = region.outside if rows is None else region.outside[rows]
    s = np.zeros((len(g), len(axes)))
    known = np.ones(s.shape, dtype=bool)
    for t in range(far.shape[1]):
        s += gf[:, far[:, t]]
        known &= valid[:, far[:, t]]
    for t in range(p.shape[1]):
        s -= equator_weight * np.maximum(np.abs(gf[:, p[:, t]] - gf[:, q[:, t]]) - 1, 0)
        known &= valid[:, p[:, t]] & valid[:, q[:, t]]
    s += border[None, :] * outside[:, None]
    return np.where(known, s, -np.inf)


def _near_sources(region: RegionGraph, sources: np.ndarray, hops: int) -> np.ndarray:
    """(k,) sorted region cells within ``hops`` links of a source: all a hop may visit."""
    near = any_nonzero(sources)
    if hops == 1:
        rows = np.flatnonzero(near)
        lens = region.degree[rows]
        first = np.repeat(region.indptr[rows] - (np.cumsum(lens) - lens), lens)
        near[region.indices[first + np.arange(int(lens.sum()))]] = True
    else:
        for _ in range(hops):
            near |= (region.matrix @ near.astype(np.float64)) > 0
    return np.flatnonzero(near)


def _one_source_per_component(region: RegionGraph, sources: np.ndarray) -> np.ndarray:
    """Each connected piece of the region (e.g. each limb) gets one source per axis.

    A piece without a source gets it on its first cell; where pieces merged,
    the first source (lowest index) keeps the role.

    Args:
        region: the region's links.
        sources: (n, A) bool source flags.

    Returns:
        (n, A) bool, exactly one True per axis and component.
    """
    comp = region.component
    n_comp = int(comp.max()) + 1 if len(comp) else 0
    rows, cols = np.nonzero(sources)
    per = np.bincount(comp[rows] * sources.shape[1] + cols, minlength=n_comp * sources.shape[1])
    if (per == 1).all():
        return sources.copy()  # the usual case: every piece has one source per axis
    first_cell = np.full(n_comp, len(comp))
    np.minimum.at(first_cell, comp, np.arange(len(comp)))
    out = np.zeros_like(sources)
    for a in range(sources.shape[1]):
        holder = first_cell.copy()
        flagged = np.flatnonzero(sources[:, a])
        # the lowest flagged index per component wins; others lose the role
        chosen = np.full(n_comp, len(comp))
        np.minimum.at(chosen, comp[flagged], flagged)
        has = chosen < len(comp)
        holder[has] = chosen[has]
        out[holder, a] = True
    return out


def _hop_sources(region: RegionGraph, sources: np.ndarray, scores: np.ndarray,
                 hops: int) -> None:
    """Move each source (in place) up to ``hops`` links towards higher score.

    Sources move in axis order; a source never steps onto a cell holding
    another source, which is what splits sources that start together.
    """
    occupied = any_nonzero(sources)
    indptr, indices = region.indptr, region.indices
    # (axis, cell) of every source, by axis then cell, as the loops over them run
    axis_of, start_of = np.nonzero(sources.T)
    for a, start in zip(axis_of.tolist(), start_of.tolist(), strict=True):
        s = start
        for _ in range(hops):
            nb = indices[indptr[s]:indptr[s + 1]]
            nb = nb[~occupied[nb]]
            if not len(nb):
                break
            column = scores[nb, a]
            k = int(column.argmax())
            if column[k] <= scores[s, a]:
                break
            s = int(nb[k])
        if s != start:
            sources[start, a] = False
            sources[s, a] = True
            occupied[start] = sources[start].any()
            occupied[s] = True


def needed(genome: Any, module: str, recording: bool = False) -> bool:
    """Whether anything reads a module's gradients (see ``GradientParams.compute``)."""
    params = genome.modules[module].behaviours.gradients
    if params is None:
        return False
    if params.compute == "always" or params.g_max is not None or recording:
        return True
    if getattr(genome.modules[module].behaviours, "grn", None) is not None:
        return True
    names = {axis_name(genome, module, a.source) for a in axes_of(genome, module)}
    return any(getattr(m.division, "column", None) in names for m in genome.modules.values())


def quorum_stop(g: np.ndarray, stopped: np.ndarray, params: GradientParams) -> np.ndarray:
    """(n,) bool: the region's cells stopped after this step (quorum sensing).

    Args:
        g: (n, A) counters (UNREACHED where unknown).
        stopped: (n,) bool, stopped before this step.
        params: the module's gradient parameters (``g_max`` set).
    """
    reached = any_nonzero((g >= params.g_max) & (g < UNREACHED))
    return reached if params.quorum == "reversible" else stopped | reached


@hookimpl
def compute_signals(ctx) -> None:
    genome = ctx.genome
    recording = ctx.recording
    for m, module in enumerate(genome.module_names):
        params = ctx.module_params[m]
        if params is None:
            continue
        plan = ctx.memo.get(("gradients plan", m, recording))
        if plan is None:
            axes = axes_of(genome, module)
            names = [axis_name(genome, module, a.source) for a in axes]
            plan = ctx.memo[("gradients plan", m, recording)] = (
                needed(genome, module, recording), axes, names,
                [a.source for a in axes], [source_column(n) for n in names])
        wanted, axes, names, letters, src_names = plan
        if not wanted:
            continue
        if ctx.graph.compiled:
            _compiled_signals(ctx, m, params, axes, names, letters, src_names)
            continue
        outside = ctx.module != m
        g_cols = [ctx.column(n) for n in names]  # views, valid while no cell is born
        src_cols = [ctx.column(n) for n in src_names]
        for g_col, src_col in zip(g_cols, src_cols, strict=True):
            np.copyto(g_col, -1, where=outside)
            np.copyto(src_col, False, where=outside)
        if outside.all():
            continue  # no cells, no region
        region = region_graph(ctx, m, contact=params.links == "contact")
        cells = region.cells
        # (A, N) counters and source flags of every cell (−1 / False outside)
        g_all = np.array(g_cols)
        src_all = np.array(src_cols)
        stopped = ctx.column("stopped") if params.g_max is not None else None
        stop_in = stopped[cells] if stopped is not None else None
        # a module's step is a pure function of its links, counters, sources and
        # stops: when none changed since last step (a module that has stopped
        # growing and moving), last step's results are this step's
        # a module that has triggered its sub-modules keeps its sources where they
        # are: its positional information is determined (the triggered cells'
        # departure must not re-pattern it)
        frozen = (params.freeze_sources == "triggered" and ctx.has_column("triggered")
                  and bool(ctx.column("triggered")[cells].all()))
        bias = _parent_bias(ctx, m, cells, axes) if m and any(
            a.seek.parent for a in axes) else None
        memo: _StepMemo | None = ctx.memo.get(("gradients", m))
        if (memo is not None and bias is None and memo.frozen == frozen
                and _same_region(memo.region, region) and np.array_equal(memo.g_in, g_all)
                and np.array_equal(memo.sources_in, src_all) and _same(memo.stop_in, stop_in)):
            memo.region = region  # equal: compare by identity from now on
            if memo.fixed:
                continue  # a fixed point: the columns hold the results already
            g_out, sources, stop_out = memo.g_out, memo.sources_out, memo.stop_out
        else:
            g_in = np.ascontiguousarray(g_all[:, cells].T)
            src_in = np.ascontiguousarray(src_all[:, cells].T)
            g_out, sources, stop_out = counter_step(region, g_in, src_in, stop_in, axes,
                                                    letters, params, move_sources=not frozen,
                                                    bias=bias)
            fixed = (np.array_equal(g_out, g_in) and np.array_equal(sources, src_in)
                     and _same(stop_out, stop_in))
            ctx.memo[("gradients", m)] = _StepMemo(region, g_all, src_all, stop_in, g_out,
                                                   sources, stop_out, fixed, frozen)
        for a, (g_col, src_col) in enumerate(zip(g_cols, src_cols, strict=True)):
            g_col[cells] = g_out[:, a]
            src_col[cells] = sources[:, a]
        if stopped is not None:
            stopped[cells] = stop_out


@dataclass
class _StepMemo:
    """Last step of one module's counters: its inputs and results (a pure function).

    Attributes:
        region: the module's region graph. g_in, sources_in: (A, N) every cell's
            counters and source flags before the step. stop_in: (n,) the region
            cells' stop flags before it, or None. g_out, sources_out: (n, A), and
            stop_out: (n,) or None, the step's results. fixed: whether the
            results equal the inputs (a fixed point). frozen: whether the sources
            were held in place.
    """

    region: Any
    g_in: np.ndarray
    sources_in: np.ndarray
    stop_in: np.ndarray | None
    g_out: np.ndarray
    sources_out: np.ndarray
    stop_out: np.ndarray | None
    fixed: bool
    frozen: bool


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Equal arrays, or both None."""
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b))


def _parent_bias(ctx, m: int, cells: np.ndarray, axes: list[Axis]) -> np.ndarray:
    """(n, A) ``Seek.parent`` score term of module ``m``'s region cells for each axis."""
    genome = ctx.genome
    root = genome.module_names[0]
    module = ctx.module
    i, j = ctx.links[:, 0], ctx.links[:, 1]
    local = np.full(ctx.n_cells, -1, dtype=np.int64)
    local[cells] = np.arange(len(cells))
    bias = np.zeros((len(cells), len(axes)))
    for a, axis in enumerate(axes):
        if not axis.seek.parent:
            continue
        counters = [ctx.column(axis_name(genome, root, letter)) for letter in axis.seek.parent]
        valid = (module == 0) & np.all(np.stack(counters) >= 0, axis=0)
        value = cast(np.ndarray, sum(w * c.astype(np.float64) for w, c in zip(
            axis.seek.parent.values(), counters, strict=True)))
        ends = np.concatenate([local[i[(local[i] >= 0) & valid[j]]],
                               local[j[(local[j] >= 0) & valid[i]]]])
        vals = np.concatenate([value[j[(local[i] >= 0) & valid[j]]],
                               value[i[(local[j] >= 0) & valid[i]]]])
        total = np.bincount(ends, vals, minlength=len(cells))
        count = np.bincount(ends, minlength=len(cells))
        touching = count > 0
        if touching.any():
            mean = total[touching] / count[touching]
            bias[:, a] = mean.min()
            bias[touching, a] = mean
    return bias


def _same_region(a: RegionGraph, b: RegionGraph) -> bool:
    return a is b or (np.array_equal(a.cells, b.cells) and np.array_equal(a.indptr, b.indptr)
                      and np.array_equal(a.indices, b.indices)
                      and np.array_equal(a.outside, b.outside))


def counter_step(region: RegionGraph, g_in: np.ndarray, src_in: np.ndarray,
                 stop_in: np.ndarray | None, axes: list[Axis], letters: list[str],
                 params: GradientParams, move_sources: bool = True,
                 bias: np.ndarray | None = None,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """One step of a module's counters, sources and quorum stop.

    Args:
        region: the region's links.
        g_in: (n, A) counters (−1 where unreached). src_in: (n, A) source flags.
        stop_in: (n,) stopped flags, or None without ``g_max``.
        move_sources: False keeps the sources where they are.
        bias: (n, A) added to the sources' seek scores (see ``Seek.parent``).

    Returns:
        (n, A) new counters (−1 where unreached), (n, A) sources, (n,) stops or None.
    """
    g = g_in.astype(np.int64)
    g[g < 0] = UNREACHED
    sources = _one_source_per_component(region, src_in)
    g = relax(region, g, sources, params.hops_per_step)
    if params.source_hops_per_step and move_sources:
        hops = params.source_hops_per_step
        rows = _near_sources(region, sources, hops)
        scores = np.full(sources.shape, -np.inf)   # only cells a hop may visit
        scores[rows] = _scores(axes, letters, g, region, params.equator_weight, rows)
        if bias is not None:
            scores[rows] += bias[rows]
        _hop_sources(region, sources, scores, hops)
    stop_out = None if stop_in is None else quorum_stop(g, stop_in, params)
    return np.where(g < UNREACHED, g, -1), sources, stop_out


def _compiled_signals(ctx, m: int, params: GradientParams, axes: list[Axis],
                      names: list[str], letters: list[str], src_names: list[str]) -> None:
    """Module ``m``'s step of :func:`compute_signals` in compiled loops
    (:func:`morphogen.kernels.step_columns`), the values of :func:`counter_step`.

    A pure function of the region, the rule and the columns: where the last
    step of this region and rule changed nothing, the compiled call compares its
    inputs with that step's and, equal, does not step again.
    """
    module = ctx.module
    g_cols = tuple(ctx.column(n) for n in names)
    src_cols = tuple(ctx.column(n) for n in src_names)
    if not kernels.clear_outside(module, m, g_cols, src_cols):
        return  # no cells, no region
    region = region_graph(ctx, m, contact=params.links == "contact")
    cells = region.cells
    frozen = (params.freeze_sources == "triggered" and ctx.has_column("triggered")
              and all_true(ctx.column("triggered")[cells]))
    bias = _parent_bias(ctx, m, cells, axes) if m and any(
        a.seek.parent for a in axes) else None
    stopped = ctx.column("stopped") if params.g_max is not None else None
    rule = ctx.memo.get(("hop rule", m, frozen))
    if rule is None:  # a function of the module's parameters: once per run
        rule = ctx.memo[("hop rule", m, frozen)] = module_rule(params, axes, letters,
                                                             move_sources=not frozen)
    fixed = ctx.memo.get(("fixed point", m))
    if fixed is None or fixed[0] is not region or fixed[1] is not rule:
        fixed = ctx.memo[("fixed point", m)] = (region, rule,
                                                kernels.FixedPoint(len(cells), len(names)))
    kernels.step_columns(cells, region_arrays(region), g_cols, src_cols, stopped, bias, rule,
                         fixed[2])


def region_arrays(region: RegionGraph) -> tuple[np.ndarray, ...]:
    """The region as the compiled loops take it: ``indptr, indices, component, outside``."""
    return region.indptr, region.indices, region.component, region.outside


def module_rule(params: GradientParams, axes: list[Axis], letters: list[str],
          move_sources: bool) -> tuple:
    """:func:`morphogen.kernels.hop_rule` of a module's parameters."""
    return kernels.hop_rule(
        -1 if params.hops_per_step == "full" else params.hops_per_step,
        params.source_hops_per_step if move_sources else 0,
        _score_plan(axes, tuple(letters)), params.equator_weight, params.g_max,
        params.quorum == "reversible")


@hookimpl
def compute_fields(ctx) -> None:
    """Stopped cells (quorum reached) may not divide."""
    stopped = ctx.column("stopped")
    if any_true(stopped):
        ctx.column("can_divide")[stopped] = False


def concentration(counters: np.ndarray, kappa: float) -> np.ndarray:
    """c = exp(−κ g) for reached cells, 0 where g = −1."""
    return np.where(counters >= 0, np.exp(-kappa * np.maximum(counters, 0)), 0.0)


def equator(ctx, a: str, b: str, width: int = 1) -> np.ndarray:
    """(N,) bool: cells on the equator of axes ``a`` and ``b``, |g_a − g_b| ≤ width."""
    ga, gb = ctx.column(a), ctx.column(b)
    return (ga >= 0) & (gb >= 0) & (np.abs(ga.astype(np.int64) - gb) <= width)
