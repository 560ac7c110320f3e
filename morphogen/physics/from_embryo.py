"""The born embryo as a physical body: tissues and muscle groups from the structure plugin."""

from __future__ import annotations

from typing import Any

import numpy as np

from morphogen.errors import MorphogenError
from morphogen.frames import body_axes
from morphogen.physics.body import BONE, FLESH, JOINT, MuscleSchedule, PhysicalBody


def body_from_embryo(embryo: Any, *, bone: bool = True) -> PhysicalBody:
    """The physical body of a grown 3D embryo.

    Args:
        embryo: a :class:`morphogen.embryo.Embryo` grown with the structure
            plugin enabled in at least one module (columns ``tissue`` and
            ``muscle_group``, ``embryo.structure['schedules']``).
        bone: False turns bone differentiation off (the paper's "starfish"
            control): bone and joint cells become flesh.

    Returns:
        The body, positions in development length units, turned upright by
        :func:`upright`.

    Raises:
        MorphogenError: the embryo is 2D or has no structural fields.
    """
    if embryo.dim != 3:
        raise MorphogenError(f"the physical phase needs a 3D embryo; this one is "
                             f"{embryo.dim}D")
    if "tissue" not in embryo.columns:
        raise MorphogenError("the embryo has no tissues: enable the structure plugin "
                             "(behaviours.structure) in at least one module of its genome")
    tissue = np.asarray(embryo.columns["tissue"], dtype=np.int8).copy()
    positions = upright(embryo)
    if not bone:
        tissue[(tissue == BONE) | (tissue == JOINT)] = FLESH
    schedules = tuple(MuscleSchedule(**s) for s in embryo.structure.get("schedules", ()))
    body = PhysicalBody(positions=positions,
                        links=np.asarray(embryo.links, dtype=np.int64).copy(),
                        tissue=tissue,
                        muscle_group=np.asarray(embryo.columns["muscle_group"],
                                                dtype=np.int64).copy(),
                        schedules=schedules,
                        module=np.asarray(embryo.module, dtype=np.int64).copy())
    body.validate()
    return body


def upright(embryo: Any) -> np.ndarray:
    """(N, 3) positions turned into the root module's frame, centred.

    +z points from the root module's S source to its N source (up: the legs
    grow from the S side), +x from its B source to its F source (ahead), and
    +y completes a right-handed frame. Without those sources the positions
    are returned centred, as they are.
    """
    x = np.asarray(embryo.positions, dtype=np.float64)
    x = x - x.mean(axis=0)
    cols = embryo.columns

    def source(a: str) -> np.ndarray | None:
        cells = np.flatnonzero(cols.get(f"source:{a}", np.zeros(0, bool)))
        return embryo.positions[cells[0]] if len(cells) else None

    axes = body_axes(*(source(a) for a in "SNFB"))
    return x if axes is None else x @ axes
