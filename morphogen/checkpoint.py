"""Checkpoints of a development run: the whole state, written atomically, read safely.

A checkpoint holds everything a run's future depends on: positions and
every per-cell column, the link graph (links, the skin reference, its build
step), the random generator's state, the step, the integrator's counters and
step-size memory, the FIRE state when settling by minimisation, and the
stop reason once development has ended (a run resumed from there goes
straight to what follows development: its physical phase, which restarts
from the born body and, being deterministic, gives the same result). Caches
(link lengths, adhesion tables, gradient and GRN memos) are not saved: they
are recomputed from the state to the same values. So a run resumed from a
checkpoint grows the same embryo, bit for bit, as the run never stopped.

The file is one ``.npz`` (no pickles: ``allow_pickle=False``) with a JSON
``meta`` entry, written to a temporary file in the same folder and renamed
over the old checkpoint, so a run killed while writing leaves the previous
checkpoint whole.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from morphogen.atomic import atomic_savez
from morphogen.errors import MorphogenError

if TYPE_CHECKING:
    from morphogen.scheduler import Simulation

FORMAT = 1
FILE_NAME = "checkpoint.npz"


class CheckpointError(MorphogenError):
    """A checkpoint file is missing, damaged, or of another run."""


def genome_digest(genome: Any) -> str:
    """SHA-256 of the loaded genome's canonical JSON (what a checkpoint belongs to).

    Plugin blocks that are off (None) are left out: the entry a recorder adds
    (``rerun``, when a run records) changes nothing of the run's future, so a
    run recorded with ``--rerun`` resumes without it."""
    data = genome.model_dump(mode="json")
    development = data["development"]
    development["behaviours"] = {k: v for k, v in (development.get("behaviours") or {}).items()
                                 if v is not None}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode("utf-8")).hexdigest()


def save(sim: Simulation, path: str | os.PathLike[str]) -> Path:
    """Write the run's whole state to ``path`` (see the module)."""
    arrays, meta = capture(sim)
    arrays["meta"] = np.array(json.dumps(meta))
    return atomic_savez(path, compressed=False, **arrays)


def capture(sim: Simulation, *, digest: str | None = None
            ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The run's Data (:class:`morphogen.data.Data`) in memory, its caches left out:
    the arrays (copies) and the meta that :func:`save` writes, and :func:`apply`
    puts into a run. ``digest``: the genome's :func:`genome_digest`, when the caller
    has it (a capture every step)."""
    data = sim.data
    state = data.state
    arrays: dict[str, np.ndarray] = {"positions": state.positions.copy()}
    arrays.update({f"column {name}": state.column(name).copy() for name in state.columns})
    graph = data.graph
    if graph is not None:
        arrays["graph links"] = graph.links.copy()
        arrays["graph reference"] = graph.reference.copy()
        built_with = graph.memo("links").get("module")
        if built_with is not None:
            arrays["graph module"] = np.array(built_with)
    fire = data.fire
    if fire is not None and fire.velocity is not None:
        arrays["fire velocity"] = fire.velocity.copy()
    meta = {
        "format": FORMAT, "genome": digest or genome_digest(sim.model.genome),
        "seed": data.seed, "step": data.step, "born": data.born,
        "last_speed": data.last_speed, "stop_reason": data.stop_reason,
        "n": state.n, "next_id": state.next_id,
        "columns": list(state.columns),
        "rng": data.rng.bit_generator.state,
        "graph": None if graph is None else {"n_cells": graph.n_cells,
                                             "built_step": graph.built_step},
        "integrator": data.integrator.memory(graph),
        "fire": None if fire is None else {"step": fire.step, "alpha": fire.alpha,
                                           "downhill": fire.downhill,
                                           "iterations": fire.iterations},
    }
    return arrays, json.loads(json.dumps(meta))  # the meta as the file would give it back


def load(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The arrays and meta of a checkpoint file.

    Raises:
        CheckpointError: missing, truncated or not a checkpoint (the file named).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays.pop("meta")))
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no checkpoint (run with --checkpoint-every N "
                              "to write one)") from None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a morphogen checkpoint of format {FORMAT}")
    return arrays, meta


def restore(sim: Simulation, path: str | os.PathLike[str]) -> None:
    """Put the state of the checkpoint at ``path`` into a new run of the same genome and seed.

    Raises:
        CheckpointError: the file is bad, or belongs to another genome or seed.
    """
    arrays, meta = load(path)
    if meta["genome"] != genome_digest(sim.model.genome) or meta["seed"] != sim.data.seed:
        raise CheckpointError(f"{path}: the checkpoint is of another genome or seed "
                              f"(seed {meta['seed']}); resume with the run's own genome file "
                              "and --seed")
    apply(sim, arrays, meta, source=str(path))


def apply(sim: Simulation, arrays: dict[str, np.ndarray], meta: dict[str, Any], *,
          source: str = "<state>") -> None:
    """Put a captured state (:func:`capture`, or a file's :func:`load`) into the new
    run ``sim``, whatever its genome (:func:`restore` checks that it is the run's own;
    :mod:`morphogen.fork` that the genomes agree on everything the state depends on).

    Raises:
        CheckpointError: the state's columns are not the run's, or its arrays are
        damaged (``source`` named).
    """
    from morphogen.neighbors import LinkGraph

    data = sim.data
    state = data.state
    if meta["columns"] != list(state.columns):
        raise CheckpointError(f"{source}: its columns differ from this run's plugins' "
                              "(a plugin was added or removed since)")
    n = int(meta["n"])
    try:
        state.reserve(n)
        state.n = n
        state.next_id = int(meta["next_id"])
        state.positions = arrays["positions"].copy()
        for name in state.columns:
            state.column(name)[...] = arrays[f"column {name}"]
    except (KeyError, ValueError) as exc:
        raise CheckpointError(f"{source}: damaged cell state ({exc})") from None
    data.step = int(meta["step"])
    data.stop_reason = str(meta.get("stop_reason", ""))
    data.born = bool(meta["born"])
    data.last_speed = float(meta["last_speed"])
    data.rng.bit_generator.state = meta["rng"]
    data.graph = None
    if meta["graph"] is not None:
        data.graph = LinkGraph(links=arrays["graph links"].copy(),
                               n_cells=int(meta["graph"]["n_cells"]),
                               reference=arrays["graph reference"].copy(),
                               built_step=int(meta["graph"]["built_step"]))
        if "graph module" in arrays:
            data.graph.memo("links")["module"] = arrays["graph module"].copy()
    data.integrator.restore_memory(meta["integrator"], data.graph)
    if data.fire is not None and meta["fire"] is not None:
        fire = data.fire
        velocity = arrays.get("fire velocity")
        fire.velocity = None if velocity is None else velocity.copy()
        fire.step, fire.alpha = float(meta["fire"]["step"]), float(meta["fire"]["alpha"])
        fire.downhill, fire.iterations = int(meta["fire"]["downhill"]), int(
            meta["fire"]["iterations"])
    data.forget_caches()
