"""One evaluation: develop a genome, let it behave in a task's scene, score it.

:func:`evaluate` is the whole unit of work of sweeps and searches, usable
without Dask. It grows and walks through the stages of ``morphogen run``
(:mod:`morphogen.pipeline`: :func:`~morphogen.pipeline.develop`,
:func:`~morphogen.pipeline.behave`), so that a row's metrics are those a run of
the same genome, seed and scene writes to ``summary.json``, bit for bit. Its
inputs travel as plain data (:class:`EvalSpec`: the genome file's mapping,
overrides, seed, scene mapping, fitness name) because the
genome model is built dynamically and cannot be pickled; the worker
validates the genome itself. A genome that fails to validate, develop or
behave gives a recorded failure (``status`` ``failed`` or ``unstable`` and the
error), never an exception.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: Metrics of the behaviour run copied into every result row (see BehaviourResult
#: and :func:`morphogen.physics.metrics.summarize`): m, dimensionless, a count
#: (``steps_reached``, empty without stairs) and flags (:data:`FLAG_METRICS`).
METRICS = ("distance", "straightness", "moved", "path_length", "com_final_height",
           "climb", "climb_max", "steps_reached", "body_length", "ball_displacement",
           "nan_or_explosion")
#: The metrics that are booleans (``moved``: the body's COM went at least a quarter
#: of its body length; its straightness is meaningful).
FLAG_METRICS = frozenset({"moved", "nan_or_explosion"})
#: The metrics that are whole numbers.
COUNT_METRICS = frozenset({"steps_reached"})


def row_value(name: str, value: Any) -> float | int | bool | None:
    """A metric as a result-row cell: bool, int or float (None stays None)."""
    if name in FLAG_METRICS:
        return bool(value)
    if value is None:
        return None
    return int(value) if name in COUNT_METRICS else float(value)


@dataclass(frozen=True)
class EvalSpec:
    """Everything one evaluation needs, as plain (picklable) data.

    Attributes:
        key: unique name of the evaluation in its sweep or search.
        genome: the genome file's data (a mapping, as ``yaml.safe_load`` gives).
        overrides: ``(dotted path, value)`` pairs applied to ``genome`` in order.
        seed: seed of development and of the physical phase.
        scene: scene mapping (``Scene.model_dump()``) or preset name.
        fitness: name of the fitness function (search registry).
        seconds: simulated seconds of the physical phase, s.
        source: the genome file's name, for error messages.
    """

    key: str
    genome: Mapping[str, Any]
    overrides: tuple[tuple[str, Any], ...] = ()
    seed: int = 0
    scene: Mapping[str, Any] | str = "floor"
    fitness: str = "straightness"
    seconds: float = 10.0
    source: str = "<genome>"


def _error_text(exc: BaseException) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= 400 else text[:397] + "..."


def _new_row(spec: EvalSpec) -> dict[str, Any]:
    row: dict[str, Any] = {"key": spec.key, "status": "failed", "fitness": math.nan,
                           "n_cells": 0, "error": "", "develop_s": 0.0, "behave_s": 0.0,
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    row.update({m: None for m in METRICS})
    return row


def _record_error(row: dict[str, Any], spec: EvalSpec, stage: str, exc: BaseException) -> None:
    from morphogen.errors import GenomeError, UsageError

    if stage == "genome" and isinstance(exc, (GenomeError, UsageError)):
        text = str(exc).replace("\n  <genome mapping>: ", "; ").replace(
            "<genome mapping>", f"{spec.source} with its overrides")
        row["error"] = " ".join(text.split())[:400]
    else:
        row["error"] = f"{stage} (seed {spec.seed}): {_error_text(exc)}"


def _data(spec: EvalSpec) -> Any:
    """The spec's genome data with its overrides (a plain copy)."""
    from morphogen.search.paths import apply_overrides

    return apply_overrides(spec.genome, list(spec.overrides))


def _load(spec: EvalSpec, data: Any = None) -> Any:
    """The spec's genome with its overrides (``data``: :func:`_data`'s, when at hand),
    validated (raises GenomeError, UsageError)."""
    from morphogen.genome import load_genome
    from morphogen.search.tasks import registry

    registry().get_fitness(spec.fitness)
    return load_genome(_data(spec) if data is None else data)


#: Embryos born in this process (a worker), by what their development read (see
#: :func:`development_key`), most recent last: a search that varies only what is
#: read after birth (the physics, the gaits) grows each seed once per worker.
_BORN: OrderedDict[str, Any] = OrderedDict()
#: How many born embryos a process keeps: enough for a search over up to 64 development
#: seeds (``--repeats``) to grow each seed once per worker (a cache smaller than the
#: seeds a generation cycles through would miss every time); a quadruped embryo
#: holds about 0.2 MB of arrays.
BORN_CACHE = 64


def development_key(data: Any, seed: int) -> str:
    """What a development reads, as text: genome ``data``'s (version 2, with its
    overrides) ``dimensions`` and ``development`` section, and the ``seed``. Two
    evaluations with the same key grow the same embryo, bit for bit; the body,
    controller and physics sections are read after birth."""
    from morphogen.migrate import is_v1, migrate
    from morphogen.search.paths import plain

    data = migrate(data) if is_v1(data) else plain(data)
    return json.dumps([data.get("dimensions"), data.get("development"), seed],
                      sort_keys=True)


def _born(key: str, genome: Any, seed: int) -> Any:
    """The embryo of the validated ``genome`` at ``seed``: grown, or, when this
    process has grown one with the same :func:`development_key` ``key``, that one
    with this genome's gaits and physics (a copy: the kept embryo is never handed
    out)."""
    from morphogen import pipeline

    kept = _BORN.get(key)
    if kept is None:
        kept = _BORN[key] = pipeline.develop(genome, seed=seed)
        while len(_BORN) > BORN_CACHE:
            _BORN.popitem(last=False)
    else:
        _BORN.move_to_end(key)
    return _reborn(kept, genome)


def _reborn(embryo: Any, genome: Any) -> Any:
    """A copy of a born ``embryo`` (its arrays copied) carrying ``genome``: its body
    is compiled under it (:func:`morphogen.physics.compile_body`), with ``genome``'s
    gaits and physics."""
    return dataclasses.replace(
        embryo, positions=embryo.positions.copy(), links=embryo.links.copy(),
        cell_type=embryo.cell_type.copy(), module=embryo.module.copy(),
        gradients={k: v.copy() for k, v in embryo.gradients.items()},
        columns={k: v.copy() for k, v in embryo.columns.items()},
        genome=genome)


def _behave_and_score(spec: EvalSpec, embryo: Any, row: dict[str, Any]) -> None:
    """Fill ``row`` from the born ``embryo``: its behaviour, metrics and fitness.

    Raises:
        whatever the physical phase or the fitness raises (the caller records it).
    """
    from morphogen import pipeline
    from morphogen.search.tasks import registry

    fitness = registry().get_fitness(spec.fitness)
    row["n_cells"] = int(embryo.n_cells)
    t0 = time.perf_counter()
    scene: Any = dict(spec.scene) if isinstance(spec.scene, Mapping) else spec.scene
    result = pipeline.behave(embryo, scene, seconds=spec.seconds, seed=spec.seed)
    row["behave_s"] = time.perf_counter() - t0
    metrics = result.metrics
    for m in METRICS:
        row[m] = row_value(m, metrics.get(m))
    if metrics.get("nan_or_explosion"):
        row["status"] = "unstable"
        row["error"] = (f"physics: NaN or explosion before {spec.seconds:g} s "
                        f"(stopped at {metrics.get('sim_seconds', 0):.3g} s)")
        return
    value = float(fitness.function(metrics, result))
    if not math.isfinite(value):
        raise ValueError(f"fitness {spec.fitness} is not finite ({value!r})")
    row["fitness"] = value
    row["status"] = "ok"


def evaluate_spec(spec: EvalSpec) -> dict[str, Any]:
    """Run one evaluation; a plain dict row (never raises for a bad genome).

    Returns:
        ``key``, ``status`` (``ok``; ``unstable``: the physics blew up, NaN or
        explosion; ``failed``: the genome did not validate, develop or
        behave), ``fitness`` (float, NaN unless ok), the :data:`METRICS`
        (m, dimensionless), ``n_cells``, ``error`` (one line, '' if none),
        ``develop_s`` and ``behave_s`` (wall seconds; ``develop_s`` is about 0
        when this process had grown the embryo already, see
        :func:`development_key`), ``worker`` (host:pid).
    """
    row = _new_row(spec)
    stage = "genome"
    try:
        data = _data(spec)
        key = development_key(data, spec.seed)
        genome = _load(spec, data)
        stage = "develop"
        t0 = time.perf_counter()
        embryo = _born(key, genome, spec.seed)
        row["develop_s"] = time.perf_counter() - t0
        stage = "behave"
        _behave_and_score(spec, embryo, row)
    except Exception as exc:  # recorded, not raised: one bad genome must not stop a sweep
        _record_error(row, spec, stage, exc)
    return row


def evaluate_family(specs: Sequence[EvalSpec]) -> list[dict[str, Any]]:
    """Run evaluations of one seed whose genomes share a development prefix
    (:mod:`morphogen.fork`): the prefix grows once, each genome from there.

    The rows are those :func:`evaluate_spec` gives for each spec, in order
    (the embryos are the same, bit for bit), except ``develop_s``: the first
    valid spec's includes the shared prefix, the others' only their own growth.
    A spec whose genome does not validate is a failed row; when the genomes
    may not share a prefix, each is grown from one cell.
    """
    from morphogen import fork, pipeline
    from morphogen.errors import GenomeError

    seeds = sorted({spec.seed for spec in specs})
    if len(seeds) > 1:
        raise ValueError(f"evaluate_family: one seed per family, got {seeds}")
    rows = [_new_row(spec) for spec in specs]
    genomes: dict[int, Any] = {}
    for i, spec in enumerate(specs):
        try:
            genomes[i] = _load(spec)
        except Exception as exc:
            _record_error(rows[i], spec, "genome", exc)
    prefix: fork.Prefix | None = None
    t_prefix = 0.0
    if len(genomes) > 1:
        t0 = time.perf_counter()
        try:
            prefix = fork.shared_prefix(list(genomes.values()), seed=seeds[0])
        except GenomeError:  # genomes that may not share a prefix: each from one cell
            prefix = None
        except Exception as exc:  # as each run from one cell would fail: every row records it
            for i in genomes:
                _record_error(rows[i], specs[i], "develop", exc)
            return rows
        t_prefix = time.perf_counter() - t0
    for i, genome in genomes.items():
        spec, row, stage = specs[i], rows[i], "develop"
        try:
            t0 = time.perf_counter()
            sim = fork.start_from(prefix, pipeline.simulation(genome, seed=spec.seed))
            embryo = pipeline.grow(sim)
            row["develop_s"] = time.perf_counter() - t0 + t_prefix
            t_prefix = 0.0
            stage = "behave"
            _behave_and_score(spec, embryo, row)
        except Exception as exc:  # recorded, not raised
            _record_error(row, spec, stage, exc)
    return rows


def evaluate(genome: Any, *, task: str = "walk", seconds: float = 10.0, seed: int = 0,
             overrides: Sequence[tuple[str, Any]] = (), fitness: str | None = None,
             key: str = "0") -> dict[str, Any]:
    """Develop, behave and score one genome, without Dask.

    Args:
        genome: a genome file path or the file's data (a mapping).
        task: a task name (``walk``, ``stairs``, ``kick``, a plugin's), a
            scene preset (``floor``, ``stairs``, ``ball``) or a scene file.
        seconds: simulated seconds of the physical phase, s.
        seed: development and physics seed.
        overrides: ``(dotted path, value)`` pairs set on the genome data.
        fitness: fitness function name; default: the task's.
        key: the row's key.

    Returns:
        The result row of :func:`evaluate_spec`, plus ``task`` and
        ``fitness_name``.

    Raises:
        GenomeError: an unreadable genome file (a genome that fails to
        validate after the overrides is a failed row instead).
        UsageError: an unknown task or fitness.
    """
    from morphogen.search.tasks import registry

    source = "<genome mapping>"
    if not isinstance(genome, Mapping):
        from morphogen.search.paths import read_genome_data

        source = str(genome)
        genome, _ = read_genome_data(genome)
    label, scene, fit = registry().resolve(task, fitness)
    spec = EvalSpec(key=key, genome=genome, overrides=tuple(overrides), seed=seed,
                    scene=scene, fitness=fit, seconds=seconds, source=source)
    row = evaluate_spec(spec)
    row["task"], row["fitness_name"] = label, fit
    return row
