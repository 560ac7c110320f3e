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

Criteria measured on the jittered-lattice scenes of ``tools/bench_sa.py``
(positions after 300 steps at 10^4 cells against rebuilding every step):
skin 0.2 rebuilt 6 times with at most 6.5e-3 r_e difference (mean 6e-5); the
largest link-vector change since the build reaches the skin about 1.5 times
sooner than the largest cell displacement does, so a link criterion at equal
accuracy needs a larger threshold and rebuilt as often (6 times at 0.3, and
0.12 r_e off at 0.4); skin 0.4 drifted 0.29 r_e off with 2 rebuilds.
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
            or graph.max_displacement(x, relative=True) > skin):
        return build_graph(x, _cutoff(ctx), ctx.module, ctx.step)
    return None
