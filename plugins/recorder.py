"""Recorder: the genome's switch for a Rerun recording of the run.

``plugins: {recorder: {path: out/blob.rrd, links_every: 10}}`` in a genome
records every run of it, like ``develop(..., recorder=Recorder(path))``; the
parameters are :class:`morphogen.record.params.RecorderParams`. Off unless the
genome names it: then none of these hooks is registered and rerun is never
imported. Each run gets its own :class:`morphogen.record.Recorder`, kept with
the run's ``ctx``.

A genome's ``path`` is relative and stays inside the run's folder: an
absolute path or one with ``..`` is refused (GenomeError naming
``development.behaviours.recorder.path``) unless the caller permits it
(``morphogen run --allow-outside-paths``, ``load_genome(...,
allow_outside_paths=True)``); ``morphogen run --out DIR`` writes it under DIR.
"""

from __future__ import annotations

import weakref
from pathlib import PurePath, PureWindowsPath
from typing import Any

import numpy as np

from morphogen import Behaviour, hookimpl
from morphogen.record.params import RecorderParams
from morphogen.record.recorder import Recorder

#: The recorder of each run, by the run's context of this plugin.
_RUNS: weakref.WeakKeyDictionary[Any, Recorder] = weakref.WeakKeyDictionary()


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="recorder", params=RecorderParams, scope="genome", observes_all=True,
                     description="Record every stage of the run to a Rerun .rrd file "
                     "(view it with `morphogen view FILE.rrd`).")


@hookimpl
def check_genome(genome: Any, allow_outside_paths: bool) -> list[str] | None:
    """A genome is data from anyone: its output path stays inside the run's folder."""
    params = getattr(genome.development.behaviours, "recorder", None)
    if params is None or allow_outside_paths:
        return None
    path = PurePath(params.path)
    if path.is_absolute() or PureWindowsPath(params.path).is_absolute() or ".." in path.parts:
        return [f"development.behaviours.recorder.path: {params.path!r} leaves the run's "
                "folder (an absolute path or '..'); a genome may only name paths inside the "
                "run's --out folder "
                "(run with --allow-outside-paths to permit it)"]
    return None


@hookimpl
def on_start(ctx: Any) -> None:
    recorder = Recorder.from_params(ctx.params)
    _RUNS[ctx] = recorder
    recorder.on_start(ctx)


@hookimpl
def on_divided(ctx: Any, mothers: np.ndarray, daughters: np.ndarray) -> None:
    _RUNS[ctx].on_divided(ctx, mothers, daughters)


@hookimpl
def on_stage_end(ctx: Any, stage: str) -> None:
    _RUNS[ctx].on_stage_end(ctx, stage)


@hookimpl
def on_removed(ctx: Any, cells: np.ndarray, positions: np.ndarray, reason: str) -> None:
    _RUNS[ctx].on_removed(ctx, cells, positions, reason)


@hookimpl
def on_finish(ctx: Any, embryo: Any) -> None:
    _RUNS.pop(ctx).on_finish(ctx, embryo)


def recorder_of(ctx: Any) -> Recorder | None:
    """The recorder of the run of ``ctx`` (this plugin's context), if it is recording."""
    return _RUNS.get(ctx)
