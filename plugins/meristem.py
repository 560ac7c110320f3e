"""The tip division field (apical meristem), as its own field plugin.

Only the cells whose counter is within ``width`` of the largest value in
their connected piece of the module's region may divide, so that every
separate piece (each limb) grows from its own tip; the division plugin then
divides them along the counter's gradient. The plugin is part of a run only
when some module's division field is ``tip``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from morphogen import Behaviour, hookimpl
from morphogen.genome import TipDivision


def _has_tip_field(genome) -> bool:
    return any(isinstance(m.division, TipDivision) for m in genome.modules.values())


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="meristem", scope="genome", default=True, needed=_has_tip_field,
                     description="Tip division field: only the apical meristem of each piece "
                     "of a module divides (on when a module's division field is 'tip').")


@hookimpl
def compute_fields(ctx) -> None:
    module = ctx.module
    can_divide = ctx.column("can_divide")
    for index, field in enumerate(m.division for m in ctx.genome.modules.values()):
        if isinstance(field, TipDivision) and (module == index).any():
            can_divide &= (module != index) | tip_cells(ctx.links, ctx.column(field.column),
                                                        module == index, field.width)


def tip_cells(links: np.ndarray, counter: np.ndarray, region: np.ndarray, width: int) -> np.ndarray:
    """(N,) bool: the apical meristem of a region.

    Region cells whose counter is no more than ``width`` below the largest
    counter of their connected piece of the region, so that every separate
    piece (each limb) has its own tip.
    """
    n = len(counter)
    values = np.where(region & (counter >= 0), counter, -1).astype(np.int64)
    i, j = links[:, 0], links[:, 1]
    inside = region[i] & region[j]
    adjacency = sp.csr_matrix((np.ones(int(inside.sum())), (i[inside], j[inside])),
                              shape=(n, n))
    _, piece = connected_components(adjacency, directed=False)
    top = np.full(piece.max() + 1, -1, dtype=np.int64)
    np.maximum.at(top, piece, values)
    return (values >= 0) & (values >= top[piece] - width)
