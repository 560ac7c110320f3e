"""One run, from a request to its outputs: develop, compile the body, behave, write.

``morphogen run`` is this module behind an argument parser: :func:`run` takes a
:class:`RunRequest` (what the flags say) and returns a :class:`RunResult` (what
was grown and written), raising :class:`~morphogen.errors.UsageError` for a
request that cannot run, :class:`~morphogen.errors.GenomeError` for a bad
genome and :class:`~morphogen.errors.SimulationError` for an unstable run
(its last good state written to ``last_good.npz`` in the run's folder)::

    from morphogen.pipeline import RunRequest, run

    result = run(RunRequest("quadruped", out=Path("out/q"), physics="floor", seconds=2))
    result.embryo.n_cells, result.physics["distance"], result.files["summary"]

:func:`run` is made of the stages below, and so is everything else that grows
and walks a genome (sweeps and evolve, ``morphogen test``, the golden digests,
the tools): one definition of how a genome and a seed become an embryo, a body
and behaviour metrics.

* :func:`prepared_genome`: the genome file (or shipped name) with ``environment``
  and ``overrides`` applied;
* :func:`simulation` and :func:`grow` (together :func:`develop`): development;
* :func:`snapshot`: the grown embryo's digest, its compiled body's columns too;
* :func:`~morphogen.physics.compile.compile_body`: the body, the only path from
  an embryo to a physical body;
* :func:`behave`: the physical phase of the body under the embryo's genome, and
  :func:`physics_summary`: its metrics as ``summary.json`` holds them;
* :func:`write_embryo`, :func:`write_physics`: the files.

:func:`trial` is the library's short way through them: a genome on a seed in a
scene for so many seconds, the embryo, body and behaviour, no file written.
Every permission (outside paths) travels as an argument, never through the
environment. Optional extras that are missing skip their output with a note.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from morphogen import extras
from morphogen.atomic import atomic_savez, atomic_write_text
from morphogen.errors import (
    GenomeError,
    MorphogenError,
    OutputError,
    PluginError,
    SimulationError,
    UsageError,
)

#: The fields of :class:`RunRequest` that name files or folders.
_PATH_FIELDS = ("out", "environment", "rerun", "resume", "png")


@dataclass(frozen=True)
class RunRequest:
    """What one run is asked to do (the flags of ``morphogen run``).

    Attributes:
        genome: a genome file, or the name of a shipped genome.
        seed: the run's random seed.
        steps: overrides ``development.limits.max_steps``.
        out: the run's folder (``embryo.npz``, ``summary.json``, ...); None: no files.
            It and the other paths may be given as any path-like (a str too).
        overrides: ``KEY=VALUE`` assignments of genome fields (``--set``).
        environment: an environment file replacing ``development.behaviours.environment``.
        ablate, at: cuts during development, each selector with its step or ``end``.
        rerun: record every stage to this ``.rrd`` file.
        checkpoint_every: write ``out/checkpoint.npz`` every this many steps (0: never).
        resume: the folder of a run to continue from its checkpoint (its outputs go there).
        allow_outside_paths: let the genome name output paths outside ``out``.
        png: a picture of the grown embryo; ``color_by`` its colours.
        physics: the scene of the physical phase (None: none).
        seconds: simulated seconds of the physical phase.
        dissolve: ``"flesh"`` removes every non-bone link at birth.
        bone, muscles: False turns bone (the starfish control) or the muscles off.
        progress: progress lines on a terminal.
    """

    genome: str | os.PathLike[str]
    seed: int = 0
    steps: int | None = None
    out: Path | None = None
    overrides: tuple[str, ...] = ()
    environment: Path | None = None
    ablate: tuple[str, ...] = ()
    at: tuple[str, ...] = ()
    rerun: Path | None = None
    checkpoint_every: int = 0
    resume: Path | None = None
    allow_outside_paths: bool = False
    png: Path | None = None
    color_by: str = "type"
    physics: str | None = None
    seconds: float = 10.0
    dissolve: str | None = None
    bone: bool = True
    muscles: bool = True
    progress: bool = True

    def __post_init__(self) -> None:
        for name in _PATH_FIELDS:   # a str or other path-like is taken as a Path
            value = getattr(self, name)
            if value is not None and not isinstance(value, Path):
                object.__setattr__(self, name, Path(value))

    @property
    def folder(self) -> Path | None:
        """Where the outputs go: ``resume``'s folder, else ``out``."""
        return self.resume if self.resume is not None else self.out


@dataclass
class RunResult:
    """What a run grew and wrote.

    Attributes:
        request: the request it ran.
        embryo: the grown :class:`~morphogen.embryo.Embryo`.
        stability: the largest stable explicit-Euler step of the final state.
        files: what was written, by kind (``npz``, ``summary``, ``physics``,
            ``track``, ``pose``, ``picture``, ``recording``, ``poses``).
        physics: the physical phase's metrics as written to ``summary.json``, or None.
        poses: the number of poses recorded in the physics recording, or None.
        notes: outputs skipped for want of an optional extra, one line each.
        disconnected: development ended with no link between its cells, unexpectedly
            (``run.expect_disconnected`` false): the physical phase and picture are skipped.
    """

    request: RunRequest
    embryo: Any
    stability: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)
    physics: dict[str, Any] | None = None
    poses: int | None = None
    notes: list[str] = field(default_factory=list)
    disconnected: bool = False


def run(request: RunRequest) -> RunResult:
    """Develop the request's genome and write, behave and draw what it asks for."""
    from morphogen.progress import StepProgress

    _check_flags(request)
    notes: list[str] = []
    genome, recorder = _genome_and_recorder(request, notes)
    sim = simulation(genome, seed=request.seed, recorder=recorder,
                     allow_outside_paths=request.allow_outside_paths)
    scene = _check_run(request, sim)
    checkpoint_path = _checkpoint_path(request, sim)
    progress = StepProgress(sim, request.steps) if request.progress else None
    try:
        embryo = _develop(request, sim, checkpoint_path, progress)
    except BaseException:
        if recorder is not None:  # the run's own error is the one to say, not the file's
            with contextlib.suppress(OutputError):
                recorder.close()
        raise
    finally:
        if progress is not None:
            progress.close()
    if recorder is not None:
        recorder.close()
    if checkpoint_path is not None and request.checkpoint_every:
        from morphogen import checkpoint

        checkpoint.save(sim, checkpoint_path)  # development done: a resume goes on from here
    embryo.numerics["stability"] = stability = sim.stability()
    result = RunResult(request, embryo, stability, notes=notes)
    folder = request.folder
    if folder is not None:
        result.files.update(write_embryo(embryo, folder))
    limits = sim.genome.development.limits
    if embryo.stop_reason == "disconnected" and not limits.expect_disconnected:
        result.disconnected = True
        return result
    if scene is not None:
        assert folder is not None
        _physical_phase(result, scene, folder, getattr(recorder, "id", None))
    if recorder is not None:
        result.files["recording"] = recorder.path
    if request.png is not None and not extras.has("plot"):
        notes.append(extras.skipped(f"picture {request.png}", "plot"))
    elif request.png is not None:
        from morphogen.render import render_png

        tissues = _tissues(embryo)
        result.files["picture"] = render_png(
            embryo, request.png, color_by=request.color_by,
            tissue=tissues.tissue if tissues is not None else None)
    return result


# --- the stages -------------------------------------------------------------------------

def simulation(genome: Any, *, seed: int = 0, plugins: Sequence[Any] = (),
               recorder: Any = None, allow_outside_paths: bool = False) -> Any:
    """The :class:`~morphogen.scheduler.Simulation` that grows ``genome`` (a file, a
    mapping or a loaded genome) from one cell with ``seed``, not started.

    Raises:
        GenomeError: a bad genome (a path outside the genome's folder unless
        ``allow_outside_paths``). PluginError: a bad plugin.
    """
    from morphogen.scheduler import Simulation

    return Simulation(genome, seed=seed, plugins=plugins, recorder=recorder,
                      allow_outside_paths=allow_outside_paths)


def grow(sim: Any, steps: int | None = None, *, cuts: Sequence[Any] = (),
         progress: Any = None, checkpoint_every: int = 0,
         checkpoint_path: Path | None = None) -> Any:
    """Development: run ``sim`` (a :func:`simulation`, possibly restored from a
    checkpoint) to its end, or to ``steps`` (overriding
    ``development.limits.max_steps``); the grown :class:`~morphogen.embryo.Embryo`.

    Args:
        cuts: ablations (:func:`morphogen.ablation.parse_cuts`), made as development
            reaches their steps; the embryo's ``ablation`` holds what each removed.
        progress: a progress display (:class:`~morphogen.progress.StepProgress`).
        checkpoint_every: write ``checkpoint_path`` every this many steps (0: never).

    Raises:
        SimulationError: numerical blow-up. PluginError: a plugin's bad answer.
    """
    if cuts:
        from morphogen.ablation import develop_with_cuts

        embryo, records = develop_with_cuts(sim, list(cuts), steps, progress=progress)
        embryo.ablation = records
        return embryo
    return sim.run(steps, progress=progress, checkpoint_every=checkpoint_every,
                   checkpoint_path=checkpoint_path)


def develop(genome: Any, *, seed: int = 0, steps: int | None = None,
            plugins: Sequence[Any] = (), allow_outside_paths: bool = False) -> Any:
    """The embryo ``genome`` grows with ``seed``: :func:`grow` of its :func:`simulation`
    (the same bits as :func:`morphogen.develop`)."""
    return grow(simulation(genome, seed=seed, plugins=plugins,
                           allow_outside_paths=allow_outside_paths), steps)


def snapshot(embryo: Any) -> dict[str, Any]:
    """The snapshot record of a grown ``embryo`` (:func:`morphogen.snapshot.record`:
    its digest, cells, types and positions), its compiled body's ``tissue`` and
    ``muscle_group`` columns counted as ``embryo.npz`` holds them."""
    from morphogen.physics.compile import body_columns
    from morphogen.snapshot import record

    return record(embryo, body_columns(embryo))


def behave(embryo: Any, scene: Any, *, seconds: float, seed: int = 0, body: Any = None,
           settings: Any = None, dissolve_flesh: bool = False, muscles: bool = True,
           progress: bool = False,
           on_frame: Callable[[float, np.ndarray], None] | None = None) -> Any:
    """The physical phase of a grown ``embryo``: its body in ``scene`` for ``seconds``
    (simulated, s), under its genome's ``physics`` and ``controller`` sections.

    Args:
        scene: a :class:`~morphogen.physics.scene.Scene`, a preset name, a scene file
            or a scene mapping.
        seed: the physical phase's seed.
        body: the embryo's compiled body (:func:`~morphogen.physics.compile.compile_body`,
            e.g. with the bone control off); default: compiled here.
        settings: the :class:`~morphogen.physics.settings.PhysicsSettings` to run
            under instead of the genome's ``physics`` section (a study of them).
        dissolve_flesh, muscles: the controls (no flesh links at birth; muscles relaxed).
        progress: a progress line on a terminal.
        on_frame: called with (time s, (N, 3) cell centres m) at every frame.

    Returns:
        The :class:`~morphogen.physics.simulate.BehaviourResult` (its ``metrics``,
        tracks and final positions).
    """
    from morphogen.physics.compile import compile_body
    from morphogen.physics.scene import load_scene
    from morphogen.physics.simulate import behave as behave_body

    body = compile_body(embryo) if body is None else body
    return behave_body(body, load_scene(scene), seconds=seconds, seed=seed,
                       settings=embryo.genome.physics if settings is None else settings,
                       controller=embryo.genome.controller,
                       dissolve_flesh=dissolve_flesh, muscles=muscles, progress=progress,
                       on_frame=on_frame)


def physics_summary(behaviour: Any, *, scene: Any, dissolve: str | None = None,
                    bone: bool = True, muscles: bool = True) -> dict[str, Any]:
    """The ``physics`` block of ``summary.json``: ``behaviour``'s metrics, the scene
    as asked for and the controls."""
    metrics = dict(behaviour.metrics)
    metrics["scene"] = scene
    metrics["controls"] = {"dissolve": dissolve, "bone": bone, "muscles": muscles}
    return metrics


def write_embryo(embryo: Any, folder: Path) -> dict[str, Path]:
    """``embryo.npz`` (with the compiled body's columns), ``summary.json`` (with its
    ``structure`` block) and ``genome.yaml`` of a grown ``embryo`` in ``folder``;
    the paths by kind (``npz``, ``summary``, ``genome``)."""
    tissues = _tissues(embryo)
    files = embryo.save(
        folder, columns=tissues.columns() if tissues is not None else None,
        summary={"structure": dict(tissues.report)} if tissues is not None else None)
    files["genome"] = save_genome(embryo.genome, folder)
    return files


def write_physics(behaviour: Any, metrics: dict[str, Any], folder: Path) -> dict[str, Path]:
    """The physical phase's files in ``folder``: ``metrics`` (:func:`physics_summary`)
    as ``summary.json``'s ``physics`` block, the tracks as ``physics.npz``; the
    paths by kind (``summary``, ``physics``)."""
    summary_path = folder / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary["physics"] = metrics
    atomic_write_text(summary_path, json.dumps(summary, indent=2, default=jsonable) + "\n")
    arrays = {"times": behaviour.times, "com": behaviour.com,
              "footprints": behaviour.footprints, "final_positions": behaviour.final_positions,
              "kinetic_energy": behaviour.kinetic_energy}
    if behaviour.ball_track is not None:
        arrays["ball_track"] = behaviour.ball_track
    return {"summary": summary_path,
            "physics": atomic_savez(folder / "physics.npz", True, **arrays)}


@dataclass(frozen=True)
class Trial:
    """A genome tried on a seed in a scene (:func:`trial`).

    Attributes:
        embryo: the grown :class:`~morphogen.embryo.Embryo`.
        body: its compiled :class:`~morphogen.physics.body.PhysicalBody`.
        behaviour: the :class:`~morphogen.physics.simulate.BehaviourResult`.
    """

    embryo: Any
    body: Any
    behaviour: Any

    @property
    def metrics(self) -> dict[str, Any]:
        """The behaviour's metrics (those ``summary.json``'s ``physics`` block holds)."""
        return dict(self.behaviour.metrics)


def trial(genome: Any, *, seed: int = 0, scene: Any = "floor", seconds: float = 10.0,
          steps: int | None = None, behaviour_seed: int | None = None,
          plugins: Sequence[Any] = (), allow_outside_paths: bool = False) -> Trial:
    """Grow ``genome`` with ``seed`` and let it behave in ``scene`` for ``seconds``
    (simulated, s), writing nothing: the stages of :func:`run`, the same bits.

    Args:
        genome: a genome file, a mapping or a loaded genome.
        steps: overrides ``development.limits.max_steps``.
        behaviour_seed: the physical phase's seed (default ``seed``, as a run's).
        plugins: extra development plugins.

    Raises:
        GenomeError, PluginError, SimulationError: as :func:`run`; MorphogenError:
        an embryo without a body.
    """
    from morphogen.physics.compile import compile_body

    embryo = develop(genome, seed=seed, steps=steps, plugins=plugins,
                     allow_outside_paths=allow_outside_paths)
    body = compile_body(embryo)
    behaviour = behave(embryo, scene, seconds=seconds, body=body,
                       seed=seed if behaviour_seed is None else behaviour_seed)
    return Trial(embryo, body, behaviour)


# --- the run's own steps ----------------------------------------------------------------

def _tissues(embryo: Any) -> Any:
    """The born embryo's compiled :class:`~morphogen.physics.compile.Tissues`, or None
    when no plugin gives it tissues (the genome's body section names no module)."""
    from morphogen.physics.compile import compile_tissues

    return compile_tissues(embryo)


def _check_flags(request: RunRequest) -> None:
    """Refuse flags that do not go together, before anything runs."""
    if request.resume is not None:
        if request.out is not None and Path(request.out) != request.resume:
            raise UsageError(f"--resume {request.resume}: the outputs go to that folder; "
                             f"drop --out {request.out}")
        if request.rerun is not None:
            raise UsageError("--resume with --rerun: a recording cannot be continued; record "
                             "the resumed run's outputs with morphogen run again")
    if request.checkpoint_every and request.folder is None:
        raise UsageError("--checkpoint-every needs --out DIR (the checkpoint is "
                         "DIR/checkpoint.npz)")
    if (request.dissolve is not None or not request.bone or not request.muscles) \
            and request.physics is None:
        raise UsageError("--dissolve, --no-bone and --no-muscles need --physics SCENE")
    if request.physics is not None and request.folder is None:
        raise UsageError("--physics needs --out DIR (it writes summary.json and pictures "
                         "there)")
    if (request.ablate or request.at) and (request.checkpoint_every
                                           or request.resume is not None):
        raise UsageError("--ablate with --checkpoint-every or --resume: not supported (a cut "
                         "run is short; run it whole)")


def prepared_genome(request: RunRequest) -> Any:
    """The genome to grow: the file (or shipped name) with ``environment`` and
    ``overrides`` applied; a path when neither is given, else validated data."""
    from morphogen.shipped import resolve

    genome: Any = resolve(request.genome)
    if request.environment is not None:
        from morphogen.plugins.environment import with_environment

        genome = with_environment(genome, request.environment,
                                  allow_outside_paths=request.allow_outside_paths)
    if request.overrides:
        genome = with_overrides(genome, request.overrides,
                                allow_outside_paths=request.allow_outside_paths)
    return genome


def with_overrides(genome: Any, assignments: tuple[str, ...] | list[str], *,
                   allow_outside_paths: bool = False) -> dict[str, Any]:
    """The genome's data (a file or a mapping) with each ``KEY=VALUE`` of ``--set``
    applied (KEY a dotted field path, VALUE read as YAML), validated.

    Raises:
        UsageError: an assignment that is not ``KEY=VALUE``.
        GenomeError: a path that is not in the genome, or a value it refuses.
    """
    import yaml

    from morphogen.genome import load_genome
    from morphogen.search.paths import apply_overrides, parse_assignment

    name = "the genome"
    if isinstance(genome, Path):
        load_genome(genome, allow_outside_paths=allow_outside_paths)  # named in the file
        name, genome = str(genome), yaml.safe_load(genome.read_text(encoding="utf-8"))
    pairs = [parse_assignment(a) for a in assignments]
    try:
        data = apply_overrides(genome, pairs)
    except GenomeError as exc:
        raise GenomeError(f"--set {exc}") from None
    load_genome(data, name=f"{name} with --set {' '.join(assignments)}",
                allow_outside_paths=allow_outside_paths)
    return data


def _genome_and_recorder(request: RunRequest, notes: list[str]) -> tuple[Any, Any]:
    """The genome and the recorder of the run (None: not recording). The genome's own
    ``development.behaviours.recorder`` block records inside the run's folder; without rerun-sdk the
    recording is skipped with a note."""
    from morphogen.genome import load_genome

    genome = prepared_genome(request)
    allowed = request.allow_outside_paths
    rerun_to, block = request.rerun, None
    if request.resume is None:
        loaded = load_genome(genome, allow_outside_paths=allowed)
        block = getattr(loaded.development.behaviours, "recorder", None)
    if rerun_to is None and request.folder is not None and block is not None:
        rerun_to = request.folder / block.path
    if (rerun_to is not None or block is not None) and not extras.has("record"):
        notes.append(extras.skipped("recording", "record"))
        data = load_genome(genome, allow_outside_paths=allowed).model_dump(exclude_unset=True)
        (data["development"].get("behaviours") or {}).pop("recorder", None)
        return data, None
    if rerun_to is None:
        return genome, None
    from morphogen.record.recorder import recording_setup

    return recording_setup(genome, rerun_to, allow_outside_paths=allowed)  # OutputError


def _check_run(request: RunRequest, sim: Any) -> Any:
    """Refuse what the loaded genome cannot do (before it grows); the scene, or None."""
    if request.color_by == "tissue" and not getattr(sim.genome, "body", None):
        raise UsageError("--color-by tissue: the genome's body section names no module "
                         "(nothing becomes bone, muscle or hoof)")
    if request.png is not None and request.color_by not in ("type", "module", "tissue"):
        from morphogen.render import gradient_key

        try:
            gradient_key(sim.embryo(), request.color_by)   # a typo fails now, not after
        except MorphogenError as exc:
            raise UsageError(str(exc)) from None
    if request.physics is None:
        return None
    from morphogen.physics.scene import load_scene

    if sim.genome.dimensions != 3:
        raise UsageError(f"--physics needs a 3D genome; {request.genome} is "
                         f"{sim.genome.dimensions}D")
    if not getattr(sim.genome, "body", None):
        raise UsageError(f"--physics: {request.genome} has no body (give a module structural "
                         "fields in the body section: body.<module>)")
    try:
        return load_scene(request.physics)   # a bad scene fails now, not after development
    except GenomeError as exc:
        raise GenomeError(f"--physics {exc}") from None


def _checkpoint_path(request: RunRequest, sim: Any) -> Path | None:
    """``checkpoint.npz`` of the run's folder when checkpointing or resuming (the
    resumed state is put into ``sim``), else None."""
    if request.folder is None or not (request.checkpoint_every or request.resume is not None):
        return None
    from morphogen import checkpoint

    path = request.folder / checkpoint.FILE_NAME
    if request.resume is not None:
        checkpoint.restore(sim, path)
    return path


def _develop(request: RunRequest, sim: Any, checkpoint_path: Path | None,
             progress: Any) -> Any:
    """Grow the embryo (with the request's cuts); an unstable run's last good state is
    written to ``last_good.npz`` before its error goes on."""
    cuts: list[Any] = []
    if request.ablate or request.at:
        from morphogen.ablation import parse_cuts

        cuts = parse_cuts(list(request.ablate), list(request.at),
                          request.steps or sim.genome.development.limits.max_steps)
    try:
        return grow(sim, request.steps, cuts=cuts, progress=progress,
                    checkpoint_every=request.checkpoint_every,
                    checkpoint_path=checkpoint_path)
    except (SimulationError, PluginError) as exc:
        exc.saved_to = save_last_good(exc, request.folder)  # type: ignore[union-attr]
        raise


def save_genome(genome: Any, folder: Path) -> Path:
    """``folder/genome.yaml``: the genome as the run grew it (its file with ``--set`` and
    ``--environment`` applied, the fields it sets), to grow it again or export its body."""
    import yaml

    from morphogen.export.body import GENOME_FILE

    data = genome.model_dump(mode="json", exclude_unset=True)
    return atomic_write_text(folder / GENOME_FILE, yaml.safe_dump(data, sort_keys=False))


def save_last_good(exc: SimulationError | PluginError, out: Path | None) -> Path | None:
    """Write ``exc.last_good`` to ``last_good.npz`` in ``out`` (or here); its path."""
    if not exc.last_good:
        return None
    folder = out if out is not None else Path.cwd()
    try:
        return atomic_savez(folder / "last_good.npz", step=np.int64(exc.step or 0),
                            cells=np.asarray(getattr(exc, "cells", []), dtype=np.int64),
                            **exc.last_good)
    except OSError:
        return None


def _physical_phase(result: RunResult, scene: Any, out: Path,
                    recording_id: str | None) -> None:
    """Let the born embryo behave; its metrics go into ``summary.json`` and the
    result, its tracks into ``physics.npz``, its pictures beside them. With a
    recording, the poses go to its companion ``.physics.rrd`` file.

    Raises:
        SimulationError: the body exploded (the files up to then are written).
    """
    from morphogen.physics.compile import compile_body

    request, embryo = result.request, result.embryo
    body = compile_body(embryo, bone=request.bone)
    poses = _pose_recorder(request, embryo, body, recording_id)
    try:
        behaviour = behave(embryo, scene, seconds=request.seconds, seed=request.seed,
                           body=body, dissolve_flesh=request.dissolve == "flesh",
                           muscles=request.muscles, progress=request.progress,
                           on_frame=poses)
    except BaseException:
        if poses is not None:  # the behaviour's error is the one to say, not the file's
            with contextlib.suppress(OutputError):
                poses.close()
        raise
    if poses is not None:
        poses.close()
    metrics = physics_summary(behaviour, scene=request.physics, dissolve=request.dissolve,
                              bone=request.bone, muscles=request.muscles)
    result.files.update(write_physics(behaviour, metrics, out))
    summary_path = result.files["summary"]
    result.physics = metrics
    if poses is not None:
        result.files["poses"], result.poses = poses.path, poses.poses
    if metrics["nan_or_explosion"]:
        raise SimulationError(
            f"physical phase: the body exploded at t = {metrics['sim_seconds']:g} s (a cell "
            "faster than physics.explosion_speed = "
            f"{embryo.genome.physics.explosion_speed:g}, a non-finite position, or a cell "
            f"fallen through the floor); fastest cells {metrics['exploded_cells']}. "
            f"{summary_path} and {out / 'physics.npz'} hold the run up to then; try a "
            "smaller physics.dt or stiffer solver settings", step=metrics["steps"],
            cells=metrics["exploded_cells"])
    if not extras.has("plot"):
        result.notes.append(extras.skipped("pictures track.png, pose.png", "plot"))
        return
    from morphogen.physics.pictures import pose_png, track_png

    result.files["track"] = track_png(behaviour, out / "track.png")
    result.files["pose"] = pose_png(behaviour, out / "pose.png")


def _pose_recorder(request: RunRequest, embryo: Any, body: Any,
                   recording_id: str | None) -> Any:
    """The recorder of the physical phase's poses of ``body`` (the embryo's compiled
    body), beside the run's recording; or None."""
    if request.rerun is None or recording_id is None:
        return None
    from morphogen.record.physics import PoseRecorder, companion_path

    s = embryo.genome.physics
    return PoseRecorder(companion_path(request.rerun), recording_id=recording_id,
                        tissue=body.tissue, radius=s.cell_radius * s.cell_size)


def jsonable(value: Any) -> Any:
    """``json.dumps``'s ``default``: numpy scalars and arrays as plain values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
