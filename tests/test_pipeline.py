"""One pipeline: ``morphogen run``, a sweep's evaluation, ``morphogen test`` and
:func:`morphogen.trial` grow and walk a genome through the same stages, so they give
the same embryo and the same metrics, bit for bit.

The genome is a blob of 18 cells with a body (flesh) and a physics section of its
own (2 substeps, not the default 4: a path that walked it under the default physics
would measure other metrics); it walks 0.2 s. The stages are those of every genome,
and the tests cost little.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest
import yaml

import morphogen
from morphogen import pipeline

ROOT = Path(__file__).resolve().parents[1]
SEED = 1
SECONDS = 0.2
GENOME = {"schema_version": 2, "name": "small body", "dimensions": 3,
          "development": {"limits": {"max_steps": 60, "max_cells": 20},
                          "modules": {"body": {"sa": {"p": 0.05}}}},
          "body": {"body": {"connected": True}},
          "physics": {"substeps": 2}}


@pytest.fixture(scope="module")
def genome_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("genome") / "small_body.yaml"
    path.write_text(yaml.safe_dump(GENOME, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def ran(genome_file, tmp_path_factory) -> pipeline.RunResult:
    """``morphogen run small_body.yaml --seed 1 --physics floor --seconds 0.2 --out DIR``,
    without its pictures (drawn as without matplotlib: they cost more than the rest,
    and tests/test_physics.py checks them)."""
    from morphogen import extras

    out = tmp_path_factory.mktemp("run")
    request = morphogen.RunRequest(genome_file, seed=SEED, out=out, physics="floor",
                                   seconds=SECONDS, progress=False)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(extras, "has", lambda extra: extra != "plot")
        return morphogen.run(request)


def test_morphogen_run_is_the_pipelines_run():
    assert morphogen.run is pipeline.run and morphogen.RunRequest is pipeline.RunRequest
    assert morphogen.trial is pipeline.trial


def test_a_sweeps_metrics_are_those_the_run_wrote_bit_for_bit(ran, genome_file):
    from morphogen.search import evaluate
    from morphogen.search.evaluation import METRICS, row_value

    written = json.loads(ran.files["summary"].read_text())["physics"]
    row = evaluate(genome_file, task="floor", seconds=SECONDS, seed=SEED)
    assert row["status"] == "ok", row["error"]
    assert row["n_cells"] == ran.embryo.n_cells > 1
    assert {m: repr(row[m]) for m in METRICS} == {
        m: repr(row_value(m, written[m])) for m in METRICS}
    assert written["distance"] != 0.0  # a walk was measured, not a default
    other = evaluate(genome_file, task="floor", seconds=SECONDS, seed=SEED,
                     overrides=[("physics.substeps", 4)])
    assert other["distance"] != row["distance"], "the genome's physics counts"


def test_a_trial_gives_the_runs_embryo_and_metrics(ran):
    tried = morphogen.trial(GENOME, seed=SEED, scene="floor", seconds=SECONDS)
    assert pipeline.snapshot(tried.embryo)["digest"] == pipeline.snapshot(ran.embryo)["digest"]
    kept = {k: v for k, v in ran.physics.items() if k not in ("scene", "controls",
                                                              "wall_seconds")}
    assert {k: repr(tried.metrics[k]) for k in kept} == {k: repr(v) for k, v in kept.items()}


def test_morphogen_tests_digest_is_that_of_the_runs_embryo_file(ran):
    from morphogen.embryo import Embryo
    from morphogen.genome_tests import run_expectations
    from morphogen.snapshot import record

    report = run_expectations({**GENOME, "expect": {"seeds": [SEED], "checks": [
        {"kind": "cells", "min": 1}]}}, snapshot=True)
    assert report.passed
    on_disk = Embryo.load(ran.request.out)
    assert "column_tissue" not in on_disk.columns and "tissue" in on_disk.columns
    assert report.embryos[SEED]["digest"] == record(on_disk)["digest"]
    assert report.embryos[SEED]["digest"] == pipeline.snapshot(ran.embryo)["digest"]


#: The environment variables the package reads: how libraries are configured (the
#: compiled kernels, the Delaunay library, the browser, the rerun viewer and its log,
#: the display), never a permission; a permission travels in the request.
CONFIGURATION = {"MORPHOGEN_NUMBA", "MORPHOGEN_DELAUNAY", "MORPHOGEN_CHROMIUM",
                 "RERUN_CLI_PATH", "RUST_LOG", "DISPLAY", "WAYLAND_DISPLAY",
                 "MORPHOGEN_THREADS", "NUMBA_NUM_THREADS", "NUMBA_THREADING_LAYER"}


def _environment_reads(tree: ast.AST) -> set[str]:
    """The names of the environment variables ``tree`` reads or sets (``?`` for a name
    that is not a literal)."""
    def environ(node: ast.AST) -> bool:
        return isinstance(node, ast.Attribute) and node.attr == "environ"

    def name(node: ast.AST) -> str:
        return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) \
            else "?"

    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and environ(node.value):
            found.add(name(node.slice))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and (
                environ(node.func.value) or node.func.attr == "getenv") and node.args:
            found.add(name(node.args[0]))
        elif isinstance(node, ast.Compare) and any(environ(c) for c in node.comparators):
            found.add(name(node.left))
    return found


def test_no_permission_reaches_a_stage_through_the_environment():
    sample = ast.parse('os.environ["A"]; os.environ.get("B", ""); os.getenv(x); "C" in os.environ')
    assert _environment_reads(sample) == {"A", "B", "C", "?"}
    texts = {path.relative_to(ROOT).as_posix(): path.read_text()
             for path in [*(ROOT / "morphogen").rglob("*.py"), *(ROOT / "plugins").rglob("*.py")]}
    read = {p: _environment_reads(ast.parse(text)) for p, text in texts.items()
            if "environ" in text or "getenv" in text}
    unexpected = {p: sorted(names - CONFIGURATION) for p, names in read.items()
                  if names - CONFIGURATION}
    assert not unexpected, f"environment variables beyond configuration: {unexpected}"
    assert set().union(*read.values()) >= {"MORPHOGEN_NUMBA", "MORPHOGEN_DELAUNAY"}


def test_a_picture_by_tissue_needs_a_body_section(genome_file, tmp_path, capsys):
    """``--color-by tissue`` draws the compiled tissues of a genome with a body section;
    a genome without one is refused before it grows, naming the section."""
    from morphogen.cli import main

    picture = tmp_path / "tissues.png"
    assert main(["run", str(genome_file), "--steps", "20", "--png", str(picture),
                 "--color-by", "tissue", "--quiet"]) == 0
    assert picture.stat().st_size > 0
    assert main(["run", "blob", "--steps", "5", "--png", str(tmp_path / "b.png"),
                 "--color-by", "tissue", "--quiet"]) == 2
    assert "body section names no module" in capsys.readouterr().err


def test_a_request_takes_its_paths_as_strings(genome_file, tmp_path):
    request = morphogen.RunRequest(str(genome_file), seed=SEED, out=str(tmp_path / "run"),
                                   png=str(tmp_path / "run" / "p.png"), progress=False)
    assert request.out == tmp_path / "run" and isinstance(request.png, Path)
    assert request.rerun is None
    result = morphogen.run(request)
    assert result.files["npz"] == tmp_path / "run" / "embryo.npz"
    assert result.files["npz"].is_file()
