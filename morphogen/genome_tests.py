"""Run a genome's ``expect:`` block over its seeds; report as a table or JUnit XML.

:func:`run_expectations` grows the genome once per seed (in ``workers``
processes), evaluates every check on each embryo and returns a
:class:`GenomeReport`; ``morphogen test`` prints :func:`format_report` and
writes :func:`write_junit`, the pytest plugin turns each check into a test
item; :func:`check_embryo` runs a block's checks on one embryo already grown
(a notebook's). With a snapshot folder, each seed's embryo is also digested
(:mod:`morphogen.snapshot`) so that a later run can say what changed. The
embryos grow through the stages of ``morphogen run``
(:func:`morphogen.pipeline.develop`, :func:`morphogen.pipeline.snapshot`): a
digest here is that of the run's ``embryo.npz``.
"""

from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from morphogen.expect import CheckReport, Outcome


@dataclass
class GenomeReport:
    """A genome's expectations over its seeds.

    Attributes:
        path: the genome file (or a label for a mapping).
        name: the genome's ``name``.
        seeds: the seeds grown.
        checks: one :class:`CheckReport` per check, in the block's order.
        seconds: wall time, s.
        embryos: seed -> the snapshot record of its embryo (see
            :func:`morphogen.snapshot.record`), when asked for.
    """

    path: str
    name: str
    seeds: list[int]
    checks: list[CheckReport]
    seconds: float = 0.0
    embryos: dict[int, dict[str, Any]] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)


def unique_labels(checks: Sequence[Any]) -> list[str]:
    """The checks' labels, a repeated one numbered (``cells(min=1) #2``)."""
    out: list[str] = []
    for check in checks:
        label = check.label()
        n = sum(1 for other in out if other == label or other.startswith(label + " #"))
        out.append(label if n == 0 else f"{label} #{n + 1}")
    return out


def _grow_and_check(source: Any, seed: int, snapshot: bool, plugins: Sequence[Any] = ()
                    ) -> tuple[dict[str, Outcome | str], dict[str, Any] | None]:
    """Grow ``source`` with ``seed``; every check's outcome (or the error it
    raised, as text) by label, and the embryo's snapshot record if asked."""
    from morphogen import pipeline
    from morphogen.errors import MorphogenError
    from morphogen.genome import load_genome
    from morphogen.registry import PluginRegistry

    registry = PluginRegistry(plugins)
    genome = load_genome(source, registry=registry)
    labels = unique_labels(genome.expect.checks)
    try:
        embryo = pipeline.develop(genome, seed=seed, plugins=plugins)
    except MorphogenError as exc:
        return {label: f"development failed: {exc}" for label in labels}, None
    out = _checks(embryo, genome.expect.checks, registry)
    return out, pipeline.snapshot(embryo) if snapshot else None


def _checks(embryo: Any, checks: Sequence[Any], registry: Any) -> dict[str, Outcome | str]:
    """Every check's outcome on ``embryo`` (or the error it raised, as text) by label."""
    kinds = {k.name: k for k in registry.expectation_kinds()}
    out: dict[str, Outcome | str] = {}
    for label, check in zip(unique_labels(checks), checks, strict=True):
        try:
            out[label] = kinds[check.kind].check(embryo, check)
        except Exception as exc:  # a failing check is reported, not fatal to the others
            out[label] = f"{type(exc).__name__}: {exc}"
    return out


def check_embryo(embryo: Any, plugins: Sequence[Any] = ()) -> dict[str, Outcome | str]:
    """The checks of the ``expect:`` block of the genome ``embryo`` grew from, on
    this one embryo: label -> :class:`Outcome` (or the error a check raised, as
    text). ``plugins``: those the embryo was grown with (their kinds too).

    Raises:
        GenomeError: the embryo's genome has no ``expect:`` block.
    """
    from morphogen.errors import GenomeError
    from morphogen.registry import PluginRegistry

    expect = getattr(embryo.genome, "expect", None)
    if expect is None:
        name = getattr(embryo.genome, "name", "") or "the embryo's genome"
        raise GenomeError(f"{name}: no expect: block (nothing to check)")
    return _checks(embryo, expect.checks, PluginRegistry(plugins))


def run_expectations(source: str | os.PathLike | dict[str, Any], *,
                     seeds: int | Sequence[int] | None = None, workers: int = 1,
                     snapshot: bool = False, plugins: Sequence[Any] = (),
                     client: Any = None,
                     on_seed: Callable[[int, int], None] | None = None) -> GenomeReport:
    """Grow a genome over the seeds of its ``expect:`` block and run its checks.

    Args:
        source: a genome file or mapping with an ``expect:`` block.
        seeds: instead of the block's seeds: a count n (0..n-1) or a list.
        workers: processes growing seeds at once (1: in this process).
        snapshot: also return each embryo's snapshot record.
        plugins: extra plugin objects (as for ``develop(plugins=...)``; their
            expectation kinds too); with them the seeds grow in this process.
        client: a ``distributed.Client``: the seeds grow as Dask tasks on its
            cluster instead (``workers`` is then ignored).
        on_seed: called with (seeds done, seeds in all) after each seed.

    Raises:
        GenomeError: a bad genome, or one without an ``expect:`` block.
    """
    import time

    from morphogen.errors import GenomeError
    from morphogen.genome import load_genome

    t0 = time.perf_counter()
    genome = load_genome(source, plugins=tuple(plugins))
    where = str(source) if isinstance(source, (str, os.PathLike)) else "<genome mapping>"
    if genome.expect is None:
        raise GenomeError(f"{where}: no expect: block (nothing to test)")
    block = genome.expect
    chosen = block.seed_list() if seeds is None else (
        list(range(seeds)) if isinstance(seeds, int) else list(seeds))
    labels = unique_labels(block.checks)
    reports = [CheckReport(label, check.kind,
                           block.quorum if check.quorum is None else check.quorum)
               for label, check in zip(labels, block.checks, strict=True)]
    result = GenomeReport(path=where, name=genome.name, seeds=chosen, checks=reports)
    portable = str(source) if isinstance(source, (str, os.PathLike)) else source
    jobs = [(portable, s, snapshot, tuple(plugins)) for s in chosen]
    if client is not None and not plugins:
        futures = client.map(_grow_and_check, *zip(*jobs, strict=True), pure=False)
        _collect(result, chosen, (f.result() for f in futures), on_seed)
    elif workers > 1 and len(jobs) > 1 and not plugins:
        with ProcessPoolExecutor(min(workers, len(jobs))) as pool:
            done = pool.map(_grow_and_check, *zip(*jobs, strict=True))
            _collect(result, chosen, done, on_seed)
    else:
        _collect(result, chosen, (_grow_and_check(*job) for job in jobs), on_seed)
    result.seconds = time.perf_counter() - t0
    return result


def _collect(result: GenomeReport, seeds: list[int], done: Any,
             on_seed: Callable[[int, int], None] | None) -> None:
    by_label = {c.label: c for c in result.checks}
    for k, (seed, (outcomes, record)) in enumerate(zip(seeds, done, strict=True)):
        for label, outcome in outcomes.items():
            if isinstance(outcome, Outcome):
                by_label[label].outcomes[seed] = outcome
            else:
                by_label[label].errors[seed] = outcome
        if record is not None:
            result.embryos[seed] = record
        if on_seed is not None:
            on_seed(k + 1, len(seeds))


def format_report(report: GenomeReport) -> str:
    """A markdown table: one row per check, passes / seeds, quorum, the values (their
    range, or the first failing one), the failing seeds."""
    lines = [f"{report.path} ({report.name or 'unnamed'}): seeds "
             f"{_seed_text(report.seeds)}, {report.seconds:.1f} s",
             "| check | kind | passed | quorum | values (or the first failure) | failing seeds |",
             "|---|---|---:|---:|---|---|"]
    for c in report.checks:
        failing = c.failing()
        shown = "; ".join(f"{s}: {v}" for s, v in list(failing.items())[:6])
        if len(failing) > 6:
            shown += f"; ... ({len(failing) - 6} more)"
        mark = "ok" if c.passed else "FAIL"
        lines.append(f"| {c.label} | {c.kind} | {c.passes}/{c.seeds} {mark} | "
                     f"{c.quorum:.0%} | {c.worst()} | {shown or '-'} |")
    return "\n".join(lines)


def _seed_text(seeds: list[int]) -> str:
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))


def write_junit(reports: Sequence[GenomeReport], path: str | os.PathLike) -> None:
    """JUnit XML: a test suite per genome, a test case per check (failed when it
    misses its quorum, with the failing seeds and values)."""
    from morphogen.atomic import atomic_write_text

    root = ET.Element("testsuites", name="morphogen test")
    for report in reports:
        failures = sum(not c.passed for c in report.checks)
        suite = ET.SubElement(root, "testsuite", name=report.name or report.path,
                              tests=str(len(report.checks)), failures=str(failures),
                              errors="0", time=f"{report.seconds:.3f}",
                              file=report.path)
        for c in report.checks:
            case = ET.SubElement(suite, "testcase", classname=report.name or report.path,
                                 name=c.label)
            if not c.passed:
                failing = "; ".join(f"seed {s}: {v}" for s, v in c.failing().items())
                node = ET.SubElement(case, "failure", message=(
                    f"{c.passes}/{c.seeds} seeds passed, quorum {c.quorum:.0%}"))
                node.text = failing
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode", xml_declaration=True)
    atomic_write_text(Path(path), text + "\n")


def progress_line(prefix: str) -> Callable[[int, int], None] | None:
    """An ``on_seed`` that redraws a progress line on a terminal (None in logs)."""
    if not sys.stderr.isatty():
        return None

    def show(done: int, total: int) -> None:
        end = "\n" if done == total else ""
        sys.stderr.write(f"\r{prefix}: {done}/{total} seeds{end}")
        sys.stderr.flush()

    return show
