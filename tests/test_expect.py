"""Genome expectations: the expect: block, morphogen test, JUnit, snapshots, pytest items."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
import yaml
from pydantic import Field

import morphogen
from morphogen import hookimpl
from morphogen.cli import main
from morphogen.errors import GenomeError
from morphogen.expect import CheckBase, ExpectationKind, Outcome, elongation
from morphogen.genome import load_genome
from morphogen.genome_tests import run_expectations
from morphogen.registry import PluginRegistry

ROOT = Path(__file__).resolve().parents[1]


def small_blob(tmp_path: Path, checks: list, name: str = "small", cells: int = 40,
               seeds: int | list[int] = 2) -> Path:
    """A fast genome (a blob of ``cells`` cells) with an expect: block."""
    genome = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    genome["name"] = name
    genome["development"].setdefault("limits", {})["max_cells"] = cells
    genome["expect"] = {"seeds": seeds, "checks": checks}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(genome, sort_keys=False))
    return path


@pytest.mark.parametrize("block, field", [
    ({"seeds": 2, "checks": [{"kind": "cels", "min": 1}]}, "expect.checks.0"),
    ({"seeds": 2, "checks": [{"kind": "cells", "min": 9, "max": 3}]}, "expect.checks.0"),
    ({"seeds": 2, "checks": [{"kind": "cells"}]}, "expect.checks.0"),
    ({"seeds": 2, "checks": []}, "expect.checks"),
    ({"seeds": 2, "quorum": 1.5, "checks": [{"kind": "cells", "min": 1}]}, "expect.quorum"),
    ({"seeds": [1, 1], "checks": [{"kind": "cells", "min": 1}]}, "expect"),
    ({"seeds": 2, "checks": [{"kind": "walks", "secs": 3}]},
     "expect.checks.0.secs: unknown key, did you mean 'seconds'"),
])
def test_bad_expectations_exit_2_naming_the_field(tmp_path, capsys, block, field):
    path = small_blob(tmp_path, [])
    genome = yaml.safe_load(path.read_text())
    genome["expect"] = block
    path.write_text(yaml.safe_dump(genome))
    assert main(["test", str(path)]) == 2
    err = capsys.readouterr().err
    assert field in err, err


def test_a_genome_without_expectations_is_a_usage_error(tmp_path, capsys):
    assert main(["test", str(ROOT / "genomes" / "blob.yaml"), "--seeds", "1"]) == 0
    plain = tmp_path / "plain.yaml"
    genome = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    genome.pop("expect")
    plain.write_text(yaml.safe_dump(genome))
    capsys.readouterr()
    assert main(["test", str(plain)]) == 2
    assert "no expect: block" in capsys.readouterr().err


def test_a_false_expectation_fails_showing_its_seeds_and_values(tmp_path, capsys):
    path = small_blob(tmp_path, [{"name": "many cells", "kind": "cells", "min": 41},
                                 {"name": "some cells", "kind": "cells", "min": 40, "max": 40}])
    junit = tmp_path / "out" / "junit.xml"
    assert main(["test", str(path), "--junit", str(junit)]) == 1
    out = capsys.readouterr().out
    assert "| many cells | cells | 0/2 FAIL | 100% |" in out
    assert "0: 40 cells; 1: 40 cells" in out
    assert "| some cells | cells | 2/2 ok |" in out
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("tests") == "2" and suite.get("failures") == "1"
    failure = suite.find("testcase[@name='many cells']/failure")
    assert "seed 0: 40 cells" in failure.text and "0/2 seeds passed" in failure.get("message")
    assert suite.find("testcase[@name='some cells']/failure") is None


def test_quorum_lets_a_check_fail_in_some_seeds(tmp_path):
    seeds = [0, 1, 2, 3]
    path = small_blob(tmp_path, [{"kind": "cells", "min": 40}], seeds=seeds)
    report = run_expectations(path)
    assert report.passed and report.checks[0].passes == 4
    g = yaml.safe_load(path.read_text())
    g["expect"]["checks"] = [{"kind": "cells", "min": 41, "quorum": 0.5}]
    path.write_text(yaml.safe_dump(g))
    assert not run_expectations(path).passed


def test_the_embryo_kinds_measure_the_quadruped(quadruped0):
    embryo = quadruped0
    kinds = {k.name: k for k in PluginRegistry().expectation_kinds()}
    genome = load_genome(ROOT / "genomes" / "quadruped.yaml")

    def run(check: dict) -> Outcome:
        block = type(genome.expect).model_validate({"checks": [check]})
        return kinds[check["kind"]].check(embryo, block.checks[0])

    legs = run({"kind": "pieces", "modules": ["short_limb", "long_limb"], "count": 4})
    assert legs.passed and legs.value == 4
    assert not run({"kind": "pieces", "modules": ["short_limb"], "count": 4}).passed
    assert run({"kind": "cells", "module": "body", "min": 200}).passed
    body = int((embryo.module == 0).sum())
    assert run({"kind": "cells", "module": "body", "max": body}).value == body < embryo.n_cells
    assert not run({"kind": "cells", "module": "body", "min": body + 1}).passed
    share = run({"kind": "fraction", "pattern": "short_limb*", "min": 0.01, "max": 0.5})
    assert share.passed and share.value == pytest.approx(
        np.mean(embryo.module == embryo.module_names.index("short_limb")))
    with pytest.raises(ValueError, match="module 'tail'"):
        run({"kind": "cells", "module": "tail", "min": 1})


def test_elongation_tells_a_rod_from_a_ball():
    rod = np.stack([np.arange(10.0), np.zeros(10), np.zeros(10)], axis=1)
    rod[:, 1] += np.tile([0.0, 0.3], 5)
    ball = np.random.default_rng(0).normal(size=(500, 3))
    assert elongation(rod) > 5
    assert elongation(ball) < 1.3


class _ColumnCheck(CheckBase):
    kind: Literal["mean_x"] = Field(description="Mean x of the cells.")
    below: float = Field(description="Largest mean x that passes.")


class ColumnExpectations:
    """A plugin contributing an expectation kind."""

    @hookimpl
    def expectation_kinds(self):
        def check(embryo, c):
            value = float(embryo.positions[:, 0].mean())
            return Outcome(value, value < c.below, "mean x")
        return [ExpectationKind("mean_x", _ColumnCheck, check, "mean x of the cells")]


def test_plugins_add_their_own_expectation_kinds(tmp_path):
    path = small_blob(tmp_path, [{"kind": "mean_x", "below": 100.0}])
    with pytest.raises(GenomeError, match="mean_x"):
        run_expectations(path)
    report = run_expectations(path, plugins=[ColumnExpectations()])
    assert report.passed and report.checks[0].kind == "mean_x"


def test_a_snapshot_reports_exactly_the_genome_that_changed(tmp_path, capsys):
    a = small_blob(tmp_path, [{"kind": "cells", "min": 1}], name="alpha")
    b = small_blob(tmp_path, [{"kind": "cells", "min": 1}], name="beta")
    snap = tmp_path / "snap"
    assert main(["test", str(a), str(b), "--snapshot", str(snap)]) == 0
    assert capsys.readouterr().out.count("snapshot written") == 2
    g = yaml.safe_load(b.read_text())
    g["development"].setdefault("limits", {})["max_cells"] = 45
    b.write_text(yaml.safe_dump(g))
    assert main(["test", str(a), str(b), "--snapshot", str(snap)]) == 0
    out = capsys.readouterr().out
    alpha, beta = out.split("beta.yaml")
    assert "snapshot: unchanged" in alpha and "CHANGED" not in alpha
    assert "snapshot: CHANGED" in beta and "seed 0: cells 40 → 45" in beta
    assert main(["test", str(b), "--snapshot", str(snap), "--update-snapshot"]) == 0
    assert main(["test", str(b), "--snapshot", str(snap)]) == 0
    assert "snapshot: unchanged" in capsys.readouterr().out


def test_pytest_collects_each_check_of_a_genome_as_an_item(tmp_path, pytester):
    small_blob(pytester.path, [{"name": "forty", "kind": "cells", "min": 40, "max": 40},
                               {"name": "too many", "kind": "cells", "min": 99}],
               name="g")
    (pytester.path / "notes.yaml").write_text("just: data\n")
    # in a subprocess, as a user runs it; the plugin comes through its pytest11 entry point
    result = pytester.runpytest_subprocess("-v", "-p", "no:randomly")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*g.yaml::forty PASSED*", "*g.yaml::too many FAILED*",
                                 "*'too many' (cells) passed in 0/2 seeds*",
                                 "*seed 0: 40 cells*"])
    result = pytester.runpytest_subprocess("-k", "forty", "-p", "no:randomly")
    result.assert_outcomes(passed=1)


def test_seeds_grow_as_dask_tasks_with_the_same_outcomes(tmp_path):
    from distributed import Client, LocalCluster

    path = small_blob(tmp_path, [{"name": "forty", "kind": "cells", "min": 40, "max": 40}],
                      seeds=3)
    here = run_expectations(path)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        there = run_expectations(path, client=client)
    assert there.checks[0].outcomes == here.checks[0].outcomes
    assert there.passed and sorted(there.checks[0].outcomes) == [0, 1, 2]


@pytest.mark.parametrize("page", ["README.md", "docs/testing.md"])
def test_the_expect_examples_of_the_docs_are_valid(page):
    """Every ```yaml block holding an expect: block, put into the quadruped, validates
    (a key such as `on:` would be YAML's True and fail)."""
    text = (ROOT / page).read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```yaml\n")[1:]]
    blocks = [b for b in blocks if b.startswith("expect:")]
    assert blocks, f"{page} shows no expect: block"
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    for block in blocks:
        genome["expect"] = yaml.safe_load(block)["expect"]
        morphogen.load_genome(genome)
