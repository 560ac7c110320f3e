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
stops dividing for good; its stop signal spreads ``stop_hops`` links per step
over the region (0 by default: each cell stops on its own counters, which
measured the most reproducible final size; see the README table).

Axis names end in the source letter; the root module's axes are bare
(``W``), a sub-module's are prefixed (``limb.S``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from pydantic import Field, model_validator
from scipy.sparse.csgraph import connected_components, shortest_path

from morphogen import Behaviour, Column, hookimpl
from morphogen.genome import StrictModel
from morphogen.neighbors import mean_table, pair_values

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
    stop_hops: int | Literal["full"] = Field(
        default=0, description="Hops the stop signal travels per step over the region; 0: "
        "only the cells that reach g_max stop (measured the most reproducible size).")
    compute: Literal["auto", "always"] = Field(
        default="auto", description="'auto': compute the module's counters only when "
        "something reads them (its GRN, g_max, a division field naming one of its axes, or "
        "a run recording); 'always': every step (e.g. to look at them).")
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
        where = f"modules.{module}.behaviours.gradients.axes"
        if len(set(letters)) != len(letters):
            problems.append(f"{where}: two axes share a source name ({', '.join(letters)})")
        for i, axis in enumerate(axes):
            named = [*axis.seek.far_from, *(x for pair in axis.seek.equator for x in pair)]
            for other in named:
                if other not in letters:
                    problems.append(f"{where}.{i}.seek: {other!r} is not an axis of module "
                                    f"{module} (axes: {', '.join(letters)})")
    return problems or None


@dataclass
class RegionGraph:
    """Links inside one module's region, as CSR adjacency over region-local indices."""

    cells: np.ndarray      # (n,) global indices of the region's cells
    indptr: np.ndarray     # (n + 1,)
    indices: np.ndarray    # (nnz,) local neighbour indices
    degree: np.ndarray     # (n,)
    outside: np.ndarray    # (n,) links leaving the region per cell
    matrix: sp.csr_matrix  # (n, n) adjacency
    component: np.ndarray  # (n,) connected component label per cell


def region_graph(ctx, module_index: int, contact: bool = False) -> RegionGraph:
    """The links inside a module's region, memoised per graph, step and modules.

    Args:
        ctx: the stage context.
        module_index: the module.
        contact: keep only links no longer than r_0 (cells in contact).
    """
    graph = ctx.graph
    touching = _contacts(ctx) if contact else None
    key = ("region", module_index, hash(ctx.module.tobytes()),
           None if touching is None else hash(touching.tobytes()))
    cached = graph.cache.get(key)
    if cached is not None:
        return cached
    inside = ctx.module == module_index
    cells = np.flatnonzero(inside)
    local = np.full(ctx.n_cells, -1, dtype=np.int64)
    local[cells] = np.arange(len(cells))
    i, j = graph.links[:, 0], graph.links[:, 1]
    both = inside[i] & inside[j]
    if touching is not None:
        both &= touching
    li, lj = local[i[both]], local[j[both]]
    n = len(cells)
    matrix = sp.csr_matrix((np.ones(2 * len(li)), (np.concatenate([li, lj]),
                                                   np.concatenate([lj, li]))), shape=(n, n))
    matrix.sort_indices()
    leaving = inside[i] ^ inside[j]
    outside = (np.bincount(i[leaving & inside[i]], minlength=ctx.n_cells)
               + np.bincount(j[leaving & inside[j]], minlength=ctx.n_cells))[cells]
    _, component = connected_components(matrix, directed=False)
    region = RegionGraph(cells, matrix.indptr, matrix.indices, np.diff(matrix.indptr),
                         outside, matrix, component)
    graph.cache[key] = region
    return region


def _contacts(ctx) -> np.ndarray:
    """(E,) bool: links no longer than their r_0 at the current positions (once per step)."""
    graph = ctx.graph
    key = ("contacts", ctx.step)
    found = graph.cache.get(key)
    if found is None:
        for old in [k for k in graph.cache if isinstance(k, tuple) and k[:1] == ("contacts",)]:
            del graph.cache[old]
        v = graph.vectors(ctx.positions)
        r_0 = pair_values(graph, ctx.module, mean_table(ctx.sa["r_0"]), "r_0")
        found = graph.cache[key] = np.einsum("ij,ij->i", v, v) <= np.square(r_0)
    return found


def neighbour_min(region: RegionGraph, values: np.ndarray) -> np.ndarray:
    """(n, A) smallest value over each cell's region neighbours (UNREACHED if none)."""
    n = len(region.cells)
    out = np.full(values.shape, UNREACHED, dtype=values.dtype)
    if not len(region.indices):
        return out
    gathered = values[region.indices]
    starts = np.minimum(region.indptr[:-1], len(region.indices) - 1)
    reduced = np.minimum.reduceat(gathered, starts, axis=0)
    has = region.degree > 0
    out[has] = reduced[has]
    return out[:n]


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


def spread(region: RegionGraph, flags: np.ndarray, hops: int | str) -> np.ndarray:
    """(n,) bool: ``flags`` spread over the region by ``hops`` links (or fully)."""
    if not flags.any():
        return flags
    if hops == "full":
        return np.isin(region.component, np.unique(region.component[flags]))
    out = flags.copy()
    for _ in range(int(hops)):
        nb = region.matrix @ out.astype(np.float64)
        out |= nb > 0
    return out


def _scores(axes: list[Axis], letters: list[str], g: np.ndarray, region: RegionGraph,
            equator_weight: float) -> np.ndarray:
    """(n, A) seek score of every region cell for every axis' source (−inf if unknown)."""
    valid = g < UNREACHED
    gf = np.where(valid, g, 0).astype(np.float64)
    scores = np.zeros(g.shape, dtype=np.float64)
    for a, axis in enumerate(axes):
        s = np.zeros(len(g))
        known = np.ones(len(g), dtype=bool)
        for other in axis.seek.far_from:
            b = letters.index(other)
            s += gf[:, b]
            known &= valid[:, b]
        for p, q in axis.seek.equator:
            ip, iq = letters.index(p), letters.index(q)
            s -= equator_weight * np.maximum(np.abs(gf[:, ip] - gf[:, iq]) - 1, 0)
            known &= valid[:, ip] & valid[:, iq]
        s += axis.seek.border * region.outside
        scores[:, a] = np.where(known, s, -np.inf)
    return scores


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
    occupied: np.ndarray = np.asarray(sources.any(axis=1))
    for a in range(sources.shape[1]):
        for start in np.flatnonzero(sources[:, a]):
            s = int(start)
            for _ in range(hops):
                nb = region.indices[region.indptr[s]:region.indptr[s + 1]]
                nb = nb[~occupied[nb]]
                if not len(nb):
                    break
                best = int(nb[np.argmax(scores[nb, a])])
                if scores[best, a] <= scores[s, a]:
                    break
                s = best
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


@hookimpl
def compute_signals(ctx) -> None:
    genome = ctx.genome
    recording = ctx.recording
    for m, module in enumerate(genome.module_names):
        params = ctx.module_params[m]
        if params is None or not needed(genome, module, recording):
            continue
        axes = axes_of(genome, module)
        names = [axis_name(genome, module, a.source) for a in axes]
        letters = [a.source for a in axes]
        region = region_graph(ctx, m, contact=params.links == "contact")
        cells = region.cells
        outside = ctx.module != m
        for name in names:
            ctx.column(name)[outside] = -1
            ctx.column(source_column(name))[outside] = False
        if not len(cells):
            continue
        g = np.stack([ctx.column(n)[cells] for n in names], axis=1).astype(np.int64)
        g[g < 0] = UNREACHED
        sources = _one_source_per_component(
            region, np.stack([ctx.column(source_column(n))[cells] for n in names], axis=1))
        g = relax(region, g, sources, params.hops_per_step)
        if params.source_hops_per_step:
            scores = _scores(axes, letters, g, region, params.equator_weight)
            _hop_sources(region, sources, scores, params.source_hops_per_step)
        for a, name in enumerate(names):
            ctx.column(name)[cells] = np.where(g[:, a] < UNREACHED, g[:, a], -1)
            ctx.column(source_column(name))[cells] = sources[:, a]
        if params.g_max is not None:
            stopped = ctx.column("stopped")
            reached = ((g >= params.g_max) & (g < UNREACHED)).any(axis=1)
            local = stopped[cells] | reached
            hops = params.stop_hops
            stopped[cells] = spread(region, local, hops) if hops != 0 else local


@hookimpl
def compute_fields(ctx) -> None:
    """Stopped cells (quorum reached) may not divide."""
    stopped = ctx.column("stopped")
    if stopped.any():
        ctx.column("can_divide")[stopped] = False


def concentration(counters: np.ndarray, kappa: float) -> np.ndarray:
    """c = exp(−κ g) for reached cells, 0 where g = −1."""
    return np.where(counters >= 0, np.exp(-kappa * np.maximum(counters, 0)), 0.0)


def equator(ctx, a: str, b: str, width: int = 1) -> np.ndarray:
    """(N,) bool: cells on the equator of axes ``a`` and ``b``, |g_a − g_b| ≤ width."""
    ga, gb = ctx.column(a), ctx.column(b)
    return (ga >= 0) & (gb >= 0) & (np.abs(ga.astype(np.int64) - gb) <= width)
