"""From a born embryo to its physical body: the one step between development and physics.

:func:`compile_body` is the only path from an :class:`~morphogen.embryo.Embryo`
to a :class:`~morphogen.physics.body.PhysicalBody`. Which cell is bone, muscle,
joint or hoof, the muscle groups and their schedules come from a physics
plugin's ``body_tissues`` hook (the built-in one reads the genome's ``body``
section, ``plugins/body.py``);
this module adds what every body needs: the embryo turned upright in its own
frame, its links and parts. The embryo is only read: development's result is
never changed after development, so one embryo can be compiled under several
genomes (a search that varies the gaits) or with the bone control off.

:func:`compile_tissues` gives the plugin's answer alone (also for a 2D embryo),
for what a run writes: the ``tissue`` and ``muscle_group`` columns of
``embryo.npz`` and the ``structure`` block of ``summary.json``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from morphogen.errors import MorphogenError
from morphogen.frames import body_axes
from morphogen.physics.body import BONE, FLESH, JOINT, MuscleSchedule, PhysicalBody


@dataclass(frozen=True)
class Tissues:
    """What a body plugin makes of a born embryo's cells (the ``body_tissues`` hook).

    Attributes:
        tissue: (N,) int8 tissue code of every cell (FLESH, BONE, MUSCLE,
            JOINT, HOOF of :mod:`morphogen.physics.body`).
        muscle_group: (N,) int64 muscle group of every cell, −1 outside the
            muscles, else an index into ``schedules``.
        group_names: one name per muscle group (the body section's
            ``REGION.SIDE``, e.g. ``WSF.F``).
        schedules: one :class:`MuscleSchedule` per muscle group.
        report: what the plugin says of them, JSON values (written as the
            ``structure`` block of ``summary.json``).
    """

    tissue: np.ndarray
    muscle_group: np.ndarray
    group_names: tuple[str, ...] = ()
    schedules: tuple[MuscleSchedule, ...] = ()
    report: Mapping[str, Any] = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """The per-cell columns, as ``embryo.npz`` and the snapshot digests hold them:
        ``tissue`` (N,) int8 and ``muscle_group`` (N,) int64."""
        return {"tissue": np.asarray(self.tissue, dtype=np.int8),
                "muscle_group": np.asarray(self.muscle_group, dtype=np.int64)}


def compile_tissues(embryo: Any, genome: Any = None, *,
                    plugins: Sequence[Any] = ()) -> Tissues | None:
    """The tissues of a born ``embryo`` under ``genome`` (default ``embryo.genome``),
    from the physics plugins (the built-ins, the installed ones and ``plugins``);
    None when none gives any (the genome's body section names no module)."""
    from morphogen.physics.registry import physics_registry

    genome = embryo.genome if genome is None else genome
    return physics_registry(tuple(plugins)).tissues(embryo, genome)


def compile_body(embryo: Any, genome: Any = None, *, bone: bool = True,
                 plugins: Sequence[Any] = ()) -> PhysicalBody:
    """The physical body of a born 3D embryo.

    Args:
        embryo: a :class:`morphogen.embryo.Embryo`; it is not changed.
        genome: the validated genome whose structural fields and gaits decide
            (default ``embryo.genome``).
        bone: False turns bone differentiation off (the paper's "starfish"
            control): bone and joint cells become flesh.
        plugins: physics plugins beyond the built-in and installed ones (see
            :mod:`morphogen.physics.hookspecs`).

    Returns:
        The body, validated: positions in development length units, turned
        upright by :func:`upright`; links, parts (``module``), tissues, muscle
        groups, their names and schedules.

    Raises:
        MorphogenError: the embryo is 2D, or no plugin gives it tissues.
    """
    if embryo.dim != 3:
        raise MorphogenError(f"the physical phase needs a 3D embryo; this one is "
                             f"{embryo.dim}D")
    found = compile_tissues(embryo, genome, plugins=plugins)
    if found is None:
        raise MorphogenError("the embryo has no tissues: give at least one module of its "
                             "genome structural fields (the body section: body.<module>)")
    tissue = np.asarray(found.tissue, dtype=np.int8).copy()
    if not bone:
        tissue[(tissue == BONE) | (tissue == JOINT)] = FLESH
    body = PhysicalBody(positions=upright(embryo),
                        links=np.asarray(embryo.links, dtype=np.int64).copy(),
                        tissue=tissue,
                        muscle_group=np.asarray(found.muscle_group, dtype=np.int64).copy(),
                        schedules=tuple(found.schedules),
                        module=np.asarray(embryo.module, dtype=np.int64).copy(),
                        group_names=tuple(found.group_names))
    return body.validate()


def body_columns(embryo: Any, genome: Any = None) -> dict[str, np.ndarray]:
    """The compiled body's per-cell columns of ``embryo`` (see :meth:`Tissues.columns`);
    empty when it has no tissues. A run's files and the snapshot digests hold them
    beside the embryo's own arrays."""
    found = compile_tissues(embryo, genome)
    return {} if found is None else found.columns()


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
