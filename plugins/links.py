"""Neighbour links: Delaunay triangulation with cut-off d, rebuilt on need.

The graph is rebuilt when cells were born since the last build, when the
number of cells changed, or when some cell moved farther than
``numerics.skin`` from where it was at the last build; otherwise the links
are kept. The cut-off of a link between modules a and b is the mean of
their d.
"""

from __future__ import annotations

import numpy as np

from morphogen import Behaviour, hookimpl
from morphogen.neighbors import LinkGraph, build_graph, mean_table


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="links", scope="genome", default=True,
                     description="Delaunay neighbour links with cut-off d, rebuilt when cells "
                     "are born or move beyond the skin distance.")


def _cutoff(ctx) -> float | np.ndarray:
    d = ctx.sa["d"]
    return float(d[0]) if len(d) == 1 else mean_table(d)


@hookimpl
def update_links(ctx) -> LinkGraph | None:
    graph = ctx.graph
    x = ctx.positions
    skin = ctx.genome.numerics.skin
    if (graph is None or ctx.born or graph.n_cells != ctx.n_cells or skin == 0
            or graph.max_displacement(x) > skin):
        return build_graph(x, _cutoff(ctx), ctx.module, ctx.step)
    return None
