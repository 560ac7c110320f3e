"""The Rerun recorder: a plugin on the stage hooks that logs what each stage changed.

Enable it with ``develop(genome, recorder=Recorder("out/blob.rrd"))``, with
``morphogen run GENOME --rerun FILE.rrd``, or in the genome
(``plugins: {recorder: {path: out/blob.rrd}}``). Rerun is imported in
``on_start`` only; a run without a recorder never calls these hooks.

What a recording holds
======================
Timelines: ``step`` (sequence) counts finished steps, like ``Embryo.step``: what
the stages of step k log lands at ``step`` = k + 1, and the founder cells are
at 0, so ``/cells`` at ``step`` = s is ``develop(..., steps=s)``'s embryo.
``sim_time`` (duration) is step · dt in the genome's time unit, shown as
seconds. There is no wall-clock timeline and no run-dependent property.

- ``/cells``: Points3D (Points2D in 2D) at float32 positions, radius r_e / 2
  of the cell's module, class id = ``cell_type`` (labels and colours from a
  static AnnotationContext); AnyValues for every per-cell column: ``cell_id``
  (uint32), ``module``, ``parent``, ``birth_step``, ``can_divide`` and every
  plugin column (gradient counters, GRN expression, ...), each logged at the
  end of the stage that changed it (all of them when cells were born).
- ``/links``: LineStrips3D (2D), one strip per link, every ``links_every``
  steps and at the first and last state.
- ``/divisions``: Arrows3D (2D) from each mother to her daughter, AnyValues
  ``mother_id``, ``daughter_id`` (uint32), at the step of the division.
- ``/metrics/cells``, ``links``, ``divisions``, ``energy`` (every
  ``energy_every`` steps) and ``stage_ms/<stage>``: Scalars.
- ``/log/<stage>``: TextLog, one line per stage that ran, saying what it
  changed; ``/log/run``: the start and the end of the run.
- ``/events``: TextLog, one line per ablation (step, what cut, cells removed
  and left) and, at the end of a run with one, the regrowth (cells at the
  end, steps after the cut); ``/events/removed``: Points3D (2D) at the
  removed cells' last positions, from the step of the cut on.
- ``/genome``: the validated genome as a static TextDocument (YAML).
- The default blueprint of :mod:`morphogen.record.layout`.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from pathlib import Path
from typing import Any

import numpy as np

from morphogen.behaviour import Behaviour
from morphogen.hookspecs import hookimpl
from morphogen.record.params import RecorderParams

#: Stages whose hooks write per-cell columns; the recorder compares the
#: columns with their last logged copies after these (and at the end of the
#: run). Neighbours, mechanics and the step end change links and positions.
COLUMN_STAGES = ("signals", "expression", "fields", "division")


class Recorder:
    """Records one run to a Rerun ``.rrd`` file.

    Args:
        path: the ``.rrd`` file; parent folders are created.
        links_every, cells_every, energy_every, timings, flush_every,
        recording_id: see :class:`morphogen.record.params.RecorderParams`.

    One Recorder records one run (its own ``rerun.RecordingStream``, never the
    global one). The recording is streamed to a temporary file beside ``path``
    and renamed to ``path`` by ``on_finish`` or :meth:`close`, complete (footer
    written); a stream that stopped short (a full disk) is removed there and
    raised as an :class:`morphogen.errors.OutputError` naming ``path``
    (:mod:`morphogen.record.rrd_file`).
    """

    def __init__(self, path: str | os.PathLike[str] = "recording.rrd", *,
                 links_every: int = 10, cells_every: int = 1, energy_every: int = 20,
                 timings: bool = True, flush_every: int = 100,
                 recording_id: str | None = None) -> None:
        self.params = RecorderParams(path=os.fspath(path), links_every=links_every,
                                     cells_every=cells_every, energy_every=energy_every,
                                     timings=timings, flush_every=flush_every,
                                     recording_id=recording_id)
        self._rec: Any = None
        self._on = False
        self._file: Any = None

    @classmethod
    def from_params(cls, params: RecorderParams) -> Recorder:
        """A recorder with the parameters of a genome's recorder block
        (``development.behaviours.recorder``)."""
        return cls(**params.model_dump())

    @property
    def path(self) -> Path:
        return Path(self.params.path)

    @property
    def recording(self) -> Any:
        """The ``rerun.RecordingStream`` (None before ``on_start``)."""
        return self._rec

    # --- hooks ---------------------------------------------------------------

    @hookimpl
    def declare_behaviour(self) -> Behaviour:
        return Behaviour(name="rerun", scope="genome", observes_all=True,
                         description="Rerun recorder passed to develop(recorder=...)")

    @hookimpl
    def on_start(self, ctx: Any) -> None:
        from morphogen.record.rrd_file import RrdFile, import_rerun

        rr = import_rerun()
        if self._rec is not None:
            raise RuntimeError("a Recorder records one run; make a new one per run")
        self._rr = rr
        self.id: str = self.recording_id(ctx)
        rec = rr.RecordingStream("morphogen", recording_id=self.id, send_properties=False)
        self._rec = rec
        self._on = rr.is_enabled(rec)  # RERUN=off: nothing converted, nothing written
        if not self._on:
            return
        from morphogen.record.layout import default_blueprint

        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        self._file = RrdFile(self.path)
        self._file.save(rec, default_blueprint=default_blueprint(ctx.dim))
        rec.send_recording_name(f"{ctx.genome.name or 'genome'} seed {ctx.seed}")
        self._dim = ctx.dim
        self._points = rr.Points3D if ctx.dim == 3 else rr.Points2D
        self._strips = rr.LineStrips3D if ctx.dim == 3 else rr.LineStrips2D
        self._arrows = rr.Arrows3D if ctx.dim == 3 else rr.Arrows2D
        self._dt = ctx.dt
        self._time: tuple[int, int] = (0, -1)
        self._graph: Any = None
        self._last: dict[str, Any] = {}
        self._cells_at = self._links_at = self._energy_at = -1
        self._n_logged = -1
        self._types_logged = 0
        self._born = 0
        self._ran: list[str] = []
        self._timings = ctx.timings
        self._scalars: dict[str, tuple[list[int], list[float]]] = {}
        self._texts: dict[str, tuple[list[int], list[str]]] = {}
        self._removed_at = -1
        radii = 0.5 * np.asarray(ctx.sa["r_e"], dtype=np.float32)
        self._radii = radii
        self._uniform_radius = bool(np.all(radii == radii[0]))
        self._log_static(ctx)
        self._set_time(0)
        self._log_changed(ctx)
        self._log_positions(ctx, 0)
        self._log_links(ctx, 0)
        self._graph = ctx.graph
        self._metric(0, "cells", ctx.n_cells)
        self._metric(0, "links", len(ctx.links))
        self._text(0, "run", f"start: {ctx.n_cells} founder cells, {len(ctx.links)} links, "
                   f"seed {ctx.seed}")

    @hookimpl
    def on_divided(self, ctx: Any, mothers: np.ndarray, daughters: np.ndarray) -> None:
        if not self._on:
            return
        t = ctx.step + 1
        self._set_time(t)
        x = ctx.positions
        ids = ctx.column("id")
        self._rec.log("/divisions",
                      self._arrows(origins=x[mothers].astype(np.float32),
                                   vectors=(x[daughters] - x[mothers]).astype(np.float32)),
                      self._rr.AnyValues(mother_id=ids[mothers].astype(np.uint32),
                                         daughter_id=ids[daughters].astype(np.uint32)))
        self._born += len(daughters)

    @hookimpl
    def on_stage_end(self, ctx: Any, stage: str) -> None:
        if not self._on:
            return
        t = ctx.step + 1
        self._set_time(t)
        self._ran.append(stage)
        changed = self._log_changed(ctx) if stage in COLUMN_STAGES else []
        said = f"changed {', '.join(changed)}" if changed else "no column changed"
        if stage == "neighbours":
            rebuilt = ctx.graph is not self._graph
            self._graph = ctx.graph
            said = f"links {'rebuilt' if rebuilt else 'kept'}: {len(ctx.links)}"
        elif stage == "division":
            rebuilt = ctx.graph is not self._graph
            self._graph = ctx.graph
            said = (f"{self._born} born, {ctx.n_cells} cells"
                    + (f"; links rebuilt: {len(ctx.links)}" if rebuilt else "")
                    + (f"; {said}" if changed else ""))
        elif stage == "mechanics":
            said = f"moved {ctx.n_cells} cells"
            if self._cells_due(ctx, t):
                self._log_positions(ctx, t)
            else:
                said += " (positions not logged this step)"
            if self._links_due(t):
                self._log_links(ctx, t)
                said += f"; {len(ctx.links)} links logged"
        elif stage == "step_end":
            if self._cells_at != t and self._cells_due(ctx, t):  # no mechanics stage ran
                self._log_positions(ctx, t)
            if self._links_at != t and self._links_due(t):
                self._log_links(ctx, t)
            self._step_metrics(ctx, t)
            said = f"{ctx.n_cells} cells, {len(ctx.links)} links" + (f"; {said}"
                                                                        if changed else "")
        self._text(t, stage, said)
        if stage == "step_end":
            self._born = 0
            self._ran = []
            if t % self.params.flush_every == 0:
                self._flush()

    @hookimpl
    def on_removed(self, ctx: Any, cells: np.ndarray, positions: np.ndarray,
                   reason: str) -> None:
        if not self._on:
            return
        from morphogen.record.convert import REMOVED_COLOUR

        t = int(ctx.step)
        self._set_time(t)
        self._rec.log("/events/removed",
                      self._points(positions=positions.astype(np.float32),
                                   radii=float(self._radii.min()), colors=[REMOVED_COLOUR]),
                      self._rr.AnyValues(cell_id=cells.astype(np.uint32)))
        self._log_changed(ctx)
        self._log_positions(ctx, t)
        self._removed_at = t
        self._event(t, f"step {t}: {reason} cut {len(cells)} cells, {ctx.n_cells} left")

    @hookimpl
    def on_finish(self, ctx: Any, embryo: Any) -> None:
        if not self._on:
            return
        t = int(embryo.step)
        self._set_time(t)
        if self._removed_at >= 0:
            self._event(t, f"step {t}: regrown to {embryo.n_cells} cells, "
                        f"{t - self._removed_at} steps after the cut ({embryo.stop_reason})")
        self._log_changed(ctx)
        if self._cells_at != t:
            self._log_positions(ctx, t)
        if self._links_at != t:
            self._log_links(ctx, t)
        if np.isfinite(embryo.energy) and self._energy_at != t:
            self._metric(t, "energy", float(embryo.energy))
        self._text(t, "run", f"finished after {t} steps ({embryo.stop_reason}): "
                   f"{embryo.n_cells} cells, {len(embryo.links)} links")
        self.close()

    # --- life cycle ----------------------------------------------------------

    def close(self) -> None:
        """Send what is buffered and finish the file (idempotent).

        Raises:
            OutputError: the file could not be written whole (nothing is left at
                ``path``).
        """
        if self._on:
            self._on = False
            try:
                self._flush()
            except BaseException:
                self._file.discard()
                raise
        if self._file is not None:
            self._file.finish(self._rec)
        elif self._rec is not None:
            self._rec.disconnect()

    def recording_id(self, ctx: Any) -> str:
        """This run's recording id: the same genome, seed and parameters give the same id."""
        if self.params.recording_id:
            return self.params.recording_id
        what = {"genome": ctx.genome.model_dump(mode="json"), "seed": ctx.seed,
                "params": self.params.model_dump(exclude={"path", "recording_id"})}
        digest = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:12]
        return f"{ctx.genome.name or 'genome'}-seed{ctx.seed}-{digest}"

    # --- what is logged ------------------------------------------------------

    def _set_time(self, t: int) -> None:
        now = (threading.get_ident(), t)  # Rerun's time is per thread
        if now == self._time:  # set_time costs ~40 us while the SDK is busy: once a step
            return
        self._rec.set_time("step", sequence=t)
        self._rec.set_time("sim_time", duration=t * self._dt)
        self._time = now

    def _log_static(self, ctx: Any) -> None:
        import yaml

        rr = self._rr
        data = ctx.genome.model_dump(mode="json")
        development = data["development"]
        blocks = [development.get("behaviours") or {}]
        blocks += [m.get("behaviours") or {}
                   for m in (development.get("modules") or {}).values()]
        for block in blocks:  # behaviours the genome does not enable
            for name in [k for k, v in block.items() if v is None]:
                del block[name]
        founders = (development.get("start") or {}).get("positions") or []
        if len(founders) > 8:  # a scene of 10^4 cells: YAML of them all takes seconds
            development["start"]["positions"] = (f"{len(founders)} positions, the first: "
                                                 f"{founders[:2]}")
        text = yaml.safe_dump(data, sort_keys=False)
        self._rec.log("/genome", rr.TextDocument(f"```yaml\n{text}```\n",
                                                 media_type=rr.MediaType.MARKDOWN),
                      static=True)
        if ctx.dim == 3:
            self._rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._log_types(ctx)

    def _log_types(self, ctx: Any) -> None:
        from morphogen.record.convert import type_colour

        names = list(ctx.type_names)
        self._rec.log("/cells", self._rr.AnnotationContext(
            [(i, name, type_colour(i)) for i, name in enumerate(names)]), static=True)
        self._types_logged = len(names)

    def _log_changed(self, ctx: Any) -> list[str]:
        """Log the per-cell columns that differ from their last logged copies."""
        from morphogen.record.convert import column_values, same

        if len(ctx.type_names) != self._types_logged:
            self._log_types(ctx)
        changed: list[str] = []
        values: dict[str, Any] = {}
        fields: dict[str, Any] = {}
        for name in ctx.columns:
            column = ctx.column(name)
            if same(column, self._last.get(name)):
                continue
            self._last[name] = column.copy()
            changed.append(name)
            if name == "cell_type":
                fields["class_ids"] = column.astype(np.uint16)
                continue
            if name == "module" and not self._uniform_radius:
                fields["radii"] = self._radii[column]
            # the copy: Rerun holds on to the array until it encodes it, after later
            # stages may have changed the column in place
            values.update(column_values(name, self._last[name]))
        if fields:
            self._rec.log("/cells", self._points.from_fields(**fields))
        if values:
            self._rec.log("/cells", self._rr.AnyValues(**values))
        return changed

    def _cells_due(self, ctx: Any, t: int) -> bool:
        return t % self.params.cells_every == 0 or ctx.n_cells != self._n_logged

    def _links_due(self, t: int) -> bool:
        every = self.params.links_every
        return every > 0 and t % every == 0

    def _log_positions(self, ctx: Any, t: int) -> None:
        x = ctx.positions.astype(np.float32)
        if self._cells_at < 0:  # first time: the constant parts
            radii = self._radii[:1] if self._uniform_radius else \
                self._radii[ctx.module]
            self._rec.log("/cells", self._points.from_fields(positions=x, radii=radii,
                                                              show_labels=False))
        else:
            self._rec.log("/cells", self._points.from_fields(positions=x))
        self._cells_at = t
        self._n_logged = len(x)

    def _log_links(self, ctx: Any, t: int) -> None:
        from morphogen.record.convert import LINK_COLOUR, strips

        x = ctx.positions.astype(np.float32)
        self._rec.log("/links", self._strips(strips(x, ctx.links), radii=0.03,
                                             colors=[LINK_COLOUR]))
        self._links_at = t

    def _step_metrics(self, ctx: Any, t: int) -> None:
        self._metric(t, "cells", ctx.n_cells)
        self._metric(t, "links", len(ctx.links))
        self._metric(t, "divisions", self._born)
        every = self.params.energy_every
        if every and t % every == 0:
            energy = ctx.energy()
            if np.isfinite(energy):
                self._metric(t, "energy", energy)
                self._energy_at = t
        if self.params.timings:
            now = ctx.timings
            for stage in dict.fromkeys(self._ran):
                self._metric(t, f"stage_ms/{stage}",
                             1e3 * (now[stage] - self._timings.get(stage, 0.0)))
            self._timings = now

    # --- buffered scalars and text, sent as columns -----------------------------

    def _metric(self, t: int, name: str, value: float) -> None:
        steps, values = self._scalars.setdefault(f"/metrics/{name}", ([], []))
        steps.append(t)
        values.append(float(value))

    def _text(self, t: int, stage: str, line: str) -> None:
        self._line(f"/log/{stage}", t, line)

    def _event(self, t: int, line: str) -> None:
        self._line("/events", t, line)

    def _line(self, entity: str, t: int, line: str) -> None:
        steps, lines = self._texts.setdefault(entity, ([], []))
        steps.append(t)
        lines.append(line)

    def _flush(self) -> None:
        rr, rec = self._rr, self._rec
        for buffers, columns in ((self._scalars, lambda v: rr.Scalars.columns(scalars=v)),
                                 (self._texts, lambda v: rr.TextLog.columns(text=v))):
            for entity, (steps, values) in buffers.items():
                if not steps:
                    continue
                s = np.asarray(steps, dtype=np.int64)
                rec.send_columns(entity, indexes=[
                    rr.TimeColumn("step", sequence=s),
                    rr.TimeColumn("sim_time", duration=s * self._dt)],
                    columns=columns(values))
                steps.clear()
                values.clear()


def recording_setup(genome: str | os.PathLike[str], path: str | os.PathLike[str], *,
                    allow_outside_paths: bool = False) -> tuple[dict[str, Any], Recorder]:
    """The genome and recorder of ``morphogen run GENOME --rerun FILE.rrd``.

    The genome's own ``development.behaviours.recorder`` block, if any, gives the settings
    (with ``path`` replaced) and is taken out of the genome, so that the run
    records once, to ``path``.

    Returns:
        ``(genome mapping, recorder)`` for ``Simulation(genome, recorder=...)``.

    Raises:
        GenomeError: the genome file is bad (named in the message).
        OutputError: the folder of ``path`` cannot be made (``path`` named).
    """
    from morphogen.atomic import writing
    from morphogen.genome import load_genome

    data = load_genome(genome, allow_outside_paths=allow_outside_paths).model_dump(
        exclude_unset=True)
    with writing(path):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    block = (data.get("development", {}).get("behaviours") or {}).pop("recorder", None) or {}
    params = RecorderParams.model_validate({**block, "path": os.fspath(path)})
    return data, Recorder.from_params(params)
