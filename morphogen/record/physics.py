"""Rerun recording of the physical phase: every cell's position at every frame.

The development recording (:class:`morphogen.record.recorder.Recorder`) ends
when the embryo is born; the behaviour goes to a second ``.rrd`` file with the
same recording id, so the viewer shows both as one recording when they are
opened together (``morphogen view`` on either file names the other).
Entities: ``physics/cells`` (points coloured by tissue, radius of a cell's
collision sphere, m) and ``physics/com`` (the centre of mass); timeline
``physics_time`` (s).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from morphogen.physics.pictures import TISSUE_COLOURS


def companion_path(path: str | os.PathLike[str]) -> Path:
    """The physical phase's file next to a development recording: ``a.rrd`` → ``a.physics.rrd``."""
    p = Path(path)
    return p.with_name(p.stem + ".physics.rrd")


def _rgb(colour: str) -> tuple[int, int, int]:
    return tuple(int(colour[i:i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


class PoseRecorder:
    """Logs cell positions of a behaving body; pass it as ``behave(on_frame=...)``.

    Args:
        path: the ``.rrd`` file (parent folders are created).
        recording_id: the development recording's id (one recording in the viewer).
        tissue: (N,) tissue codes of the body's cells (colours).
        radius: collision sphere radius of a cell, m.
    """

    def __init__(self, path: str | os.PathLike[str], *, recording_id: str,
                 tissue: np.ndarray, radius: float) -> None:
        from morphogen.record.rrd_file import RrdFile, import_rerun

        rr = import_rerun()
        self.path = Path(path)
        self._rr = rr
        self._rec: Any = rr.RecordingStream("morphogen", recording_id=recording_id,
                                            send_properties=False)
        self._rec.set_log_time_enabled(False)
        self._rec.set_log_tick_enabled(False)
        self._file = RrdFile(self.path)
        if rr.is_enabled(self._rec):  # RERUN=off: nothing written
            self._file.save(self._rec)
        palette = np.array([_rgb(c) for c in TISSUE_COLOURS], np.uint8)
        self._colours = palette[np.asarray(tissue, dtype=np.int64)]
        self._radius = float(radius)
        self.poses = 0

    def __call__(self, t: float, positions: np.ndarray) -> None:
        """Log the (N, 3) cell centres (m; NaN rows: cells not simulated) at time ``t`` s."""
        rr, rec = self._rr, self._rec
        ok = np.all(np.isfinite(positions), axis=1)
        rec.set_time("physics_time", duration=float(t))
        rec.log("physics/cells", rr.Points3D(positions[ok], colors=self._colours[ok],
                                             radii=self._radius))
        rec.log("physics/com", rr.Points3D(positions[ok].mean(axis=0, keepdims=True),
                                           colors=[(255, 220, 0)], radii=2 * self._radius))
        self.poses += 1

    def close(self) -> None:
        """Finish the file (idempotent).

        Raises:
            OutputError: the file could not be written whole (nothing is left at
                ``path``).
        """
        if self._rec is not None:
            rec, self._rec = self._rec, None
            self._file.finish(rec)
