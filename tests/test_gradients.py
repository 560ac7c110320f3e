"""PF-I: hop counters, self-placing sources, quorum sensing."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from morphogen.plugins.gradients import UNREACHED, RegionGraph, neighbour_min, region_graph
from scipy.sparse.csgraph import shortest_path
from scipy.spatial.distance import pdist

import morphogen
from morphogen import kernels
from morphogen.neighbors import build_graph
from morphogen.ordered import squared_norms
from morphogen.scheduler import Simulation
from morphogen.testing import small_genome


def _fixed_swarm(hops=1, source_hops=0, n=64, links="all"):
    genome = small_genome(3, n_cells=n, behaviours={"gradients": {
        "hops_per_step": hops, "source_hops_per_step": source_hops, "links": links,
        "compute": "always"}})
    genome["development"].setdefault("limits", {})["max_steps"] = 100
    sim = Simulation(genome, seed=0)
    sim.start()
    return sim


def _bfs(sim, source_cell):
    ctx = sim.contexts["gradients"]
    region = region_graph(ctx, 0, contact=ctx.params.links == "contact")
    dist = shortest_path(region.matrix, unweighted=True, indices=[source_cell])[0]
    return np.where(np.isfinite(dist), dist, -1).astype(int)


def _region(n, pairs):
    """A RegionGraph over n cells with the undirected links ``pairs``."""
    i, j = np.array(pairs, dtype=np.int64).T if pairs else (np.empty(0, int),) * 2
    matrix = sp.csr_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(n, n))
    matrix.sort_indices()
    return RegionGraph(np.arange(n), matrix.indptr, matrix.indices, np.diff(matrix.indptr),
                       np.zeros(n, np.int64), matrix, np.zeros(n, np.int64))


@pytest.mark.parametrize("pairs", [
    [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5)],  # no isolated cell
    [(0, 1), (1, 2), (0, 2), (2, 3), (1, 3)],  # the last cells (4, 5) are isolated
    [(2, 3), (3, 4)],                        # isolated cells first and last
])
def test_neighbour_min_is_the_minimum_over_every_neighbour(pairs):
    rng = np.random.default_rng(1)
    region = _region(6, pairs)
    values = rng.integers(0, 50, size=(6, 3))
    got = neighbour_min(region, values)
    for cell in range(6):
        nbrs = region.indices[region.indptr[cell]:region.indptr[cell + 1]]
        want = values[nbrs].min(axis=0) if len(nbrs) else np.full(3, UNREACHED)
        assert np.array_equal(got[cell], want), cell


def test_one_hop_per_step_reaches_exactly_k_hops_after_k_steps():
    sim = _fixed_swarm(hops=1)
    sim.step_once()   # places the sources (all on cell 0) and starts the wave
    exact = _bfs(sim, 0)
    assert exact.max() >= 5
    for axis in ("W", "E", "N", "S", "F", "B"):
        sim.state.column(axis)[:] = -1
    for k in range(1, exact.max() + 2):
        sim.step_once()
        g = sim.state.column("W")
        near = (exact >= 0) & (exact <= k)
        assert np.array_equal(g[near], exact[near]), f"after {k} steps"
        assert np.all(g[exact > k] == -1), "no cell beyond k hops may be updated"


def test_full_relaxation_equals_breadth_first_distances_every_step():
    sim = _fixed_swarm(hops="full")
    sim.step_once()
    assert np.array_equal(sim.state.column("N"), _bfs(sim, 0))


def test_counters_equal_bfs_distances_at_quiescence_of_a_grown_swarm():
    embryo = morphogen.develop("genomes/gradients.yaml", seed=0)
    assert embryo.stop_reason == "settled"
    n = embryo.n_cells
    links = embryo.links
    adj = sp.csr_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
    for axis in ("W", "E", "N", "S", "F", "B"):
        source = int(np.flatnonzero(embryo.columns[f"source:{axis}"])[0])
        exact = shortest_path(adj, directed=False, unweighted=True, indices=[source])[0]
        assert np.array_equal(embryo.gradients[axis], exact.astype(int)), axis


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sources_place_themselves_far_apart_on_orthogonal_axes(seed):
    embryo = morphogen.develop("genomes/gradients.yaml", seed=seed)
    x = embryo.positions
    diameter = pdist(x).max()
    axes = []
    for a, b in (("W", "E"), ("N", "S"), ("F", "B")):
        pa = x[embryo.columns[f"source:{a}"]][0]
        pb = x[embryo.columns[f"source:{b}"]][0]
        assert np.linalg.norm(pb - pa) >= 0.8 * diameter, f"{a}-{b} too close"
        axes.append((pb - pa) / np.linalg.norm(pb - pa))
    for i in range(3):
        for j in range(i + 1, 3):
            assert abs(axes[i] @ axes[j]) <= 0.3


def test_cells_outside_the_region_hold_minus_one_and_names_end_in_the_letter(blob_path):
    genome = morphogen.load_genome("genomes/gradients.yaml").model_dump(exclude_unset=True)
    modules = genome["development"]["modules"]
    modules["other"] = {"sa": modules["body"]["sa"]}
    genome["development"].setdefault("limits", {})["max_steps"] = 30

    class Split:
        @morphogen.hookimpl
        def declare_behaviour(self):
            return morphogen.Behaviour(name="split", scope="genome")

        @morphogen.hookimpl
        def on_divided(self, ctx, mothers, daughters):
            if ctx.step == 25:
                ctx.column("module")[daughters] = 1

    embryo = morphogen.develop(genome, seed=0, plugins=[Split()])
    assert sorted(embryo.gradients) == ["B", "E", "F", "N", "S", "W"]
    other = embryo.module == 1
    assert other.any()
    for g in embryo.gradients.values():
        assert np.all(g[other] == -1)
        assert np.all(g[~other] >= 0)


def _final_count(g_max, seed):
    genome = morphogen.load_genome("genomes/gradients.yaml").model_dump(exclude_unset=True)
    genome["development"]["limits"] = {"max_steps": 1500, "max_cells": 5000, "settle_speed": 100.0}
    genome["development"]["modules"]["body"]["behaviours"]["gradients"] = {"g_max": g_max}
    return morphogen.develop(genome, seed=seed).n_cells


def test_quorum_sensing_size_rises_with_g_max_and_stops_growth():
    sizes = {g: [_final_count(g, s) for s in range(4)] for g in (3, 4, 5)}
    means = [np.mean(v) for v in sizes.values()]
    assert means[0] < means[1] < means[2]
    assert max(max(v) for v in sizes.values()) < 5000, "growth must stop by itself"


def _quorum_size(args):
    """Final size of the README's quorum scene (tools/patterning_report.py) for one seed."""
    g_max, seed = args
    genome = morphogen.load_genome("genomes/gradients.yaml").model_dump(exclude_unset=True)
    genome["development"]["limits"] = {"max_steps": 3000, "max_cells": 20000, "settle_speed": 100.0}
    genome["development"]["modules"]["body"]["behaviours"]["gradients"] = {"g_max": g_max,
                                                            "links": "contact"}
    embryo = morphogen.develop(genome, seed=seed)
    return embryo.n_cells, embryo.stop_reason


@pytest.mark.slow  # a 16-seed study (75 s): make test-all runs it
def test_quorum_size_is_reproducible_over_16_seeds():
    """CV of the final size <= 5% over 16 seeds at g_max 8, the smallest value of the
    README table (tools/patterning_report.py measures all four, 8-11; 32 seeds gave
    3.4% at g_max 8 and 9). Smaller g_max are not reproducible enough: the hop
    counters are a ruler one cell long (CV 9%, 5.5%, 5.5%, 5.2% at g_max 4-7 over 32
    seeds)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        runs = list(pool.map(_quorum_size, [(8, seed) for seed in range(16)]))
    assert all(reason == "settled" for _, reason in runs), "growth must stop by itself"
    sizes = np.array([n for n, _ in runs])
    assert sizes.std() / sizes.mean() <= 0.05, sizes


def test_gradients_nobody_reads_are_not_computed(monkeypatch):
    """With compute: auto, a module's counters are computed only for a reader."""
    from morphogen.plugins import gradients

    calls = []
    for name in ("counter_step", "_compiled_signals"):  # the numpy path and the compiled one
        real = getattr(gradients, name)
        monkeypatch.setattr(gradients, name,
                            lambda *a, real=real, **k: calls.append(1) or real(*a, **k))
    unread = small_genome(3, n_cells=30, behaviours={"gradients": {}})
    embryo = morphogen.develop(unread, seed=0, steps=5)
    assert calls == [] and np.all(embryo.gradients["W"] == -1)
    read = small_genome(3, n_cells=30, behaviours={"gradients": {"g_max": 50}})
    embryo = morphogen.develop(read, seed=0, steps=5)
    assert len(calls) == 5 and embryo.gradients["W"].max() > 0


needs_numba = pytest.mark.skipif(not kernels.exact_available(), reason="numba not installed")


def _both_regions(seed, n=120, kept_share=0.7):
    """One module's region of a random tissue, built by numpy and by the compiled loop."""
    from morphogen.plugins.gradients import compiled_region, region_base

    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 5, (n, 3))
    graph = build_graph(x, 1.6, np.zeros(n, np.int16), 0)
    inside = rng.random(n) < 0.8
    base = region_base(graph, 0, inside)
    if kept_share is None:  # every link (links: all)
        return base.region(None), compiled_region(graph, 0, inside, None)
    touching = rng.random(graph.n_links) < kept_share
    return (base.region(touching[base.entry_link]),
            compiled_region(graph, 0, inside, touching))


@needs_numba
@pytest.mark.parametrize("seed", range(4))
def test_compiled_regions_have_the_numpy_links_and_pieces(seed):
    plain, compiled = _both_regions(seed, kept_share=[0.15, 0.25, 0.6, None][seed])
    for name in ("cells", "indptr", "indices", "degree", "outside"):
        got, want = getattr(compiled, name), getattr(plain, name)
        assert got.dtype == want.dtype and np.array_equal(got, want), name
    # the same partition into pieces (labels may be numbered otherwise)
    pairs = set(zip(plain.component.tolist(), compiled.component.tolist(), strict=True))
    assert len(pairs) == len(set(plain.component.tolist())) == len(
        set(compiled.component.tolist()))
    assert len(pairs) > 1 or seed >= 2  # sparse links: several pieces
    assert (compiled.matrix != plain.matrix).nnz == 0


@needs_numba
@pytest.mark.parametrize("case", range(12))
def test_compiled_counters_equal_the_numpy_step(case):
    """kernels.module_step gives counter_step's counters, sources and stops, bit for bit,
    over hop counts, seek rules with and without a bias, and quorum modes."""
    from morphogen.plugins.gradients import (
        GradientParams,
        counter_step,
        default_axes,
        module_rule,
        region_arrays,
    )

    def compiled_step(region, g_in, src_in, stop_in, params, move, bias):
        return kernels.module_step(region_arrays(region), g_in, src_in, stop_in, bias,
                                   module_rule(params, axes, letters, move))

    rng = np.random.default_rng(100 + case)
    plain, compiled = _both_regions(case, kept_share=0.6 + 0.4 * (case % 2))
    n = len(plain.cells)
    axes = default_axes(3)
    letters = [a.source for a in axes]
    params = GradientParams(
        hops_per_step=["full", 1, 2][case % 3], source_hops_per_step=[1, 0, 2, 3][case % 4],
        equator_weight=[1.0, 0.5, 2.0][case % 3], g_max=[None, 3, 5][case % 3],
        quorum=["once", "reversible"][case % 2])
    for step in range(6):
        g_in = np.where(rng.random((n, 6)) < 0.3, -1, rng.integers(0, 12, (n, 6))).astype(
            np.int32)
        src_in = rng.random((n, 6)) < [0.0, 0.01, 0.05][step % 3]
        stop_in = rng.random(n) < 0.2 if params.g_max is not None else None
        bias = rng.normal(0, 3, (n, 6)) if case % 5 == 0 else None
        move = step % 4 != 3
        want = counter_step(plain, g_in, src_in, stop_in, axes, letters, params,
                            move_sources=move, bias=bias)
        got = compiled_step(compiled, g_in, src_in, stop_in, params, move, bias)
        assert np.array_equal(got[0], want[0]) and got[0].dtype == want[0].dtype
        assert np.array_equal(got[1], want[1])
        assert (got[2] is None) == (want[2] is None)
        if want[2] is not None:
            assert np.array_equal(got[2], want[2])
        assert got[3] == (np.array_equal(want[0], g_in) and np.array_equal(want[1], src_in)
                          and (stop_in is None or np.array_equal(want[2], stop_in)))
    # a fixed point is recognised: the step's results, stepped again without moving
    g_out, sources, stop_out, _ = got
    full = params.model_copy(update={"hops_per_step": "full"})
    again = compiled_step(compiled, g_out, sources, stop_out, full, False, None)
    once = compiled_step(compiled, again[0], again[1], again[2], full, False, None)
    assert once[3]


@needs_numba
def test_a_fixed_point_is_not_stepped_again_and_a_changed_input_is():
    """kernels.step_columns with a FixedPoint: the inputs of a step that changed nothing
    are kept; the same inputs again change nothing without a step; any changed column
    value (counter, source, stop) is stepped as without the memo."""
    from morphogen.plugins.gradients import (
        GradientParams,
        default_axes,
        module_rule,
        region_arrays,
    )

    region = _both_regions(7, kept_share=None)[1]
    cells = region.cells
    n_all, n = int(cells.max()) + 1, len(cells)
    axes = default_axes(3)
    letters = [a.source for a in axes]
    params = GradientParams(hops_per_step="full", source_hops_per_step=0, g_max=5)
    rule = module_rule(params, axes, letters, True)
    rng = np.random.default_rng(7)
    g_cols = tuple(np.full(n_all, -1, np.int32) for _ in axes)
    src_cols = tuple(np.zeros(n_all, bool) for _ in axes)
    for a in range(len(axes)):
        src_cols[a][cells[rng.integers(n)]] = True
    stopped = np.zeros(n_all, bool)
    fixed = kernels.FixedPoint(n, len(axes))

    def step(memo):
        return kernels.step_columns(cells, region_arrays(region), g_cols, src_cols,
                                    stopped, None, rule, memo)

    while not step(fixed):   # relax to the fixed point
        pass
    assert fixed.known[0]
    assert np.array_equal(fixed.counters[:, 0], g_cols[0][cells])
    before = [c.copy() for c in g_cols]
    assert step(fixed) and all(np.array_equal(a, b) for a, b in zip(before, g_cols, strict=True))
    for change in ("counter", "source", "stop"):
        columns = [c.copy() for c in g_cols], [c.copy() for c in src_cols], stopped.copy()
        if change == "counter":
            g_cols[2][cells[3]] += 2
        elif change == "source":
            src_cols[1][cells[5]] = not src_cols[1][cells[5]]
        else:
            stopped[cells[0]] = not stopped[cells[0]]
        copies = [c.copy() for c in g_cols], [c.copy() for c in src_cols], stopped.copy()
        with_memo = step(fixed)
        results = [c.copy() for c in g_cols], [c.copy() for c in src_cols], stopped.copy()
        for a in range(len(axes)):   # the same inputs once more, without the memo
            g_cols[a][:], src_cols[a][:] = copies[0][a], copies[1][a]
        stopped[:] = copies[2]
        assert step(None) == with_memo
        assert all(np.array_equal(a, b) for a, b in zip(results[0], g_cols, strict=True))
        assert all(np.array_equal(a, b) for a, b in zip(results[1], src_cols, strict=True))
        assert np.array_equal(results[2], stopped)
        for a in range(len(axes)):   # back to the fixed point for the next change
            g_cols[a][:], src_cols[a][:] = columns[0][a], columns[1][a]
        stopped[:] = columns[2]
        while not step(fixed):
            pass


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
def test_compiled_contacts_equal_the_numpy_test(dim):
    """kernels.contacts: the squared lengths (in column order) against r_0², bit for bit,
    also for links within one rounding of their r_0."""
    rng = np.random.default_rng(dim)
    x = rng.uniform(0, 4, (150, dim))
    graph = build_graph(x, 1.6, np.zeros(150, np.int16), 0)
    v = x[graph.links[:, 1]] - x[graph.links[:, 0]]
    squares = squared_norms(v)
    for limit2 in (np.sort(squares)[len(squares) // 2], squares.copy(),
                   np.nextafter(squares, 0), rng.uniform(0.5, 2.5, len(squares))):
        want = squares <= limit2
        got = kernels.contacts(x, graph.links, limit2)
        assert np.array_equal(got, want)
    assert 0 < want.sum() < len(want)
