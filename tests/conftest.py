"""Shared fixtures: the shipped genomes, grown once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

import morphogen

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


@pytest.fixture(scope="module")
def client():
    """A Dask client of an embedded 2-worker LocalCluster, as sweeps make it
    (``morphogen.search.runner.DaskRunner``), one per test module."""
    from morphogen.search.runner import DaskRunner

    with DaskRunner(workers=2) as runner:
        yield runner.client
