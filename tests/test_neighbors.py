"""Link graph: Delaunay edges, the memo of link lengths, the skin criterion, compiled kernels."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import Delaunay

from morphogen import kernels
from morphogen.neighbors import build_graph, delaunay_edges
from morphogen.ordered import sequential_sum, squared_norms
from morphogen.scheduler import Simulation
from morphogen.testing import small_genome

needs_numba = pytest.mark.skipif(not kernels.available(), reason="numba not installed")


# --- Delaunay edges -------------------------------------------------------------------

def _brute_force_edges(points: np.ndarray) -> set[tuple[int, int]]:
    """Edges of every simplex whose circumsphere holds no other point (general position)."""
    n, dim = points.shape
    edges: set[tuple[int, int]] = set()
    for simplex in itertools.combinations(range(n), dim + 1):
        p = points[list(simplex)]
        a = 2.0 * (p[1:] - p[0])
        if abs(np.linalg.det(a)) < 1e-12:
            continue
        centre = np.linalg.solve(a, np.sum(p[1:] ** 2 - p[0] ** 2, axis=1))
        radius2 = np.sum((p[0] - centre) ** 2)
        others = np.delete(np.arange(n), simplex)
        if np.all(np.sum((points[others] - centre) ** 2, axis=1) > radius2 * (1 + 1e-9)):
            edges.update(itertools.combinations(simplex, 2))
    return edges


def _reference_edges(points: np.ndarray) -> np.ndarray:
    """The former extraction: both directions of vertex_neighbor_vertices, np.unique."""
    n = len(points)
    tri = Delaunay(points, qhull_options="Qbb Qc Qz Q12")
    indptr, indices = tri.vertex_neighbor_vertices
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    pairs = [np.stack([rows, indices.astype(np.int64)], axis=1)]
    if len(tri.coplanar):
        extra = tri.coplanar[:, [0, 2]].astype(np.int64)
        pairs.append(np.concatenate([extra, extra[:, ::-1]]))
    both = np.concatenate(pairs)
    both = both[both[:, 0] < both[:, 1]]
    key = np.unique(both[:, 0] * n + both[:, 1])
    return np.stack([key // n, key % n], axis=1)


def _check_format(edges: np.ndarray, n: int) -> None:
    assert edges.dtype == np.int64 and edges.ndim == 2 and edges.shape[1] == 2
    assert np.all(edges[:, 0] < edges[:, 1]) and np.all(edges >= 0) and np.all(edges < n)
    key = edges[:, 0] * n + edges[:, 1]
    assert np.all(np.diff(key) > 0), "sorted by (i, j), each edge once"


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_delaunay_edges_match_brute_force_on_random_points(dim, seed):
    points = np.random.default_rng(seed).uniform(0, 3, (9 if dim == 3 else 12, dim))
    edges = delaunay_edges(points)
    _check_format(edges, len(points))
    assert set(map(tuple, edges.tolist())) == _brute_force_edges(points)


@pytest.mark.parametrize("dim", [2, 3])
def test_delaunay_edges_match_the_former_extraction(dim):
    rng = np.random.default_rng(7)
    side = 6 if dim == 3 else 15
    grid = np.stack(np.meshgrid(*[np.arange(side, dtype=float)] * dim), -1).reshape(-1, dim)
    cases = {
        "exact lattice (cospherical)": grid,
        "jittered lattice": grid + rng.normal(0, 0.1, grid.shape),
        "uniform": rng.uniform(0, 5, (300, dim)),
    }
    for name, points in cases.items():
        edges = delaunay_edges(points)
        _check_format(edges, len(points))
        np.testing.assert_array_equal(edges, _reference_edges(points), err_msg=name)


def test_coincident_points_are_linked_to_their_nearest_vertex():
    rng = np.random.default_rng(1)
    points = rng.uniform(0, 4, (40, 3))
    points = np.concatenate([points, points[[3, 17]]])  # cells 40, 41 sit on 3 and 17
    edges = delaunay_edges(points)
    _check_format(edges, len(points))
    pairs = set(map(tuple, edges.tolist()))
    assert (3, 40) in pairs and (17, 41) in pairs
    np.testing.assert_array_equal(edges, _reference_edges(points))


def test_degenerate_inputs_give_well_formed_edges():
    # coplanar points in 3D (Qhull needs the joggled retry), a line, tiny sets
    rng = np.random.default_rng(2)
    flat = np.concatenate([rng.uniform(0, 3, (30, 2)), np.zeros((30, 1))], axis=1)
    line = np.stack([np.arange(6.0), np.zeros(6), np.zeros(6)], axis=1)
    for points in (flat, line, flat[:4], flat[:2]):
        edges = delaunay_edges(points)
        _check_format(edges, len(points))
        degree = np.bincount(edges.reshape(-1), minlength=len(points))
        assert np.all(degree > 0), "every point is linked"
    assert delaunay_edges(flat[:1]).shape == (0, 2)
    np.testing.assert_array_equal(delaunay_edges(flat[:4]), np.array(
        [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]))


# --- the graph ------------------------------------------------------------------------

def _graph(n=300, dim=3, seed=0, cutoff=1.4):
    rng = np.random.default_rng(seed)
    side = int(np.ceil(n ** (1 / dim)))
    grid = np.stack(np.meshgrid(*[np.arange(side, dtype=float)] * dim), -1).reshape(-1, dim)
    x = grid[:n] + rng.normal(0, 0.1, (n, dim))
    return build_graph(x, cutoff, np.zeros(n, dtype=np.int16), 0), x


def test_sparse_matrices_are_the_incidence_of_the_links():
    graph, x = _graph()
    e, n = graph.n_links, graph.n_cells
    rows = np.concatenate([np.arange(e), np.arange(e)])
    cols = np.concatenate([graph.links[:, 1], graph.links[:, 0]])
    vals = np.concatenate([np.ones(e), -np.ones(e)])
    gather = sp.csr_matrix((vals, (rows, cols)), shape=(e, n))
    assert (graph.gather != gather).nnz == 0
    assert (graph.scatter != gather.T.tocsr()).nnz == 0
    np.testing.assert_array_equal(graph.vectors(x), x[graph.links[:, 1]] - x[graph.links[:, 0]])


def test_measure_is_memoised_by_value_and_never_stale():
    graph, x = _graph()
    vec, r = graph.measure(x)
    assert not vec.flags.writeable and not r.flags.writeable
    again = graph.measure(x.copy())  # equal values: the memo
    assert again[0] is vec and again[1] is r
    y = x.copy()
    y[5, 0] += 1e-9  # the same object after an in-place change must be re-measured
    for positions in (y, y):
        vec2, r2 = graph.measure(positions)
        np.testing.assert_array_equal(vec2, positions[graph.links[:, 1]] -
                                      positions[graph.links[:, 0]])
        np.testing.assert_array_equal(r2, np.sqrt(squared_norms(vec2)))
    y[5, 0] += 1.0
    assert not np.array_equal(graph.measure(y)[1], r2)
    np.testing.assert_array_equal(graph.measure(x)[1], r)


def test_skin_criterion_ignores_translation_but_not_relative_motion():
    graph, x = _graph()
    shift = np.array([3.0, -2.0, 7.5])
    assert graph.max_displacement(x + shift, relative=True) < 1e-12
    assert graph.max_displacement(x + shift) == pytest.approx(np.sqrt(69.25))
    y = x.copy()
    y[10] += [0.5, 0.0, 0.0]
    assert graph.max_displacement(y, relative=True) == pytest.approx(0.5, rel=0.01)


def test_links_are_kept_under_drift_and_rebuilt_on_relative_motion():
    genome = small_genome(3, n_cells=60)
    genome["development"]["numerics"] = {"skin": 0.2}
    sim = Simulation(genome, seed=0)
    sim.start()
    graph = sim.graph
    sim.state.positions = sim.state.positions + np.array([10.0, -4.0, 2.5])  # all of it moves
    sim.update_links()
    assert sim.graph is graph
    x = sim.state.positions.copy()
    x[7] += [0.35, 0.0, 0.0]  # one cell moves relative to the others
    sim.state.positions = x
    sim.update_links()
    assert sim.graph is not graph


# --- compiled kernels -----------------------------------------------------------------

def _numpy_forces(graph, vec, r, k, r_e, r_0):
    tension = np.where(r <= r_0, k * (r - r_e) / np.maximum(r, 1e-300), 0.0)
    return -np.asarray(graph.scatter @ (vec * tension[:, None]))


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("per_link", [False, True])
def test_compiled_kernels_agree_with_numpy(dim, per_link):
    graph, x = _graph(n=400, dim=dim, seed=dim)
    x = x + np.random.default_rng(5).normal(0, 0.1, x.shape)
    e = graph.n_links
    rng = np.random.default_rng(6)
    if per_link:
        k, r_e = rng.uniform(0.5, 2, e), rng.uniform(0.9, 1.1, e)
        r_0 = r_e + rng.uniform(0, 0.3, e)
    else:
        k, r_e, r_0 = 1.0, 1.0, 1.15
    vec = np.asarray(graph.gather @ x)
    r = np.sqrt(squared_norms(vec))
    vec_c, r_c = kernels.link_vectors(x, graph.links)
    np.testing.assert_array_equal(vec_c, vec)
    np.testing.assert_array_equal(r_c, r)  # the squares added in column order
    f = _numpy_forces(graph, vec, r, k, r_e, r_0)
    f_c = kernels.spring_forces(vec_c, r_c, graph.links, graph.n_cells, k, r_e, r_0)
    np.testing.assert_array_equal(f_c, f)


def _numpy_relative_move(x: np.ndarray, reference: np.ndarray) -> float:
    d = x - reference
    d -= np.array([sequential_sum(d[:, a]) for a in range(d.shape[1])]) / len(d)
    return float(np.sqrt(np.max(squared_norms(d))))


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
def test_the_compiled_skin_check_is_numpys_value(dim):
    rng = np.random.default_rng(dim)
    for n in [*range(1, 140), 1000, 4097, 65537]:
        x = rng.standard_normal((n, dim)) * 10 + 100
        reference = x + rng.standard_normal((n, dim)) * 0.01 + 0.3
        assert kernels.relative_max_move(x, reference) == _numpy_relative_move(x, reference)
    x[5, 1] = np.nan
    assert np.isnan(kernels.relative_max_move(x, reference))
    graph, y = _graph(n=400, dim=dim, seed=dim)
    moved = y + rng.normal(0, 0.05, y.shape)
    assert graph.compiled
    assert graph.max_displacement(moved, relative=True) == _numpy_relative_move(
        moved, graph.reference)


@needs_numba
def test_the_compiled_euler_substep_is_numpys_expression():
    rng = np.random.default_rng(3)
    for n, dim in [(1, 3), (300, 2), (5000, 3)]:
        x = rng.standard_normal((n, dim)) * 50
        force = rng.standard_normal((n, dim)) * 1e3
        mobility = rng.uniform(0.1, 3.0, n)
        np.testing.assert_array_equal(kernels.euler_update(x, 0.037, mobility, force),
                                      x + 0.037 * mobility[:, None] * force)


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
def test_compiled_path_keeps_the_physics(dim, monkeypatch):
    monkeypatch.setattr(kernels, "MIN_CELLS", 0)
    genome = small_genome(dim, n_cells=80)
    sim = Simulation(genome, seed=3)
    sim.start()
    x = sim.state.positions + np.random.default_rng(3).normal(0, 0.15, sim.state.positions.shape)
    sim.state.positions = x
    sim.data.graph = None
    sim.update_links()
    assert sim.graph.compiled
    f = sim.total_force(x)
    assert np.abs(f).sum() > 1.0
    assert np.abs(f.sum(axis=0)).max() <= 1e-12 * np.abs(f).sum()  # Newton's third law
    h = 1e-6
    for cell in (0, 7, 13):
        for axis in range(dim):
            d = np.zeros_like(x)
            d[cell, axis] = h
            energies = []
            for y in (x + d, x - d):
                sim.state.positions = y
                energies.append(sim.energy())
            assert -(energies[0] - energies[1]) / (2 * h) == pytest.approx(f[cell, axis],
                                                                          abs=1e-6)
    sim.state.positions = x
    monkeypatch.setattr(kernels, "MIN_CELLS", 10**9)
    monkeypatch.setattr(kernels, "LOADED_MIN_CELLS", 10**9)
    sim.data.graph = None
    sim.update_links()
    assert not sim.graph.compiled
    f_numpy = sim.total_force(x)
    np.testing.assert_array_equal(f, f_numpy)


@needs_numba
def test_compiled_runs_are_bit_identical(monkeypatch, blob_path):
    import morphogen

    monkeypatch.setattr(kernels, "MIN_CELLS", 0)
    a = morphogen.develop(blob_path, seed=1, steps=60)
    b = morphogen.develop(blob_path, seed=1, steps=60)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.links, b.links)


@needs_numba
def test_numpy_path_grows_the_compiled_paths_embryos(tmp_path):
    """MORPHOGEN_NUMBA=0 (numpy everywhere) grows the same embryos, bit for bit."""
    code = ("import sys, numpy as np, morphogen\n"
            "from morphogen import kernels\n"
            "kernels.MIN_CELLS = 0\n"
            "arrays = {}\n"
            "for name in ('blob', 'disc2d'):\n"
            "    e = morphogen.develop(f'genomes/{name}.yaml', seed=2, steps=150)\n"
            "    arrays[name + '_x'], arrays[name + '_links'] = e.positions, e.links\n"
            "np.savez(sys.argv[1], **arrays)\n"
            "print('numba' in sys.modules)\n")
    root = Path(__file__).resolve().parents[1]
    used = []
    for flag in ("1", "0"):
        env = dict(os.environ, MORPHOGEN_NUMBA=flag)
        done = subprocess.run([sys.executable, "-c", code, str(tmp_path / f"{flag}.npz")],
                              capture_output=True, text=True, check=True, env=env, cwd=root)
        used.append(done.stdout.split()[-1])
    assert used == ["True", "False"]
    compiled, numpy_path = np.load(tmp_path / "1.npz"), np.load(tmp_path / "0.npz")
    for key in compiled.files:
        np.testing.assert_array_equal(compiled[key], numpy_path[key], err_msg=key)
    assert len(compiled["blob_x"]) > 100


def test_small_graphs_do_not_import_numba():
    code = ("import sys\n"
            "import numpy as np\n"
            "from morphogen.neighbors import build_graph\n"
            "x = np.random.default_rng(0).uniform(0, 10, (200, 3))\n"
            "g = build_graph(x, 1.4, np.zeros(200, np.int16), 0)\n"
            "g.measure(x)\n"
            "print(g.compiled, 'numba' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]


@needs_numba
def test_a_long_run_that_may_grow_large_loads_the_loops_when_it_starts(blob_path):
    """The blob (up to 600 cells, 3,000 steps) loads them at its start, so that its
    first steps run compiled too; 30 steps of it never do
    (test_growing_blob_imports_no_heavy_dependency)."""
    assert kernels.worth_loading(600, 3000)
    assert not kernels.worth_loading(600, 30) and not kernels.worth_loading(100, 3000)
    code = ("import sys\n"
            "from morphogen import kernels\n"
            "from morphogen.scheduler import Simulation\n"
            f"sim = Simulation({str(blob_path)!r}, seed=0)\n"
            "before = 'numba' in sys.modules\n"
            "sim.start()\n"
            "print(before, 'numba' in sys.modules, sim.graph.compiled, sim.state.n)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "True", "True", "1"]
