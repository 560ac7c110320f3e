"""Differential adhesion: per-pair-of-module potential parameters."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen

SA = {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.0, "delta": 0.5}


def _pair_genome(heterotypic=None):
    behaviours = {"adhesion": {"heterotypic": heterotypic}} if heterotypic is not None else {}
    return {
        "dimensions": 3,
        "initial_cells": {"positions": [[0, 0, 0], [1.1, 0, 0]]},
        "run": {"max_steps": 200, "max_cells": 2},
        "modules": {"a": {"sa": SA, "behaviours": behaviours}, "b": {"sa": SA}},
    }


class _SecondCellInModuleB:
    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="assign_b", scope="genome")

    @morphogen.hookimpl
    def on_start(self, ctx):
        ctx.column("module")[1] = 1


def _final_distance(genome):
    embryo = morphogen.develop(genome, seed=0, plugins=[_SecondCellInModuleB()])
    assert embryo.module.tolist() == [0, 1]
    return float(np.linalg.norm(embryo.positions[1] - embryo.positions[0]))


def test_heterotypic_cells_attract_with_the_mean_parameters_by_default():
    assert _final_distance(_pair_genome()) == pytest.approx(1.0, abs=1e-6)


def test_repulsive_only_pair_does_not_attract():
    genome = _pair_genome([{"with": "b", "r_0": 1.0}])
    assert _final_distance(genome) == pytest.approx(1.1, abs=1e-12)


def test_pair_equilibrium_distance_is_used():
    genome = _pair_genome([{"with": "b", "r_e": 1.05, "r_0": 1.3}])
    assert _final_distance(genome) == pytest.approx(1.05, abs=1e-6)


@pytest.mark.parametrize(("pairs", "message"), [
    ([{"with": "c"}], r"heterotypic\.0\.with: 'c' is not a module"),
    ([{"with": "b", "r_0": 0.9}], r"heterotypic\.0: the pair needs 0 < r_c < r_e <= r_0"),
    ([{"with": "b", "r_c": 1.2, "r_e": 1.0}], r"heterotypic\.0.*need r_c < r_e"),
])
def test_bad_pair_overrides_are_genome_errors(pairs, message, tmp_path):
    with pytest.raises(morphogen.GenomeError, match=message):
        morphogen.load_genome(_pair_genome(pairs))
