"""Differential adhesion: per-pair-of-module potential parameters."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen
from morphogen import kernels
from morphogen.ordered import sequential_sum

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


# --- the solid-core projection: compiled and numpy sweeps -----------------------------

@pytest.mark.skipif(not kernels.exact_available(), reason="numba not installed")
@pytest.mark.parametrize("dim", [2, 3])
def test_compiled_core_projection_is_the_numpy_one(dim, monkeypatch):
    """Jammed cells (and two exactly coincident) pushed apart: the same bits both ways."""
    from morphogen.plugins import adhesion

    from morphogen.neighbors import build_graph

    monkeypatch.setattr(kernels, "MIN_CELLS", 0)
    rng = np.random.default_rng(dim)
    x = rng.uniform(0, 6.0 if dim == 3 else 12.0, (300, dim))
    x[17] = x[3]  # coincident ends: a random direction drawn from the generator
    graph = build_graph(x, 1.4, np.zeros(len(x), np.int16), 0)
    r_c = np.full(graph.n_links, 0.6)
    compiled = adhesion.project_solid_core(x, graph, r_c, 64, np.random.default_rng(9))
    monkeypatch.setattr(kernels, "MIN_CELLS", 10**9)
    monkeypatch.setattr(kernels, "LOADED_MIN_CELLS", 10**9)
    numpy_path = adhesion.project_solid_core(x, graph, r_c, 64, np.random.default_rng(9))
    np.testing.assert_array_equal(compiled, numpy_path)
    vec = compiled[graph.links[:, 1]] - compiled[graph.links[:, 0]]
    before = np.linalg.norm(x[graph.links[:, 1]] - x[graph.links[:, 0]], axis=1)
    assert (before < 0.6).sum() > 10
    assert (np.linalg.norm(vec, axis=1) < 0.6 * 0.999).sum() < (before < 0.6 * 0.999).sum() / 4


@pytest.mark.skipif(not kernels.exact_available(), reason="numba not installed")
@pytest.mark.parametrize("n_links", [0, 5, 8, 100, 128, 129, 1000, 65_537])
def test_compiled_spring_energy_is_numpys_sum(n_links):
    """The energy guard's sum: the compiled loop adds as the numpy path does, in link
    order."""
    rng = np.random.default_rng(n_links)
    r = rng.uniform(0.5, 1.3, n_links)
    for half_k, r_e, r_0, floor in [(0.5, 1.0, 1.15, 0.0225),
                                    (rng.uniform(0.2, 1, n_links), rng.uniform(0.9, 1.1, n_links),
                                     1.15, rng.uniform(0, 0.05, n_links))]:
        numpy_sum = sequential_sum(half_k * ((np.minimum(r, r_0) - r_e) ** 2 - floor))
        assert kernels.spring_energy(r, half_k, r_e, r_0, floor) == numpy_sum
