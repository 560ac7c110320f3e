"""Limb growth fields: the tip of bounded width, polarity memory and heading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from morphogen.plugins.division import persisted_axis
from morphogen.plugins.division_fields import TipDivision
from morphogen.plugins.meristem import widen

from morphogen import GenomeError, kernels
from morphogen.neighbors import build_graph

QUADRUPED = Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml"


def _straight_down_quadruped() -> dict:
    """The shipped quadruped with its legs headed straight down (``{N: 1, S: -1}``,
    not raked back): the tests of the heading's frame and splay below were measured on
    such legs, where a splayed front and back leg mirror each other."""
    import yaml

    genome = yaml.safe_load(QUADRUPED.read_text())
    for limb in ("short_limb", "long_limb"):
        genome["development"]["modules"][limb]["division"]["polarity"]["heading"] = {
            "N": 1, "S": -1}
    return genome


def test_widen_grows_a_tip_by_hops_inside_its_region_only():
    chain = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]])
    region = np.array([True, True, True, True, True, False])
    tip = np.zeros(6, bool)
    tip[2] = True
    assert np.flatnonzero(widen(tip, chain, region, 0)).tolist() == [2]
    assert np.flatnonzero(widen(tip, chain, region, 1)).tolist() == [1, 2, 3]
    assert np.flatnonzero(widen(tip, chain, region, 5)).tolist() == [0, 1, 2, 3, 4]


def test_polarity_blends_memory_with_the_local_axis():
    polarity = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    axis = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    kept = persisted_axis(polarity.copy(), np.array([0, 1]), axis, 1.0)
    assert np.allclose(kept, [[1, 0, 0], [0, 1, 0]]), "no memory yet: the axis"
    half = persisted_axis(polarity.copy(), np.array([0, 1]), axis, 0.5)
    assert np.allclose(half[0], [np.sqrt(0.5), np.sqrt(0.5), 0])
    assert np.allclose(np.linalg.norm(half, axis=1), 1.0)


def test_polarity_is_remembered_for_the_daughters():
    polarity = np.zeros((3, 3))
    persisted_axis(polarity, np.array([2]), np.array([[0.0, 0.0, 2.0]]), 0.7)
    assert np.allclose(polarity[2], [0, 0, 1])


def test_a_polarity_needs_persistence_and_a_heading():
    with pytest.raises(ValueError, match="persistence"):
        TipDivision(kind="tip", column="limb.S", persistence=0.0,
                    polarity={"heading": {"N": 1, "S": -1}})
    with pytest.raises(ValueError, match="at least 1"):
        TipDivision(kind="tip", column="limb.S", polarity={"heading": {}})
    with pytest.raises(ValueError, match="heading"):
        TipDivision(kind="tip", column="limb.S", polarity={"leading": True})


def test_a_genome_with_a_bad_heading_is_a_genome_error(tmp_path):
    import yaml

    from morphogen.genome import load_genome

    genome = yaml.safe_load(QUADRUPED.read_text())
    genome["development"]["modules"]["short_limb"]["division"]["persistence"] = 0.0
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(genome))
    with pytest.raises(GenomeError, match="persistence"):
        load_genome(path)


def test_a_heading_must_name_root_gradients(tmp_path):
    import yaml

    from morphogen.genome import load_genome

    genome = yaml.safe_load(QUADRUPED.read_text())
    genome["development"]["modules"]["short_limb"]["division"]["polarity"]["heading"] = {"Q": 1}
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(genome))
    with pytest.raises(GenomeError,
                       match=r"modules\.short_limb\.division\.polarity\.heading.*'Q'"):
        load_genome(path)


def test_the_leading_face_is_where_the_polarity_points():
    from morphogen.plugins.meristem import leading_tip

    # a column of five cells along z, polarity pointing down (-z), plus a
    # side cell next to the bottom one
    x = np.array([[0, 0, 4.0], [0, 0, 3], [0, 0, 2], [0, 0, 1], [0, 0, 0], [1, 0, 0]])
    links = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [3, 5]])
    region = np.ones(6, bool)
    down = np.tile([0.0, 0.0, -1.0], (6, 1))
    counter = np.array([0, 1, 2, 3, 4, 4])
    piece = np.zeros(6, np.int64)
    tip = leading_tip(x, links, region, down, counter, 0, 0, piece)
    assert np.flatnonzero(tip).tolist() == [4, 5], "the bottom face, top of the counter"
    up = -down
    tip = leading_tip(x, links, region, up, counter, 0, 0, piece)
    assert np.flatnonzero(tip).tolist() == [0], "polarity up: the top cell leads"
    none = leading_tip(x, links, region, np.zeros((6, 3)), counter, 0, 0, piece)
    assert not none.any(), "cells without polarity never lead"


def test_outward_and_leading_belong_to_a_polarity():
    for field in ({"leading": True}, {"outward": 1.0}, {"shared_heading": True}):
        with pytest.raises(ValueError, match="Extra inputs are not permitted"):
            TipDivision(kind="tip", column="limb.S", **field)


def test_tip_counter_counts_hops_from_each_pieces_far_end():
    from morphogen.plugins.structure import tip_counter

    # two pieces: cells 0-1-2-3 (counter from cell 0) and 4-5 (counter from 4)
    links = np.array([[0, 1], [1, 2], [2, 3], [4, 5]])
    cells = np.arange(6)
    counter = np.array([0, 1, 2, 3, 0, 1])
    piece = np.array([0, 0, 0, 0, 1, 1])
    assert tip_counter(links, cells, counter, piece).tolist() == [3, 2, 1, 0, 1, 0]


def test_a_sources_parent_bias_must_name_root_gradients(tmp_path):
    import yaml

    from morphogen.genome import load_genome

    genome = yaml.safe_load(QUADRUPED.read_text())
    axes = genome["development"]["modules"]["short_limb"]["behaviours"]["gradients"]["axes"]
    axes[0]["seek"]["parent"] = {"Q": -2}
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(genome))
    with pytest.raises(GenomeError, match=r"seek\.parent: 'Q' is not an axis of the root"):
        load_genome(path)


def test_a_parent_bias_draws_a_limb_base_toward_the_parent_pole():
    """Seek.parent {N: -2}: the limb's base source sits where the body cells it
    touches are nearest the body's N pole; the embryo still grows four legs."""

    import morphogen

    genome = _straight_down_quadruped()
    for limb in ("short_limb", "long_limb"):
        axes = genome["development"]["modules"][limb]["behaviours"]["gradients"]["axes"]
        axes[0]["seek"]["parent"] = {"N": -2}
    embryo = morphogen.develop(genome, seed=0)
    assert embryo.n_cells > 300
    g_n, body = embryo.gradients["N"], embryo.module == 0
    i, j = embryo.links[:, 0], embryo.links[:, 1]

    def parent_reading(cell: int) -> float:
        across = np.concatenate([j[(i == cell) & body[j]], i[(j == cell) & body[i]]])
        return float(g_n[across].mean()) if len(across) else np.inf

    for limb in ("short_limb", "long_limb"):
        bases = np.flatnonzero(embryo.columns[f"source:{limb}.S"])
        assert len(bases) == 2, "one base per leg"
        junction = [parent_reading(c) for c in np.flatnonzero(embryo.module > 0)]
        junction = [v for v in junction if np.isfinite(v)]
        for base in bases:
            assert parent_reading(base) <= np.median(junction), "the base keeps to the N side"


def test_splay_names_axes_of_two_root_gradients(tmp_path):
    import yaml

    from morphogen.genome import load_genome

    with pytest.raises(ValueError, match=r"splay.*'WE'"):
        TipDivision(kind="tip", column="limb.S",
                    polarity={"heading": {"S": -1}, "splay": {"WE": 1.0}})
    genome = yaml.safe_load(QUADRUPED.read_text())
    genome["development"]["modules"]["short_limb"]["division"]["polarity"]["splay"] = {
        "W-Q": 1.0}
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(genome))
    with pytest.raises(GenomeError, match=r"short_limb\.division\.polarity\.splay\.W-Q.*'Q'"):
        load_genome(path)


def _legs(embryo) -> list[np.ndarray]:
    from morphogen.plugins.meristem import region_pieces

    limb = embryo.module > 0
    piece = region_pieces(embryo.links, limb, embryo.n_cells)
    return [np.flatnonzero(limb & (piece == p)) for p in np.unique(piece[limb])]


def test_a_shared_heading_grows_each_leg_on_one_polarity_and_splay_spreads_them():
    """polarity.shared: every cell of a leg carries the same polarity (the founding
    patch's mean); splay {W-E, F-B}: the feet land farther from the body's axis."""
    import yaml

    import morphogen

    base = _straight_down_quadruped()
    grown = {}
    # headed by the hop counts' local gradient (a heading from the axes is the same
    # for every cell, shared or not)
    local = {"frame": "gradient", "outward": 1.0}
    for label, extra in (("plain", {**local, "shared": False, "splay": None}),
                         ("splayed", {**local, "shared": True,
                                      "splay": {"W-E": 1.0, "F-B": 1.0}})):
        genome = yaml.safe_load(yaml.safe_dump(base))
        for limb in ("short_limb", "long_limb"):
            genome["development"]["modules"][limb]["division"]["polarity"].update(extra)
        grown[label] = morphogen.develop(genome, seed=1)

    def spread(embryo) -> list[float]:
        return [float(np.ptp(embryo.columns["polarity"][cells], axis=0).max())
                for cells in _legs(embryo)]

    assert len(_legs(grown["splayed"])) == 4
    assert max(spread(grown["splayed"])) < 1e-12
    assert max(spread(grown["plain"])) > 1e-3

    def feet_out(embryo) -> float:
        """Mean distance of the feet (each leg's cell farthest toward the body's S
        source) from the body's S-N axis, development units."""
        centre = embryo.positions[embryo.module == 0].mean(axis=0)
        x = embryo.positions - centre
        south = np.flatnonzero(embryo.columns["source:S"])[0]
        down = x[south] / np.linalg.norm(x[south])
        feet = [cells[np.argmax(x[cells] @ down)] for cells in _legs(embryo)]
        lateral = x[feet] - np.outer(x[feet] @ down, down)
        return float(np.linalg.norm(lateral, axis=1).mean())

    assert feet_out(grown["splayed"]) > 1.2 * feet_out(grown["plain"])


def _feet_ahead(genome: dict, seed: int) -> list[float]:
    """|x| of each leg's lowest cell in the body's frame (x ahead), development units."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    import morphogen
    from morphogen.physics import compile_body

    body = compile_body(morphogen.develop(genome, seed=seed))
    a, b = body.links[:, 0], body.links[:, 1]
    inside = (body.module[a] == body.module[b]) & (body.module[a] > 0)
    graph = coo_matrix((np.ones(int(inside.sum())), (a[inside], b[inside])),
                       shape=(body.n, body.n))
    piece = connected_components(graph, directed=False)[1]
    out = []
    for p in np.unique(piece[body.module > 0]):
        cells = np.flatnonzero(piece == p)
        if len(cells) >= 5:
            out.append(abs(float(body.positions[cells[np.argmin(body.positions[cells, 2])], 0])))
    return out


def test_splay_from_the_body_axes_sends_every_leg_toward_its_corner():
    # seed 8 of the quadruped headed by the hop counts' local gradient (the genome
    # before frame axes): with the splay of the hop-count gradient too one leg
    # grows sideways, its foot 1.8 units from the body's F-B mid-plane (docs/physics.md)

    genome = _straight_down_quadruped()
    genome.pop("expect")
    polarities = [genome["development"]["modules"][limb]["division"]["polarity"]
                  for limb in ("short_limb", "long_limb")]
    for polarity in polarities:
        polarity.update(frame="gradient", outward=1.0, splay_frame="gradient")
    assert min(_feet_ahead(genome, 8)) < 2.5
    for polarity in polarities:
        polarity["splay_frame"] = "axes"
    feet = _feet_ahead(genome, 8)
    assert len(feet) == 4 and min(feet) > 3.0, feet


def test_a_heading_read_from_the_body_axes_is_the_same_for_every_cell():
    from types import SimpleNamespace

    from morphogen.plugins.division import axes_heading

    # a root of four cells around the origin, its N source at +z and S source at -z
    positions = np.array([[0.0, 0, 2], [0, 0, -2], [1, 0, 0], [-1, 0, 0], [5, 5, 5]])
    columns = {"source:N": np.array([1, 0, 0, 0, 0], bool),
               "source:S": np.array([0, 1, 0, 0, 0], bool)}
    ctx = SimpleNamespace(module=np.array([0, 0, 0, 0, 1]), positions=positions,
                          columns=columns, column=columns.__getitem__, dim=3)
    # {N: 1, S: -1}: away from N (down) and toward S (down)
    assert np.allclose(axes_heading(ctx, {"N": 1.0, "S": -1.0}), [0, 0, -1])
    assert np.allclose(axes_heading(ctx, {"S": 1.0}), [0, 0, 1])
    assert np.allclose(axes_heading(ctx, {"F": 1.0}), 0)  # no such source: no heading


def test_a_heading_read_from_the_axes_needs_root_sources():
    with pytest.raises(ValueError, match="frame axes"):
        TipDivision(kind="tip", column="limb.S", polarity={"heading": {"env:light": 1.0}})


def test_legs_headed_from_the_body_axes_start_at_one_tilt():
    """polarity frame axes (outward 0): the four legs of seed 3 start within a few
    degrees of one tilt from the body's S-N axis; headed by the hop counts' local
    gradient (outward 1, as in the genome before) they start 20 degrees apart."""
    import yaml
    from morphogen.plugins.meristem import region_pieces

    import morphogen

    base = _straight_down_quadruped()
    base.pop("expect")
    # the legs are founded at step 427 and keep their heading
    base["development"].setdefault("limits", {})["max_steps"] = 600
    spread = {}
    for frame, outward in (("gradient", 1.0), ("axes", 0.0)):
        genome = yaml.safe_load(yaml.safe_dump(base))
        for limb in ("short_limb", "long_limb"):
            genome["development"]["modules"][limb]["division"]["polarity"].update(
                frame=frame, outward=outward)
        embryo = morphogen.develop(genome, seed=3)
        limb = embryo.module > 0
        piece = region_pieces(embryo.links, limb, embryo.n_cells)
        source = {a: embryo.positions[embryo.columns[f"source:{a}"]].mean(axis=0) for a in "SN"}
        down = (source["S"] - source["N"]) / np.linalg.norm(source["S"] - source["N"])
        polarity = embryo.columns["polarity"]
        tilt = [np.degrees(np.arccos(polarity[np.flatnonzero(limb & (piece == p))[0]] @ down))
                for p in np.unique(piece[limb])]
        assert len(tilt) == 4
        spread[frame] = float(np.ptp(tilt))
    assert spread["axes"] < 10.0 < 15.0 < spread["gradient"], spread


@pytest.mark.skipif(not kernels.exact_available(),
                    reason="numba not installed")
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_leading_tip_is_the_numpy_one(dim, seed):
    """kernels.leading_tip gives meristem.leading_tip's cells, over widths, radii, pieces,
    cells without polarity or counter, and polarities along the links themselves."""
    from morphogen.plugins.meristem import AHEAD_COS, leading_tip, region_pieces

    rng = np.random.default_rng(10 * dim + seed)
    n = 160
    x = rng.uniform(0, 6, (n, dim))
    graph = build_graph(x, 1.5, np.zeros(n, np.int16), 0)
    region = rng.random(n) < 0.85
    polarity = rng.normal(size=(n, dim))
    polarity /= np.linalg.norm(polarity, axis=1, keepdims=True)
    polarity[rng.random(n) < 0.1] = 0.0
    i, j = graph.links[::7, 0], graph.links[::7, 1]  # some polarities along a link
    polarity[i] = (x[j] - x[i]) / np.linalg.norm(x[j] - x[i], axis=1, keepdims=True)
    counter = np.where(rng.random(n) < 0.1, -1, rng.integers(0, 9, n)).astype(np.int32)
    piece = region_pieces(graph.links, region, n)
    found = 0
    for width, radius in ((0, 0), (1, 1), (2, 3)):
        want = leading_tip(x, graph.links, region, polarity, counter, width, radius, piece)
        got = kernels.leading_tip(x, graph.links, region, polarity, counter, width, radius,
                                  piece, AHEAD_COS)
        assert np.array_equal(got, want), (width, radius)
        found += int(want.sum())
    assert found > 0


def test_compiled_region_pieces_are_scipys_labels():
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    from morphogen import kernels

    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 120))
        links = np.sort(rng.integers(0, n, size=(int(rng.integers(0, 3 * n)), 2)), axis=1)
        region = rng.random(n) < rng.random()
        inside = region[links[:, 0]] & region[links[:, 1]]
        i, j = links[inside, 0], links[inside, 1]
        adjacency = sp.csr_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        expected = connected_components(adjacency, directed=False)[1]
        assert np.array_equal(kernels.region_pieces(links, region, n), expected)


def test_a_division_gradient_over_some_cells_is_the_whole_fields_rows_bit_for_bit():
    from morphogen.neighbors import build_graph, link_gradient

    rng = np.random.default_rng(1)
    x = rng.random((400, 3)) * 7
    graph = build_graph(x, 1.6, np.zeros(400, dtype=np.int64), 0)
    assert graph.compiled
    values = rng.integers(0, 9, 400).astype(float)
    cells = rng.choice(400, 25, replace=False)
    assert np.array_equal(link_gradient(graph, x, values, cells),
                          link_gradient(graph, x, values)[cells])
