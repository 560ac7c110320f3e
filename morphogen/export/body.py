"""A run's body as MJCF or URDF: ``morphogen export RUN_DIR --mjcf FILE | --urdf FILE``.

The run's folder holds the embryo (``embryo.npz``) and ``genome.yaml`` (the
genome as it ran): :func:`~morphogen.physics.compile.compile_body` compiles the
body from them, as the run did. The body is laid out as the
physical phase lays it out for behaviour seed ``seed`` (the run's own seed by
default: the same placement and jitter as its walk), then written by
:mod:`morphogen.physics.mjcf` (the whole body) or :mod:`morphogen.physics.urdf`
(its skeleton).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from morphogen.errors import GenomeError, UsageError

GENOME_FILE = "genome.yaml"


def export_body(run_dir: str | os.PathLike[str], path: str | os.PathLike[str], *,
                kind: str, seed: int | None = None) -> Path:
    """Write the run's laid-out body to ``path`` as ``kind`` (``"mjcf"`` or ``"urdf"``).

    Raises:
        UsageError: no such run folder, no embryo or genome in it, an embryo without
            tissues (its genome has no structure plugin), or a 2D embryo.
    """
    from morphogen.embryo import Embryo
    from morphogen.errors import MorphogenError
    from morphogen.genome import load_genome
    from morphogen.physics.compile import compile_body
    from morphogen.physics.plan import make_plan

    run_dir = Path(run_dir)
    if not (run_dir / "embryo.npz").is_file():
        raise UsageError(f"{run_dir}: no embryo.npz in it (expected the --out folder of "
                         "morphogen run)")
    if not (run_dir / GENOME_FILE).is_file():
        raise UsageError(f"{run_dir}: no {GENOME_FILE} in it (written by morphogen run since "
                         "the export of bodies; run the genome again)")
    try:
        embryo = Embryo.load(run_dir)
        genome = load_genome(run_dir / GENOME_FILE)
    except (OSError, ValueError) as exc:
        raise UsageError(f"{run_dir}: not a readable run ({exc})") from None
    except GenomeError as exc:
        raise UsageError(str(exc)) from None
    embryo.genome = genome
    try:
        body = compile_body(embryo, genome)
    except MorphogenError as exc:
        raise UsageError(f"{run_dir}: the embryo has no body to export ({exc})") from None
    settings = genome.physics
    rng = np.random.default_rng(embryo.seed if seed is None else seed)
    plan = make_plan(body, settings, dissolve_flesh=False, rng=rng)
    name = f"{genome.name or 'morphogen'} seed {embryo.seed}"
    if kind == "mjcf":
        from morphogen.physics.mjcf import write_mjcf

        return write_mjcf(path, plan, settings, schedules=body.schedules, model=name,
                          group_names=body.group_names)
    if kind == "urdf":
        from morphogen.physics.urdf import write_urdf

        return write_urdf(path, plan, settings, robot=name)
    raise ValueError(f"kind {kind!r}: expected 'mjcf' or 'urdf'")
