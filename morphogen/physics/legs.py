"""The legs of a body: which cells and muscle groups make up each one.

A leg is a connected piece of cells outside the root module (over links
within one module) that moves a muscle group. Controllers read their sensors
and drive their muscles leg by leg (:mod:`morphogen.physics.controller`): no
leg reads another's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from morphogen.physics.body import PhysicalBody


@dataclass
class Legs:
    """Which cells and muscle groups make up each leg.

    Attributes:
        cell_leg: (N,) int64 leg of every body cell, −1 outside the legs.
        group_leg: (G,) int64 leg of every muscle group, −1 for a group in
            the root module.
        stroke_centre: (L,) centre of each leg's power stroke, fraction of
            the period in [0, 1).
        period: (L,) the period of each leg's rear group, s.
        side: (L,) the side of the body each leg grew on: +1 where its cells' centre
            lies on the +y side of the body's centre (the body's frame: +y its
            lateral W-E axis), −1 on the other, 0 on the mid-plane.
    """

    cell_leg: np.ndarray
    group_leg: np.ndarray
    stroke_centre: np.ndarray
    period: np.ndarray
    side: np.ndarray

    @property
    def count(self) -> int:
        """Number of legs L (limbs with muscles)."""
        return len(self.stroke_centre)


def find_legs(body: PhysicalBody) -> Legs:
    """The legs of ``body``: connected pieces of cells outside the root module
    (over links within one module) that move a muscle group. A group goes with
    the piece holding most of its cells or, when it lies wholly in the root
    (the body's flesh at a hip, ``structure.muscle_cells``), with the piece
    nearest its cells' centre. A leg's retractor is its muscle group lying
    farthest back (smallest mean x, the body's frame: +x ahead); its power
    stroke is that group's on-window; its side, the sign of its cells' mean lateral
    offset (y) from the body's centre."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = body.n
    a, b = body.links[:, 0], body.links[:, 1]
    inside = (body.module[a] == body.module[b]) & (body.module[a] > 0)
    graph = coo_matrix((np.ones(int(inside.sum())), (a[inside], b[inside])), shape=(n, n))
    piece = connected_components(graph, directed=False)[1]
    limb = body.module > 0
    groups = len(body.schedules)
    group_piece = np.full(groups, -1, np.int64)
    mean_x = np.full(groups, np.inf)
    for g in range(groups):
        cells = np.flatnonzero(body.muscle_group == g)
        if not len(cells):
            continue
        mean_x[g] = body.positions[cells, 0].mean()
        in_limb = cells[limb[cells]]
        if len(in_limb):  # a group shared by two pieces goes with the larger share
            group_piece[g] = np.bincount(piece[in_limb]).argmax()
        elif limb.any():
            centre = body.positions[cells].mean(axis=0)
            limb_cells = np.flatnonzero(limb)
            gap = np.einsum("ij,ij->i", body.positions[limb_cells] - centre,
                            body.positions[limb_cells] - centre)
            group_piece[g] = piece[limb_cells[np.argmin(gap)]]
    muscled = np.unique(group_piece[group_piece >= 0])
    leg_of_piece = np.full(piece.max() + 1, -1, np.int64)
    leg_of_piece[muscled] = np.arange(len(muscled))
    cell_leg = np.where(limb, leg_of_piece[piece], -1)
    group_leg = np.where(group_piece >= 0, leg_of_piece[np.maximum(group_piece, 0)], -1)
    centre = np.zeros(len(muscled))
    period = np.ones(len(muscled))
    for leg in range(len(muscled)):
        mine = np.flatnonzero(group_leg == leg)
        if not len(mine):  # its muscle reads another leg's clock: this one is unused
            continue
        rear = mine[np.argmin(mean_x[mine])]
        s = body.schedules[rear]
        centre[leg] = (s.phase + 0.5 * s.duty) % 1.0
        period[leg] = s.period
    lateral = body.positions[:, 1] - body.positions[:, 1].mean()
    side = np.array([np.sign(lateral[cell_leg == leg].mean()) if (cell_leg == leg).any()
                     else 0.0 for leg in range(len(muscled))])
    return Legs(cell_leg=cell_leg, group_leg=group_leg, stroke_centre=centre, period=period,
                side=side)
