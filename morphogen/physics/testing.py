"""A synthetic quadruped for tests and benchmarks of the physical phase.

Cells sit on a cubic lattice (spacing 1, development units) and are linked to
every neighbour within 1.5 (faces and edges: up to 18 links a cell).

Layout (x ahead, z up): a box body of 12 x 6 x 4 cells (z = 8..11) on four
legs of 3 x 3 x 8 cells (z = 0..7) under its corners, splayed fore and aft:
576 cells.

* bone: a rod down the centre of each leg (z = 1..6) on a flat 3 x 3 foot
  (z = 0: a flat foot keeps a hinged leg from tipping); in the body an H of a
  girdle across the body (z = 8) over each pair of legs, a spine joining the
  girdles and a small cluster above the spine's middle: five bone components;
* joint: the three cells of each leg's top layer on the rod's y-line
  (z = 7); each leg is its own part (``module`` 1-4, the body 0), so its
  links to the girdle are the hip's joint links;
* hoof: the ring around the rod just above the foot (z = 1), stiff springs;
* muscle: two groups per leg, on the front face (x = rod + 1) and the back
  face (x = rod - 1) of the hip, from z = 5 (leg) to z = 9 (body): group
  ``2 * leg`` is the front (contracting swings the foot forward), ``2 * leg
  + 1`` the back (swings it backward). Legs: 0 left hind, 1 left fore,
  2 right hind, 3 right fore (left = -y).

The default gait (:func:`wave_gait`) swings the legs forward one at a time
while the other three grip the floor, then all four back muscles contract
together in a power stroke that pushes the body ahead.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from morphogen.physics.body import BONE, FLESH, HOOF, JOINT, MUSCLE, MuscleSchedule, PhysicalBody
from morphogen.physics.settings import PhysicsSettings

#: (x, y) of the bone rod of each leg: left hind, left fore, right hind, right fore.
LEGS = ((1, 1), (10, 1), (1, 4), (10, 4))
#: Order in which the legs swing forward (a lateral-sequence walk).
WALK_ORDER = (0, 1, 2, 3)


def materials(**changes: Any) -> PhysicsSettings:
    """The materials the synthetic quadruped is built for: heavier cells and softer
    springs than a grown creature's defaults, ball-jointed hips and plain hooves
    (``changes`` on top)."""
    return PhysicsSettings.model_validate({
        "joints": "spring", "substeps": 2, "cell_mass": 0.1, "flesh_stiffness": 600.0,
        "muscle_stiffness": 2500.0, "joint_stiffness": 20000.0, "horseshoe": 1.0, **changes})


def wave_gait(period: float = 1.2, amplitude: float = 0.4,
              power: float = 0.25) -> tuple[MuscleSchedule, ...]:
    """Schedules of the 8 muscle groups: a wave of swings, then one power stroke.

    Leg ``WALK_ORDER[k]`` contracts its front group from phase
    ``k * (1 - power) / 4`` until the power stroke at ``1 - power``, when all
    front groups relax and all back groups contract for ``power`` of the period.
    """
    swing = (1.0 - power) / 4
    out: list[MuscleSchedule] = [MuscleSchedule(period, 0.0, 0.0, 0.5)] * 8
    for k, leg in enumerate(WALK_ORDER):
        out[2 * leg] = MuscleSchedule(period, k * swing, amplitude, 1.0 - power - k * swing)
        out[2 * leg + 1] = MuscleSchedule(period, 1.0 - power, amplitude, power)
    return tuple(out)


def quadruped(schedules: tuple[MuscleSchedule, ...] | None = None,
              splay: float = 0.3) -> PhysicalBody:
    """The 576-cell quadruped described in the module docstring.

    Args:
        schedules: 8 muscle schedules (front/back of each leg); default
            :func:`wave_gait`.
        splay: the legs lean out fore and aft, their cells shifted by
            ``splay`` per layer below the body (links follow the unshifted
            lattice). Hinged legs under a rigid frame stand like an A-frame
            when splayed; upright they fold like a parallelogram.
    """
    cells: list[tuple[int, int, int]] = []
    tissue: list[int] = []
    group: list[int] = []
    part: list[int] = []
    legs_at: dict[tuple[int, int], tuple[int, int, int]] = {}
    for number, (xc, yc) in enumerate(LEGS):
        for x in range(xc - 1, xc + 2):
            for y in range(yc - 1, yc + 2):
                legs_at[(x, y)] = (number, xc, yc)
    body_bone = set()
    for xc in (1, 10):
        body_bone |= {(xc, y, 8) for y in range(6)}
    body_bone |= {(x, y, 8) for x in range(1, 11) for y in (2, 3)}
    body_bone |= {(x, y, 9) for x in (5, 6) for y in (2, 3)}
    for x in range(12):
        for y in range(6):
            for z in range(12):
                if z < 8 and (x, y) not in legs_at:
                    continue
                t, g = FLESH, -1
                leg = legs_at.get((x, y))
                if z < 8 and leg is not None:
                    _, xc, yc = leg
                    if (x == xc and y == yc) or z == 0:
                        t = JOINT if z == 7 else BONE
                    elif z == 7 and x == xc:
                        t = JOINT
                    elif z == 1:
                        t = HOOF
                if (x, y, z) in body_bone:
                    t = BONE
                if t == FLESH and leg is not None and 5 <= z <= 9 and x != leg[1]:
                    t, g = MUSCLE, 2 * leg[0] + (0 if x > leg[1] else 1)
                cells.append((x, y, z))
                tissue.append(t)
                group.append(g)
                part.append(leg[0] + 1 if z < 8 and leg is not None else 0)
    grid = np.array(cells, float)
    links = np.array(sorted(cKDTree(grid).query_pairs(1.5)), np.int64)
    pos = grid.copy()
    depth = np.maximum(8 - grid[:, 2], 0)
    pos[:, 0] += np.where(grid[:, 0] > 5.5, 1.0, -1.0) * splay * depth
    return PhysicalBody(positions=pos, links=links, tissue=np.array(tissue, np.int8),
                        muscle_group=np.array(group, np.int64),
                        module=np.array(part, np.int64),
                        schedules=schedules if schedules is not None else wave_gait()
                        ).validate()
