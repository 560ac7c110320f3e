"""Shared fixtures: the shipped genomes, grown once per test session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import morphogen

pytest_plugins = ["pytester"]
#: genome files kept as data (version-1 genomes of earlier commits, for test_migrate)
collect_ignore = ["data"]
#: the suite's workers share the cores: each runs the compiled loops on one thread
#: unless a test asks for more (tests/test_threads.py)
os.environ.setdefault("MORPHOGEN_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
GENOMES = ROOT / "genomes"


@pytest.fixture(scope="session")
def blob_path() -> Path:
    return GENOMES / "blob.yaml"


@pytest.fixture(scope="session")
def disc_path() -> Path:
    return GENOMES / "disc2d.yaml"


@pytest.fixture(scope="session")
def blob(blob_path):
    return morphogen.develop(blob_path, seed=0)


@pytest.fixture(scope="session")
def disc(disc_path):
    return morphogen.develop(disc_path, seed=0)


@pytest.fixture(scope="session")
def quadruped0():
    """The shipped quadruped grown at seed 0, once per test process: tests that
    change it must put it back."""
    return morphogen.develop(GENOMES / "quadruped.yaml", seed=0)


@pytest.fixture(scope="module")
def client():
    """A Dask client of an embedded 2-worker LocalCluster, as sweeps make it
    (``morphogen.search.runner.DaskRunner``), one per test module."""
    from morphogen.search.runner import DaskRunner

    with DaskRunner(workers=2) as runner:
        yield runner.client


# --- the longest modules first ---------------------------------------------------------

#: Modules whose tests take longest (a notebook kernel, kill -9 and resume, a package
#: installed, fuzzing): collected first, whole (their module fixtures stay shared), so
#: that xdist starts them early instead of leaving one of them to run alone at the end.
LONGEST_FIRST = ("test_tutorial.py", "test_checkpoint.py", "test_scaffold.py",
                 "test_fuzz_genomes.py")


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable


# --- the fuzz count (tests/test_fuzz_genomes.py), summed over xdist workers -----------

_FUZZED: dict[str, int] = {}


def pytest_runtest_logreport(report):
    if report.when != "teardown":  # the fixture records its counts as it tears down
        return
    for name, value in getattr(report, "user_properties", ()):
        if name == "fuzzed_genomes":
            _FUZZED["genomes"] = _FUZZED.get("genomes", 0) + int(value)
        elif name == "fuzz_outcomes":
            for outcome, count in dict(value).items():
                _FUZZED[outcome] = _FUZZED.get(outcome, 0) + int(count)


def pytest_terminal_summary(terminalreporter):
    if _FUZZED:
        outcomes = ", ".join(f"{k} {v}" for k, v in _FUZZED.items() if k != "genomes")
        terminalreporter.write_line(f"fuzzed genomes: {_FUZZED.get('genomes', 0)} ({outcomes}); "
                                    "unexpected exceptions: 0 unless a test failed above")
