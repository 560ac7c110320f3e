"""Local load feedback of the legs: each leg's own clock slows while its foot bears weight.

No central controller: every leg keeps its own clock τ (seconds) on which its
muscle groups' schedules are read (:meth:`MuscleSchedule.activation` at τ
instead of t). Without feedback τ = t for every leg (the open-loop gait).
With ``gain`` σ > 0 a leg's clock runs at

    dτ/dt = max(0, 1 − σ · n · cos(2π (τ/T − c)))

where n is the leg's normalised load (the floor's normal force on the leg,
divided by the body's weight shared equally among the legs), T the period
and c the centre of the leg's power stroke (the on-window of its rear muscle
group, the retractor), as a fraction of the period. A loaded leg lingers in
its power stroke and hurries through its swing, so that it is not lifted
while the body leans on it: the phase-resetting rule of load-sensitive
walking (Owaki et al., "Tegotae" control, 2013), read from local contact only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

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
    """

    cell_leg: np.ndarray
    group_leg: np.ndarray
    stroke_centre: np.ndarray
    period: np.ndarray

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
    stroke is that group's on-window."""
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
    return Legs(cell_leg=cell_leg, group_leg=group_leg, stroke_centre=centre, period=period)


def advance_clocks(clock: np.ndarray, load: np.ndarray, legs: Legs, gain: float,
                   dt: float) -> np.ndarray:
    """The legs' clocks after ``dt`` s (explicit Euler, one frame).

    Args:
        clock: (L,) each leg's clock τ, s.
        load: (L,) normalised loads n (1: an equal share of the body's weight).
        legs: from :func:`find_legs`.
        gain: σ, dimensionless (0: every clock runs at 1).
        dt: s.

    Returns:
        (L,) new clocks, s (never running backwards).
    """
    u = clock / legs.period - legs.stroke_centre
    rate = np.maximum(0.0, 1.0 - gain * load * np.cos(2.0 * np.pi * u))
    return clock + rate * dt


class MuscleDrive:
    """The rest lengths of the muscle springs, frame by frame.

    Each muscle group contracts on its :class:`MuscleSchedule`, read at the
    time t (the open-loop gait) or, with ``settings.load_feedback`` > 0, at its
    leg's own clock (:func:`advance_clocks`, fed by :meth:`sense`). The
    contraction's strength rises from 0 to 1 over ``settings.muscle_start``
    seconds after the gravity ramp (0: full from the start).

    Args:
        body: the body (its schedules and muscle groups).
        plan: its plan (springs, rest lengths, active cells, rigid bodies).
        settings: the physics settings.
        gravity: the scene's gravity, m/s² (a leg's equal share of the weight).
        enabled: False keeps every muscle at its rest length.
    """

    def __init__(self, body: PhysicalBody, plan: Any, settings: Any, gravity: float,
                 enabled: bool = True) -> None:
        self.schedules = body.schedules
        self.settings = settings
        self.muscle = plan.spring_group >= 0
        self.enabled = enabled and bool(self.muscle.any())
        self.group = plan.spring_group[self.muscle]
        self.amplitude = np.array([s.amplitude for s in body.schedules] or [0.0])
        self.rest0 = plan.rest
        self.gain = settings.load_feedback if self.enabled else 0.0
        self.legs = find_legs(body) if self.gain else None
        if self.legs is None or self.legs.count == 0:
            self.gain = 0.0
            return
        cell_leg = self.legs.cell_leg[plan.active]
        self.body_leg = np.array([cell_leg[rb.cells].max() for rb in plan.bodies], np.int64)
        self.on_leg = self.body_leg >= 0
        self.clock = np.zeros(self.legs.count)
        self.share = settings.cell_mass * len(plan.active) * gravity / self.legs.count

    def strength(self, t: float) -> float:
        """The gait's strength at ``t`` s, 0 to 1 (see the class docstring)."""
        s = self.settings
        if s.muscle_start <= 0:
            return 1.0
        u = min(max((t - s.gravity_ramp) / s.muscle_start, 0.0), 1.0)
        return float(0.5 - 0.5 * np.cos(np.pi * u))

    def set_rest(self, t: float, rest: np.ndarray) -> None:
        """Write the muscle springs' rest lengths at ``t`` s into ``rest`` (S,), m."""
        if not self.enabled:
            return
        ramp = self.settings.muscle_ramp
        if self.gain:
            legs = self.legs
            assert legs is not None  # found whenever gain > 0
            clocks = np.where(legs.group_leg >= 0, self.clock[legs.group_leg], t).tolist()
            act = np.array([s.activation(c, ramp)
                            for s, c in zip(self.schedules, clocks, strict=True)])
        else:
            act = np.array([s.activation(t, ramp) for s in self.schedules])
        g = self.group
        rest[self.muscle] = self.rest0[self.muscle] * (
            1.0 - self.strength(t) * self.amplitude[g] * act[g])

    def sense(self, ground_forces: np.ndarray, dt: float) -> None:
        """Advance the legs' clocks by one frame of ``dt`` s from the (B,) normal
        forces the ground exerts on the rigid bodies, N (no-op without feedback)."""
        if not self.gain:
            return
        legs = self.legs
        assert legs is not None  # found whenever gain > 0
        load = np.bincount(self.body_leg[self.on_leg], ground_forces[self.on_leg],
                           legs.count) / self.share
        self.clock = advance_clocks(self.clock, load, legs, self.gain, dt)

    @property
    def senses(self) -> bool:
        """Whether :meth:`sense` needs the ground forces (load feedback is on)."""
        return bool(self.gain)
