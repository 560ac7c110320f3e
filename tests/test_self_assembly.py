"""Self-assembly invariants: the mesh of Fig. 3a, forces, division, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import morphogen
from morphogen.scheduler import Simulation
from morphogen.testing import small_genome


def _mesh(embryo):
    sa = next(iter(embryo.genome.modules.values())).sa
    lengths = embryo.link_lengths()
    bearing = lengths <= sa.r_0
    interior = np.ones(embryo.n_cells, dtype=bool)
    interior[ConvexHull(embryo.positions).vertices] = False
    degree = (np.bincount(embryo.links[bearing, 0], minlength=embryo.n_cells)
              + np.bincount(embryo.links[bearing, 1], minlength=embryo.n_cells))
    return sa, lengths, bearing, interior, degree


@pytest.mark.parametrize("name", ["blob", "disc"])
def test_grown_swarm_is_a_compact_quasi_regular_mesh(name, request):
    embryo = request.getfixturevalue(name)
    sa, lengths, bearing, interior, degree = _mesh(embryo)
    assert embryo.n_cells == embryo.genome.development.limits.max_cells
    assert embryo.stop_reason == "settled"
    assert lengths.min() >= sa.r_c, "a linked pair is closer than the solid core r_c"
    assert abs(lengths[bearing].mean() - sa.r_e) <= 0.05 * sa.r_e
    assert interior.sum() > 0.2 * embryo.n_cells
    # 3D Delaunay meshes of a packing have ~12-14 neighbours, planar ones ~6.
    expected = 6 if embryo.dim == 3 else 5
    assert degree[interior].mean() >= expected
    assert bearing.mean() > 0.8, "most links should bear force in a settled swarm"


def test_blob_is_3d_and_disc_is_2d(blob, disc):
    assert blob.positions.shape == (600, 3)
    assert disc.positions.shape == (300, 2)
    # both are round: extents along the axes within 25% of each other
    for e in (blob, disc):
        ext = np.ptp(e.positions, axis=0)
        assert ext.max() / ext.min() < 1.25


def _random_configuration(dim, n=80, seed=3):
    genome = small_genome(dim, n_cells=n)
    sim = Simulation(genome, seed=seed)
    sim.start()
    rng = np.random.default_rng(seed)
    x = sim.state.positions + rng.normal(0, 0.15, sim.state.positions.shape)
    sim.state.positions = x
    sim.data.graph = None
    sim.update_links()
    return sim


@pytest.mark.parametrize("dim", [2, 3])
def test_forces_obey_newtons_third_law_and_translation(dim):
    sim = _random_configuration(dim)
    x = sim.state.positions.copy()
    f = sim.total_force(x)
    scale = np.abs(f).sum()
    assert scale > 1.0
    assert np.abs(f.sum(axis=0)).max() <= 1e-12 * scale
    shifted = sim.total_force(x + np.array([12.5, -7.25, 3.0][:dim]))
    np.testing.assert_allclose(shifted, f, atol=1e-10 * np.abs(f).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_forces_are_minus_the_energy_gradient(dim):
    sim = _random_configuration(dim, n=30)
    x = sim.state.positions.copy()
    f = sim.total_force(x)

    def energy(y):
        sim.state.positions = y
        return sim.energy()

    h = 1e-6
    for cell in (0, 7, 13):
        for axis in range(dim):
            e = np.zeros_like(x)
            e[cell, axis] = h
            numeric = -(energy(x + e) - energy(x - e)) / (2 * h)
            assert numeric == pytest.approx(f[cell, axis], abs=1e-6)
    sim.state.positions = x


def test_relaxation_lowers_energy_without_division():
    sim = _random_configuration(3, n=120)
    energies = [sim.energy()]
    for _ in range(40):
        sim.step_once()
        energies.append(sim.energy())
    assert energies[-1] < energies[0]
    assert np.all(np.diff(energies) <= 1e-9 * abs(energies[0]))


def test_same_seed_is_bit_identical_and_seeds_differ(blob_path, blob):
    again = morphogen.develop(blob_path, seed=0)
    assert again.positions.tobytes() == blob.positions.tobytes()
    assert np.array_equal(again.links, blob.links)
    other = morphogen.develop(blob_path, seed=1)
    assert other.n_cells == blob.n_cells
    assert not np.array_equal(other.positions, blob.positions)


def test_max_cells_is_never_exceeded():
    genome = small_genome(3, n_cells=1)
    genome["development"]["modules"]["tissue"]["sa"]["p"] = 1.0
    genome["development"]["limits"] = {"max_steps": 20, "max_cells": 37, "settle_speed": None}
    embryo = morphogen.develop(genome, seed=2)
    assert embryo.n_cells == 37


class _RecordDivisions:
    """Records each daughter's distance and direction from her mother at birth."""

    def __init__(self):
        self.offsets = []

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="record_divisions", scope="genome")

    @morphogen.hookimpl
    def on_divided(self, ctx, mothers, daughters):
        x = ctx.positions
        self.offsets.append(x[daughters] - x[mothers])


class _Chemical:
    """A per-cell column equal to the x coordinate (a stand-in for a gradient)."""

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="chemical", scope="genome",
                                   columns=(morphogen.Column("chem", np.float64, 0.0),))

    @morphogen.hookimpl
    def compute_signals(self, ctx):
        ctx.column("chem")[:] = ctx.positions[:, 0]


def _division_offsets(division, dim=3, extra=()):
    genome = small_genome(dim, n_cells=27)
    genome["development"]["modules"]["tissue"]["sa"]["p"] = 0.5
    genome["development"]["modules"]["tissue"]["division"] = division
    genome["development"]["limits"] = {"max_steps": 3, "max_cells": 400, "settle_speed": None}
    recorder = _RecordDivisions()
    morphogen.develop(genome, seed=4, plugins=[recorder, *extra])
    return np.concatenate(recorder.offsets)


def test_daughters_start_delta_apart():
    offsets = _division_offsets({"kind": "random"})
    assert len(offsets) > 10
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), 0.5, rtol=1e-12)


def test_random_division_vectors_are_isotropic():
    offsets = _division_offsets({"kind": "random"})
    unit = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
    assert np.abs(unit.mean(axis=0)).max() < 0.25
    assert np.abs(unit).mean(axis=0) == pytest.approx([0.5] * 3, abs=0.15)


def test_fixed_division_vector():
    offsets = _division_offsets({"kind": "fixed", "vector": [0, 0, 2]})
    unit = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
    np.testing.assert_allclose(unit, np.tile([0, 0, 1.0], (len(unit), 1)), atol=1e-12)


def test_gradient_aligned_division_vector():
    offsets = _division_offsets({"kind": "gradient", "column": "chem"}, extra=[_Chemical()])
    unit = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
    assert np.abs(unit[:, 0]).min() > 0.9, "division should follow the gradient of chem (x)"


def test_every_step_of_growth_keeps_linked_cells_outside_the_core():
    genome = small_genome(3, n_cells=1)
    genome["development"]["modules"]["tissue"]["sa"].update(p=0.3, delta=0.2)
    genome["development"]["limits"] = {"max_steps": 40, "max_cells": 200, "settle_speed": None}
    sim = Simulation(genome, seed=5)
    sim.start()
    while sim.step < 40:
        sim.step_once()
        x = sim.state.positions
        links = sim.graph.links
        if len(links):
            r = np.linalg.norm(x[links[:, 1]] - x[links[:, 0]], axis=1)
            # the graph seen by mechanics includes the newborn cells
            assert r.min() >= 0.6
    assert sim.state.n == 200
