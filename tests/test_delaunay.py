"""Delaunay backends: TetGen gives Qhull's edges on generic and degenerate inputs alike."""

from __future__ import annotations

import numpy as np
import pytest

from morphogen import delaunay
from morphogen.delaunay import delaunay_edges, qhull_edges, resolve, tetgen_edges

needs_tetgen = pytest.mark.skipif(not delaunay.tetgen_available(),
                                  reason="tetgenpy (morphogen[fast]) not installed")


def _lattice(side: int) -> np.ndarray:
    axes = [np.arange(side, dtype=float)] * 3
    return np.stack(np.meshgrid(*axes), -1).reshape(-1, 3)


def _sphere(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


@needs_tetgen
@pytest.mark.parametrize("n", [5, 40, 443, 3000])
@pytest.mark.parametrize("seed", range(3))
def test_tetgen_gives_qhulls_edges_on_random_points(n, seed):
    points = np.random.default_rng(seed).uniform(0, n ** (1 / 3), (n, 3))
    edges = tetgen_edges(points)
    assert edges is not None, "points in general position are TetGen's to triangulate"
    np.testing.assert_array_equal(edges, qhull_edges(points))


@needs_tetgen
def test_tetgen_gives_qhulls_edges_on_a_grown_embryo():
    import morphogen

    embryo = morphogen.develop("genomes/blob.yaml", seed=2, steps=120)
    np.testing.assert_array_equal(tetgen_edges(embryo.positions),
                                  qhull_edges(embryo.positions))


@needs_tetgen
def test_tetgen_gives_qhulls_edges_on_a_jittered_lattice():
    grid = _lattice(7)
    points = grid + np.random.default_rng(4).normal(0, 1e-3, grid.shape)
    edges = tetgen_edges(points)
    assert edges is not None
    np.testing.assert_array_equal(edges, qhull_edges(points))


DEGENERATE = {
    "exact cubic lattice (cospherical cubes)": lambda: _lattice(5),
    "points on one sphere": lambda: _sphere(200, 0),
    "a cube's corners and its centre": lambda: np.concatenate([_lattice(2), [[0.5, 0.5, 0.5]]]),
    "a flat layer in 3D": lambda: np.concatenate(
        [np.random.default_rng(1).uniform(0, 3, (60, 2)), np.zeros((60, 1))], axis=1),
    "coincident points": lambda: np.concatenate(
        [pts := np.random.default_rng(2).uniform(0, 4, (80, 3)), pts[[3, 17, 17]]]),
}


@needs_tetgen
@pytest.mark.parametrize("case", list(DEGENERATE))
def test_degenerate_inputs_are_handed_to_qhull(case):
    points = DEGENERATE[case]()
    assert tetgen_edges(points) is None, "TetGen's tie-break must not be used here"
    np.testing.assert_array_equal(delaunay_edges(points, "tetgen"), qhull_edges(points))
    np.testing.assert_array_equal(delaunay_edges(points, "auto"), qhull_edges(points))


@needs_tetgen
def test_one_cospherical_face_among_random_points_is_detected():
    rng = np.random.default_rng(5)
    points = rng.uniform(0, 6, (300, 3))
    square = np.array([[3, 3, 3], [3.5, 3, 3], [3, 3.5, 3], [3.5, 3.5, 3], [3, 3, 3.5]])
    points = np.concatenate([points[np.min(np.abs(points - 3.25), axis=1) > 1.0], square,
                             [[3.5, 3.5, 3.5]]])
    assert tetgen_edges(points) is None


def test_backend_names_and_dimensions_are_checked(monkeypatch):
    monkeypatch.delenv("MORPHOGEN_DELAUNAY", raising=False)
    with pytest.raises(ValueError, match="expected one of"):
        resolve("cgal", 3)
    assert resolve("qhull", 3) == "qhull"
    assert resolve("auto", 2) == "qhull"
    if delaunay.tetgen_available():
        assert resolve("auto", 3) == "tetgen"
        with pytest.raises(ValueError, match="3D only"):
            resolve("tetgen", 2)
    monkeypatch.setenv("MORPHOGEN_DELAUNAY", "qhull")
    assert resolve("auto", 3) == "qhull"
    monkeypatch.setenv("MORPHOGEN_DELAUNAY", "fastest")
    with pytest.raises(ValueError, match="MORPHOGEN_DELAUNAY"):
        resolve("auto", 3)


def test_a_2d_genome_asking_for_tetgen_is_refused():
    from morphogen.errors import GenomeError
    from morphogen.genome import load_genome

    with pytest.raises(GenomeError, match=r"development\.behaviours\.links\.backend"):
        load_genome({"dimensions": 2, "modules": {"body": {"sa": {
            "d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.05, "delta": 0.5,
            "k": 1.0, "gamma": 1.0}}}, "plugins": {"links": {"backend": "tetgen"}}})


@needs_tetgen
def test_both_backends_grow_the_same_embryo():
    import yaml

    import morphogen

    with open("genomes/blob.yaml") as f:
        genome = yaml.safe_load(f)
    def with_backend(backend: str) -> dict:
        links = {"links": {"backend": backend}}
        return {**genome, "development": {**genome["development"], "behaviours": links}}

    grown = {backend: morphogen.develop(with_backend(backend), seed=1, steps=150)
             for backend in ("qhull", "tetgen")}
    np.testing.assert_array_equal(grown["qhull"].positions, grown["tetgen"].positions)
    np.testing.assert_array_equal(grown["qhull"].links, grown["tetgen"].links)


@needs_tetgen
def test_the_compiled_tie_scan_answers_as_numpys_at_its_thresholds():
    """The tie scan's two paths make the same operations in the same order: with the
    tie or the rounding threshold exactly at (and a rounding either side of) a set's
    nearest tie, both mark the same points or both find the set uncertain."""
    import tetgenpy

    from morphogen import kernels

    rng = np.random.default_rng(7)
    for _ in range(20):
        points = rng.random((int(rng.integers(30, 300)), 3))
        io = tetgenpy.TetgenIO()
        io.setup_points(points)
        out = tetgenpy.tetrahedralize("QzenN", io)
        tets = np.asarray(out.tetrahedra(), dtype=np.int64)
        neighbours = np.asarray(out.neighbors(), dtype=np.int64)
        centred = points - points.mean(axis=0)
        unit = centred / np.sqrt(np.max(np.einsum("ij,ij->i", centred, centred)))
        nearest = _nearest_tie(unit, tets, neighbours)
        for at in (nearest, np.nextafter(nearest, 0), np.nextafter(nearest, 1)):
            for tolerance, rounding in ((at, 0.0), (1.0, at)):
                compiled = kernels.tie_scan(unit, tets, neighbours, tolerance, rounding)
                numpy = delaunay._tie_scan(unit, tets, neighbours, tolerance, rounding)
                assert (compiled is None) == (numpy is None)
                if numpy is not None:
                    np.testing.assert_array_equal(compiled, numpy)
        assert delaunay._tie_scan(unit, tets, neighbours, nearest, 0.0).sum() >= 5


def _nearest_tie(unit, tets, neighbours):
    """The least tolerance at which numpy's scan finds a tie, found by bisection."""
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if delaunay._tie_scan(unit, tets, neighbours, mid, 0.0).any():
            hi = mid
        else:
            lo = mid
    return hi


def _near_tie(t: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Random points about one cube's corner and its three neighbours, with the opposite
    corner moved off their sphere by a fraction ``t`` of its radius, all shifted by
    ``offset``; and the indices of the five corners."""
    rng = np.random.default_rng(5)
    base = rng.uniform(0, 6, (300, 3))
    base = base[np.min(np.abs(base - 3.25), axis=1) > 1.0]
    corners = np.array([[3, 3, 3], [3.5, 3, 3], [3, 3.5, 3], [3, 3, 3.5], [3.5, 3.5, 3.5]])
    centre = np.full(3, 3.25)
    corners[4] = centre + (corners[4] - centre) * (1 + t)
    points = np.concatenate([base, corners]) + offset
    return points, np.arange(len(base), len(points))


@needs_tetgen
@pytest.mark.parametrize(("t", "offset"), [(1e-11, 0.0), (-1e-11, 0.0), (1e-10, 0.0),
                                           (-1e-10, 0.0), (1e-9, 100.0), (-1e-9, 100.0)])
def test_a_near_tie_is_broken_on_its_neighbourhood_alike_from_either_backend(t, offset):
    """A face a hair from cospherical: TetGen (exact) and Qhull (rounded; at 100
    spreads from the origin it breaks this tie against the exact predicates) give one
    edge set, where only the edges of the tie's points come from Qhull on their
    neighbourhood."""
    points, corners = _near_tie(t, offset)
    tetgen = tetgen_edges(points)
    assert tetgen is not None, "a tie above Qhull's rounding is broken locally"
    np.testing.assert_array_equal(tetgen, qhull_edges(points))
    np.testing.assert_array_equal(delaunay_edges(points, "auto"), tetgen)
    whole, _ = delaunay._qhull(points)
    apart = ~np.isin(tetgen, corners).any(axis=1)
    away = ~np.isin(whole, corners).any(axis=1)
    assert np.isin(tetgen[apart] @ [len(points), 1], whole[away] @ [len(points), 1]).all()


@needs_tetgen
def test_the_tie_thresholds_grow_with_the_points_distance_from_the_origin():
    points, _ = _near_tie(0.0, 0.0)
    about_origin = points - points.mean(axis=0)
    assert delaunay.tie_thresholds(about_origin) == (delaunay.COSPHERICAL, delaunay.ROUNDING)
    assert delaunay.tie_thresholds(points)[0] > delaunay.COSPHERICAL
    far, _ = _near_tie(0.0, 100.0)
    tie, rounding = delaunay.tie_thresholds(far)
    assert tie > 300 * delaunay.COSPHERICAL
    assert rounding == pytest.approx(tie * delaunay.ROUNDING / delaunay.COSPHERICAL)


@needs_tetgen
def test_a_tie_within_qhulls_rounding_takes_qhulls_whole_triangulation():
    points, _ = _near_tie(1e-15, 0.0)
    assert tetgen_edges(points) is None
    np.testing.assert_array_equal(delaunay_edges(points, "tetgen"), delaunay._qhull(points)[0])


@needs_tetgen
def test_edges_read_from_the_tetrahedra_are_tetgens_own(monkeypatch):
    from morphogen import kernels

    assert kernels.available()
    rng = np.random.default_rng(4)
    for n in (6, 40, 300, 700):
        points = rng.random((n, 3)) * n ** (1 / 3)
        read = delaunay.tetgen_edges(points)
        with monkeypatch.context() as m:
            m.setattr(kernels, "TET_EDGES_MAX_POINTS", 0)  # TetGen's edge output
            own = delaunay.tetgen_edges(points)
        assert read is not None and np.array_equal(read, own)
        np.testing.assert_array_equal(read, qhull_edges(points))


@needs_tetgen
@pytest.mark.parametrize("seed", range(8))
def test_near_ties_anywhere_give_one_edge_set_from_either_backend(seed):
    """A near tie planted at a random place of a random cloud (inside it or on its
    hull), a random hair from cospherical, the cloud near the origin or 10 spreads
    from it: the backends agree, whether the tie is broken locally or not."""
    rng = np.random.default_rng(100 + seed)
    base = rng.uniform(0, 6, (int(rng.integers(80, 400)), 3))
    corner = rng.uniform(-0.5, 6.0, 3)
    cube = corner + 0.5 * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    centre = corner + 0.25
    t = rng.choice([-1, 1]) * 10.0 ** rng.uniform(-11.5, -9)
    cube[4] = centre + (cube[4] - centre) * (1 + t)
    base = base[np.min(np.abs(base[:, None, :] - cube[None]), axis=(1, 2)) > 0.4]
    points = np.concatenate([base, cube]) + rng.choice([0.0, 10.0]) * 6.0
    reference = qhull_edges(points)
    tetgen = tetgen_edges(points)
    if tetgen is not None:
        np.testing.assert_array_equal(tetgen, reference)
    np.testing.assert_array_equal(delaunay_edges(points, "tetgen"), reference)


@needs_tetgen
@pytest.mark.parametrize("offset", [0.0, 100.0])
def test_qhulls_wrong_tie_breaks_lie_well_below_the_tie_threshold(offset):
    """tools/tie_zone.py on one background: wherever Qhull's edges leave the exact
    ones, the face is ten times nearer its sphere than the tie threshold, so the scan
    finds it and both backends break it alike; Qhull keeps no coplanar point there."""
    from tool_module import load_tool

    row = load_tool("tie_zone").zone(offset, seeds=1)
    assert row["differs"] > 0, "the sweep reaches near ties that Qhull breaks wrongly"
    assert 10 * row["differs"] < row["tie"]
    assert row["coplanar"] == 0.0
