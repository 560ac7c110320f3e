"""Every shipped genome validates and grows (a few seeded steps), like Mesa's tested examples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import morphogen

GENOMES = sorted((Path(__file__).resolve().parents[1] / "genomes").glob("*.yaml"))


@pytest.mark.parametrize("path", GENOMES, ids=[p.stem for p in GENOMES])
def test_a_shipped_genome_grows_the_same_way_twice(path):
    first = morphogen.develop(path, seed=1, steps=40)
    again = morphogen.develop(path, seed=1, steps=40)
    assert first.step == 40 and first.n_cells > 1
    assert np.isfinite(first.positions).all()
    np.testing.assert_array_equal(first.positions, again.positions)
    np.testing.assert_array_equal(first.cell_type, again.cell_type)


def test_every_genome_file_is_tested():
    assert {p.stem for p in GENOMES} >= {"blob", "disc2d", "gradients", "quadruped", "regions"}
