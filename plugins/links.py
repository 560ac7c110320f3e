"""Neighbour links: Delaunay triangulation with cut-off d, rebuilt on need.

The graph is rebuilt when cells were born since the last build, when the
number of cells changed, or when some cell moved farther than
``numerics.skin`` since the last build, relative to the mean displacement of
all cells; otherwise the links are kept. Measuring displacements relative to
their mean ignores drift: the Delaunay triangulation and the cut-off depend
only on relative positions, so moving the whole embryo rebuilds nothing,
while no two cells' separation changes by more than twice the skin between
builds (as with absolute displacements). The cut-off of a link between modules
a and b is the mean of their d.

Criteria measured on the jittered-lattice scene of ``tools/bench_sa.py`` at
10^4 cells (largest and mean position difference after 300 steps from
rebuilding every step, in r_e): skin 0.05, 69 rebuilds: 0 (identical); 0.1,
23 rebuilds, and 0.2, 6 rebuilds: 6.5e-3 and 6e-5; 0.25, 4 rebuilds: 1.5e-2
and 9e-5; 0.3, 3 rebuilds: 4.4e-3 and 7e-5; 0.4, 2 rebuilds: 0.29 and 8e-3.
The differences appear to come from a few discrete events (a link present in one
run and not the other), not from a steady drift. The scene does not drift, so
the relative measure rebuilds there exactly when the absolute one did. A
criterion on link vectors (rebuild when some x_j − x_i changed by more than a
threshold) was no better: link vectors change about 1.5 times faster than
the largest displacement grows, so it needed a threshold of 0.3 for the same
6 rebuilds and accuracy, and 0.4 was 0.12 off with 3.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from morphogen import Behaviour, hookimpl
from morphogen.neighbors import LinkGraph, build_graph, mean_table
from morphogen.strict import StrictModel


class LinksParams(StrictModel):
    """How the neighbour links are triangulated."""

    backend: Literal["auto", "qhull", "tetgen"] = Field(
        default="auto",
        description="Delaunay backend: qhull (the reference), tetgen (3D, 3-5x faster, "
        "the optional extra morphogen[fast]) or auto (tetgen for 3D when installed). Both "
        "give the same links, so embryos do not depend on the choice.")
    births: Literal["rebuild", "insert"] = Field(
        default="rebuild",
        description="After divisions: rebuild the whole triangulation (exact), or insert "
        "the daughters by re-triangulating the mothers' neighbourhood only (faster from a "
        "few thousand cells; the links may differ slightly from a full build: see "
        "morphogen/births.py).")
    insert_rings: int = Field(default=2, ge=1, le=6, description="births insert: link rings "
                              "around each mother that are re-triangulated.")


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="links", scope="genome", default=True, params=LinksParams,
                     description="Delaunay neighbour links with cut-off d, rebuilt when cells "
                     "are born or move beyond the skin distance.")


@hookimpl
def check_genome(genome) -> list[str] | None:
    params = getattr(genome.development.behaviours, "links", None)
    if params is None or params.backend == "auto":
        return None
    from morphogen.delaunay import resolve

    try:
        resolve(params.backend, genome.dimensions)
    except ValueError as exc:
        return [f"development.behaviours.links.backend: {exc}"]
    return None


def link_cutoff(ctx) -> float | np.ndarray:
    d = ctx.sa["d"]
    return float(d[0]) if len(d) == 1 else mean_table(d)


@hookimpl
def update_links(ctx) -> LinkGraph | None:
    graph = ctx.graph
    x = ctx.positions
    skin = ctx.genome.development.numerics.skin
    if (graph is None or ctx.born or graph.n_cells != ctx.n_cells or skin == 0
            or graph.max_displacement(x, relative=True) > skin):
        inserted = _insert(ctx, graph, x, skin) if ctx.params.births == "insert" else None
        new = inserted or build_graph(x, link_cutoff(ctx), ctx.module, ctx.step,
                                      ctx.params.backend)
        if ctx.params.births == "insert":  # what the next insertion checks its cut-offs by
            new.memo("links")["module"] = ctx.module.copy()
        return new
    return None


def _insert(ctx, graph: LinkGraph | None, x: np.ndarray, skin: float) -> LinkGraph | None:
    """The graph with this step's daughters inserted locally, or None (rebuild instead)."""
    from morphogen.births import insert_births

    if graph is None or skin == 0 or ctx.n_cells <= graph.n_cells:
        return None
    n_old = graph.n_cells
    module = ctx.module
    built_with = graph.memo("links").get("module")
    if built_with is None or not np.array_equal(built_with, module[:n_old]):
        return None  # modules switched (a trigger): every cut-off may have changed
    ids = ctx.column("id")
    mothers = np.searchsorted(ids[:n_old], ctx.column("parent")[n_old:])
    if np.any(mothers >= n_old) or np.any(ids[mothers] != ctx.column("parent")[n_old:]):
        return None
    others = np.ones(n_old, dtype=bool)
    others[mothers] = False  # the mothers moved δ/2 and are re-triangulated anyway
    if not others.any() or graph.max_displacement(x[:n_old], relative=True,
                                                  cells=others) > skin:
        return None
    return insert_births(graph, x, mothers, link_cutoff(ctx), module, ctx.step,
                         ctx.params.backend, rings=ctx.params.insert_rings)
