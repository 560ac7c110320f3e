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
from morphogen.plugins.division_fields import TipDivision
from scipy.sparse.csgraph import connected_components

from morphogen import Behaviour, hookimpl, kernels
from morphogen.ordered import row_dots, squared_norms
from morphogen.rows import any_nonzero, any_true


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
        if not isinstance(field, TipDivision):
            continue
        region = module == index
        if not any_true(can_divide[region]):   # no cell left to choose from (or none at all)
            continue
        pieces, inner = _region_links(ctx, index, region)
        polarity = field.polarity
        leading = polarity is not None and polarity.leading
        if leading and ctx.graph.compiled:
            tip = kernels.leading_tip(ctx.positions, inner, region, ctx.column("polarity"),
                                      ctx.column(field.column), field.width, polarity.radius,
                                      pieces, AHEAD_COS)
        elif leading:
            tip = leading_tip(ctx.positions, inner, region, ctx.column("polarity"),
                              ctx.column(field.column), field.width, polarity.radius, pieces)
        else:
            tip = tip_cells(ctx.column(field.column), region, field.width, pieces)
        can_divide &= ~region | tip


def _region_links(ctx, index: int, region: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) piece labels and (E_r, 2) links inside module ``index``'s region (memoised per
    graph and module assignment)."""
    key = (index, hash(ctx.module.tobytes()))
    memo = ctx.graph.memo("meristem")
    found = memo.get(key)
    if found is None:
        links = ctx.links
        inner = links[region[links[:, 0]] & region[links[:, 1]]]
        found = memo[key] = (region_pieces(inner, region, ctx.n_cells), inner)
    return found


def region_pieces(links: np.ndarray, region: np.ndarray, n: int) -> np.ndarray:
    """(N,) connected-piece label of every cell over the links inside ``region``, numbered
    by each piece's lowest cell (compiled where the loops run: the same labels)."""
    if kernels.enabled(n):
        return kernels.region_pieces(links, region, n)
    i, j = links[:, 0], links[:, 1]
    inside = region[i] & region[j]
    adjacency = sp.csr_matrix((np.ones(int(inside.sum())), (i[inside], j[inside])),
                              shape=(n, n))
    return connected_components(adjacency, directed=False)[1]


def widen(tip: np.ndarray, links: np.ndarray, region: np.ndarray, radius: int) -> np.ndarray:
    """(N,) bool: ``tip`` grown by ``radius`` hops over the links inside ``region``."""
    i, j = links[:, 0], links[:, 1]
    inside = region[i] & region[j]
    i, j = i[inside], j[inside]
    out = tip.copy()
    for _ in range(radius):
        grown = out.copy()
        grown[j[out[i]]] = True
        grown[i[out[j]]] = True
        out = grown
    return out


def tip_cells(counter: np.ndarray, region: np.ndarray, width: int,
              piece: np.ndarray) -> np.ndarray:
    """(N,) bool: the apical meristem of a region.

    Region cells whose counter is no more than ``width`` below the largest
    counter of their connected piece of the region, so that every separate
    piece (each limb) has its own tip.

    Args:
        counter: (N,) int counter (−1 where unreached).
        region: (N,) bool, the module's cells.
        width: allowed shortfall below the piece's top.
        piece: (N,) connected-piece labels (see :func:`region_pieces`).
    """
    values = np.where(region & (counter >= 0), counter, -1).astype(np.int64)
    top = np.full(piece.max() + 1, -1, dtype=np.int64)
    np.maximum.at(top, piece, values)
    return (values >= 0) & (values >= top[piece] - width)


#: cos of the cone (60 degrees) around a cell's polarity in which a linked cell is "ahead".
AHEAD_COS = 0.5


def leading_tip(positions: np.ndarray, links: np.ndarray, region: np.ndarray,
                polarity: np.ndarray, counter: np.ndarray, width: int, radius: int,
                piece: np.ndarray) -> np.ndarray:
    """(N,) bool: the tip on the leading face of each piece of a region.

    The leading face: region cells with a polarity and no linked region cell
    ahead of them (the unit vector to it within 60 degrees of the polarity).
    On it, the cells within ``width`` of their piece's largest ``counter``,
    widened by ``radius`` hops over the face.

    Args:
        positions: (N, dim). links: (E, 2). region: (N,) bool.
        polarity: (N, dim) unit polarity (zero rows: none).
        counter: (N,) int counter (−1 where unreached), e.g. a limb's ``limb.S``.
        width, radius: see :class:`morphogen.plugins.division_fields.TipDivision`.
        piece: (N,) connected-piece labels of the region.
    """
    i, j = links[:, 0], links[:, 1]
    inside = region[i] & region[j]
    i, j = i[inside], j[inside]
    d = positions.take(j, axis=0) - positions.take(i, axis=0)
    ahead = AHEAD_COS * (np.sqrt(squared_norms(d)) + 1e-12)
    blocked = np.zeros(len(region), dtype=bool)
    blocked[i[row_dots(d, polarity.take(i, axis=0)) > ahead]] = True
    blocked[j[row_dots(-d, polarity.take(j, axis=0)) > ahead]] = True
    face = region & any_nonzero(polarity) & ~blocked
    return widen(tip_cells(counter, face, width, piece), np.stack([i, j], axis=1), face, radius)
