"""The numpy hop counters (plugins/gradients.py) on a region small enough to follow by hand.

Seven cells, links (0,1) (0,5) (1,2) (2,3) (3,6) (4,5); the region is cells 0-4:
the path 0-1-2-3 and cell 4 on its own, with one link leaving the region from
cells 0, 3 and 4. Every value below is counted on that picture; so a changed
comparison, index or hop in the counters fails one of these tests (``make
mutants``, docs/reliability.md). The compiled loops give the same values
(tests/test_gradients.py compares them).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from morphogen.plugins import gradients
from morphogen.plugins.gradients import (
    UNREACHED,
    Axis,
    GradientParams,
    Seek,
    concentration,
    counter_step,
    neighbour_min,
    quorum_stop,
    region_base,
    relax,
)
from pydantic import ValidationError

import morphogen

U = UNREACHED
LINKS = np.array([(0, 1), (0, 5), (1, 2), (2, 3), (3, 6), (4, 5)], dtype=np.int64)
INSIDE = np.array([True] * 5 + [False] * 2)


class Graph:
    """What region_base reads of a link graph: its sorted links and its memo."""

    def __init__(self, links: np.ndarray) -> None:
        self.links = links
        self.cache: dict[str, dict] = {}

    def memo(self, owner: str) -> dict:
        return self.cache.setdefault(owner, {})


@pytest.fixture
def region():
    return region_base(Graph(LINKS), 0, INSIDE).region(None)


def col(*values):
    return np.array(values, dtype=np.int64)[:, None]


def test_the_region_holds_its_inner_links_in_csr_order():
    graph = Graph(LINKS)
    base = region_base(graph, 0, INSIDE)
    np.testing.assert_array_equal(base.cells, [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(base.entry_row, [0, 1, 1, 2, 2, 3])
    np.testing.assert_array_equal(base.indices, [1, 0, 2, 1, 3, 2])
    np.testing.assert_array_equal(base.entry_link, [0, 0, 2, 2, 3, 3])
    np.testing.assert_array_equal(base.outside, [1, 0, 0, 1, 1])
    assert base.indices.dtype == np.int32
    assert region_base(graph, 0, INSIDE.copy()) is base  # memoised by the cells
    other = region_base(graph, 0, np.array([True, True] + [False] * 5))
    assert other is not base
    np.testing.assert_array_equal(other.outside, [1, 1])
    closed = region_base(Graph(LINKS), 1, np.ones(7, bool))
    np.testing.assert_array_equal(closed.outside, np.zeros(7))
    assert closed.outside.dtype == np.int64  # the dtype of the counts of leaving links
    region = base.region(None)
    np.testing.assert_array_equal(region.indptr, [0, 1, 3, 5, 6, 6])
    np.testing.assert_array_equal(region.degree, [1, 2, 2, 1, 0])
    comp = region.component
    assert len(set(comp[:4].tolist())) == 1 and comp[4] != comp[0]
    np.testing.assert_array_equal(region.matrix.toarray(), [
        [0, 1, 0, 0, 0], [1, 0, 1, 0, 0], [0, 1, 0, 1, 0], [0, 0, 1, 0, 0], [0] * 5])
    cut = base.region(base.entry_link != 2)  # without the link (1, 2)
    np.testing.assert_array_equal(cut.indptr, [0, 1, 2, 3, 4, 4])
    np.testing.assert_array_equal(cut.indices, [1, 0, 3, 2])
    assert cut.component[0] == cut.component[1] != cut.component[2] == cut.component[3]
    assert cut.component[4] not in cut.component[:4]


def test_a_region_past_32767_cells_keeps_its_rows_in_order():
    n = 40_000
    path = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
    base = region_base(Graph(path), 0, np.ones(n, bool))
    assert np.all(np.diff(base.entry_row) >= 0) and base.entry_row[-1] == n - 1
    np.testing.assert_array_equal(base.indices[-3:], [n - 3, n - 1, n - 2])


def test_the_matrix_is_built_from_the_csr_arrays_when_missing(region):
    region.csr = None
    np.testing.assert_array_equal(region.matrix.toarray()[1], [1, 0, 1, 0, 0])
    assert region.matrix is region.csr


def test_neighbour_min_over_the_padded_table(region):
    np.testing.assert_array_equal(gradients._neighbour_table(region),
                                  [[1, 0, 1, 2, 5], [5, 2, 3, 5, 5]])
    values = np.array([[10, 1], [20, 2], [30, 3], [40, 4], [50, 5]], dtype=np.int64)
    np.testing.assert_array_equal(neighbour_min(region, values),
                                  [[20, 2], [10, 1], [20, 2], [30, 3], [U, U]])
    floats = neighbour_min(region, values.astype(np.float64))
    np.testing.assert_array_equal(floats[:4, 0], [20, 10, 20, 30])
    assert floats.dtype == np.float64
    narrow = neighbour_min(region, values.astype(np.int32))  # padded with int32's largest
    assert narrow.dtype == np.int32
    np.testing.assert_array_equal(narrow, [[20, 2], [10, 1], [20, 2], [30, 3], [U, U]])
    lone = region_base(Graph(LINKS), 2, np.array([True, False, True] + [False] * 4)).region(None)
    np.testing.assert_array_equal(neighbour_min(lone, col(1, 2)), col(U, U))
    assert neighbour_min(lone, col(1, 2).astype(np.float64)).dtype == np.float64


def test_counters_travel_one_hop_per_step_or_fully(region):
    src = np.zeros((5, 1), bool)
    src[0] = True
    start = np.full((5, 1), U, np.int64)
    np.testing.assert_array_equal(relax(region, start, src, 1), col(0, 1, U, U, U))
    np.testing.assert_array_equal(relax(region, start, src, 2), col(0, 1, 2, U, U))
    np.testing.assert_array_equal(relax(region, start, src, 5), col(0, 1, 2, 3, U))
    np.testing.assert_array_equal(relax(region, start, src, "full"), col(0, 1, 2, 3, U))
    # synchronous: each cell takes 1 + its neighbours' values before the hop (its own old
    # value is not kept: cell 3's 1 becomes 10); the source's counter is 0 whatever it held
    np.testing.assert_array_equal(relax(region, col(7, 9, 9, 1, U), src, 1),
                                  col(0, 1, 2, 10, U))
    none = np.zeros((5, 1), bool)
    np.testing.assert_array_equal(relax(region, start, none, "full"), col(U, U, U, U, U))
    two = np.zeros((5, 2), bool)
    two[[0, 3], 0] = True
    two[4, 1] = True
    full = relax(region, np.full((5, 2), U, np.int64), two, "full")
    np.testing.assert_array_equal(full, [[0, U], [1, U], [1, U], [0, U], [U, 0]])
    assert full.dtype == np.int64
    assert relax(region, start, src, 0)[0, 0] == 0


def test_quorum_stops_the_cells_whose_counter_reaches_g_max(region):
    g = np.array([[0, U], [1, U], [2, U], [3, 1], [U, U]], dtype=np.int64)
    before = np.array([True, False, False, False, False])
    once = SimpleNamespace(g_max=2, quorum="once")
    np.testing.assert_array_equal(quorum_stop(g, before, once), [1, 0, 1, 1, 0])
    back = SimpleNamespace(g_max=2, quorum="reversible")
    np.testing.assert_array_equal(quorum_stop(g, before, back), [0, 0, 1, 1, 0])
    three = SimpleNamespace(g_max=3, quorum="reversible")
    np.testing.assert_array_equal(quorum_stop(g, before, three), [0, 0, 0, 1, 0])


AXES = [Axis(source="A", seek=Seek(far_from=["B"], border=0.5)),
        Axis(source="B", seek=Seek(far_from=["A"], equator=[("A", "B")]))]


def test_the_seek_plan_indexes_the_rules_padded_with_a_zero_column(monkeypatch):
    monkeypatch.setattr(gradients, "_PLANS", {})  # not the plans of the tests before
    far, p, q, border = gradients._make_plan(AXES, ("A", "B"))
    np.testing.assert_array_equal(far, [[1], [0]])
    np.testing.assert_array_equal(p, [[2], [0]])
    np.testing.assert_array_equal(q, [[2], [1]])
    np.testing.assert_array_equal(border, [0.5, 0.0])
    assert border.dtype == np.float64
    wide = [Axis(source="A", seek=Seek(far_from=["B", "C"])), Axis(source="B"),
            Axis(source="C", seek=Seek(equator=[("A", "B"), ("B", "C")]))]
    far, p, q, _ = gradients._make_plan(wide, ("A", "B", "C"))
    np.testing.assert_array_equal(far, [[1, 2], [3, 3], [3, 3]])
    np.testing.assert_array_equal(p, [[3, 3], [3, 3], [0, 1]])
    np.testing.assert_array_equal(q, [[3, 3], [3, 3], [1, 2]])
    assert [a.shape for a in gradients._make_plan([Axis(source="A")], ("A",))[:3]] == [(1, 0)] * 3
    plan = gradients._score_plan(AXES, ("A", "B"))
    assert gradients._score_plan(AXES, ("A", "B")) is plan
    assert gradients._score_plan(list(AXES), ("A", "B")) is not plan


def test_the_plans_memo_is_bounded(monkeypatch):
    monkeypatch.setattr(gradients, "_PLANS", {})
    kept = [[Axis(source="A")] for _ in range(70)]
    sizes = []
    for axes in kept:
        gradients._score_plan(axes, ("A",))
        sizes.append(len(gradients._PLANS))
    assert sizes[:65] == list(range(1, 66)) and sizes[65:] == [1, 2, 3, 4, 5]


def test_seek_scores_add_far_counters_equator_penalties_and_the_border(region):
    g = np.array([[0, 3], [1, 2], [2, 1], [3, 0], [U, U]], dtype=np.int64)
    scores = gradients._scores(AXES, ["A", "B"], g, region, 2.0)
    # A: g_B + 0.5 outside; B: g_A - 2 (|g_A - g_B| - 1)+; unknown counters: -inf
    np.testing.assert_array_equal(scores, [[3.5, -4.0], [2.0, 1.0], [1.0, 2.0],
                                           [0.5, -1.0], [-np.inf, -np.inf]])
    rows = gradients._scores(AXES, ["A", "B"], g, region, 2.0, np.array([1, 3]))
    np.testing.assert_array_equal(rows, [[2.0, 1.0], [0.5, -1.0]])
    half = g.copy()
    half[0, 1] = U  # B unknown at cell 0: A (far from B) and B (its equator) unknown there
    np.testing.assert_array_equal(gradients._scores(AXES, ["A", "B"], half, region, 2.0)[0],
                                  [-np.inf, -np.inf])
    own = g.copy()
    own[0, 0] = U  # A unknown at cell 0: A's score (far from B) is known there, B's is not
    np.testing.assert_array_equal(gradients._scores(AXES, ["A", "B"], own, region, 2.0)[0],
                                  [3.5, -np.inf])
    wide = [Axis(source="A", seek=Seek(far_from=["B", "C"])), Axis(source="B"),
            Axis(source="C")]
    three = np.array([[0, 3, 1], [1, 2, U], [2, U, 5], [3, 0, 2], [U, U, U]], dtype=np.int64)
    np.testing.assert_array_equal(  # g_B + g_C, known where both are
        gradients._scores(wide, ["A", "B", "C"], three, region, 1.0)[:, 0],
        [4.0, -np.inf, -np.inf, 2.0, -np.inf])
    alone = [Axis(source="A", seek=Seek(border=2.0))]
    np.testing.assert_array_equal(gradients._scores(alone, ["A"], g[:, :1], region, 1.0)[:, 0],
                                  [2.0, 0.0, 0.0, 2.0, 2.0])


def test_a_hop_may_visit_the_cells_next_to_a_source(region):
    src = np.zeros((5, 2), bool)
    src[1, 0] = src[3, 1] = True
    np.testing.assert_array_equal(gradients._near_sources(region, src, 1), [0, 1, 2, 3])
    src = np.zeros((5, 2), bool)
    src[2, 0] = src[3, 1] = True
    np.testing.assert_array_equal(gradients._near_sources(region, src, 1), [1, 2, 3])
    src = np.zeros((5, 1), bool)
    src[0] = True
    np.testing.assert_array_equal(gradients._near_sources(region, src, 1), [0, 1])
    np.testing.assert_array_equal(gradients._near_sources(region, src, 2), [0, 1, 2])
    src[4] = True
    np.testing.assert_array_equal(gradients._near_sources(region, src, 1), [0, 1, 4])


def test_each_piece_gets_one_source_per_axis(region):
    usual = np.zeros((5, 2), bool)
    usual[2, 0] = usual[4, 0] = usual[0, 1] = usual[4, 1] = True
    got = gradients._one_source_per_component(region, usual)
    np.testing.assert_array_equal(got, usual)
    assert got is not usual
    merged = np.zeros((5, 2), bool)
    merged[[2, 1], 0] = True  # two sources in one piece: the lowest cell keeps the role
    got = gradients._one_source_per_component(region, merged)
    np.testing.assert_array_equal(np.flatnonzero(got[:, 0]), [1, 4])
    np.testing.assert_array_equal(np.flatnonzero(got[:, 1]), [0, 4])  # none: first cells


def test_an_empty_region_has_no_pieces_and_no_sources():
    empty = region_base(Graph(LINKS), 3, np.zeros(7, bool)).region(None)
    got = gradients._one_source_per_component(empty, np.zeros((0, 2), bool))
    assert got.shape == (0, 2)


def test_sources_hop_uphill_and_never_onto_another_source(region):
    scores = np.array([[0, 0], [1, 5], [2, 1], [3, 1], [9, 0]], dtype=np.float64)
    src = np.zeros((5, 2), bool)
    src[0] = True  # both sources start on cell 0
    gradients._hop_sources(region, src, scores, 1)
    # A moves first to cell 1; B's only neighbour is then taken
    np.testing.assert_array_equal(np.flatnonzero(src[:, 0]), [1])
    np.testing.assert_array_equal(np.flatnonzero(src[:, 1]), [0])
    src = np.zeros((5, 2), bool)
    src[0] = True
    gradients._hop_sources(region, src, scores, 3)
    np.testing.assert_array_equal(np.flatnonzero(src[:, 0]), [3])
    np.testing.assert_array_equal(np.flatnonzero(src[:, 1]), [1])
    flat = np.ones((5, 1))
    src = np.zeros((5, 1), bool)
    src[2] = True
    gradients._hop_sources(region, src, flat, 2)  # a tie is no reason to move
    np.testing.assert_array_equal(np.flatnonzero(src[:, 0]), [2])
    peak = np.array([[0.0], [1.0], [0.5], [2.0], [0.0]])
    gradients._hop_sources(region, src, peak, 1)  # of neighbours 1 and 3 the higher
    np.testing.assert_array_equal(np.flatnonzero(src[:, 0]), [3])
    lone = np.zeros((5, 1), bool)
    lone[4] = True
    gradients._hop_sources(region, lone, peak, 1)
    np.testing.assert_array_equal(np.flatnonzero(lone[:, 0]), [4])
    # A and C on cell 1, B on cell 2: A leaves for cell 0; cell 1, still C's, is not B's
    # to take (the highest of B's neighbours); C stays (its scores are flat)
    three = np.zeros((5, 3), bool)
    three[1, [0, 2]] = three[2, 1] = True
    uphill = np.array([[5, 0, 0], [0, 9, 0], [0, 0, 0], [0, 1, 0], [0, 0, 0]], float)
    gradients._hop_sources(region, three, uphill, 1)
    np.testing.assert_array_equal(np.flatnonzero(three[:, 0]), [0])
    np.testing.assert_array_equal(np.flatnonzero(three[:, 1]), [3])
    np.testing.assert_array_equal(np.flatnonzero(three[:, 2]), [1])


def test_a_counter_step_relaxes_places_sources_and_stops(region):
    params = GradientParams(hops_per_step=1, source_hops_per_step=0, g_max=1)
    g_in = np.array([[-1], [-1], [-1], [-1], [-1]], dtype=np.int32)
    src = np.zeros((5, 1), bool)
    src[0] = True
    axes = [Axis(source="A")]
    g, sources, stop = counter_step(region, g_in, src, np.zeros(5, bool), axes, ["A"], params)
    # cell 4, a piece of its own, gets its own source
    np.testing.assert_array_equal(g, col(0, 1, -1, -1, 0))
    np.testing.assert_array_equal(np.flatnonzero(sources[:, 0]), [0, 4])
    np.testing.assert_array_equal(stop, [0, 1, 0, 0, 0])
    assert counter_step(region, g_in, src, None, axes, ["A"], params)[2] is None
    moving = GradientParams(hops_per_step=2, source_hops_per_step=1)
    far = [Axis(source="A", seek=Seek(far_from=["B"])), Axis(source="B")]
    both = np.zeros((5, 2), bool)
    both[0] = both[4] = True
    start = np.full((5, 2), -1, np.int32)
    g, sources, _ = counter_step(region, start, both, None, far, ["A", "B"], moving)
    np.testing.assert_array_equal(g, [[0, 0], [1, 1], [2, 2], [-1, -1], [0, 0]])
    # A climbs B's counter (1 at cell 1 > 0 at cell 0); B stays
    np.testing.assert_array_equal(np.flatnonzero(sources[:, 0]), [1, 4])
    np.testing.assert_array_equal(np.flatnonzero(sources[:, 1]), [0, 4])
    held = counter_step(region, start, both, None, far, ["A", "B"], moving,
                        move_sources=False)[1]
    np.testing.assert_array_equal(np.flatnonzero(held[:, 0]), [0, 4])
    bias = np.zeros((5, 2))
    bias[1, 0] = -5.0  # the parent's pull makes cell 1 worse than cell 0
    biased = counter_step(region, start, both, None, far, ["A", "B"], moving, bias=bias)[1]
    np.testing.assert_array_equal(np.flatnonzero(biased[:, 0]), [0, 4])


def test_concentration_reads_exp_minus_kappa_g():
    np.testing.assert_allclose(concentration(np.array([0, 2, -1]), 0.5),
                               [1.0, np.exp(-1.0), 0.0])


def test_hops_per_step_is_at_least_one_or_full():
    with pytest.raises(ValidationError, match="hops_per_step must be >= 1 or 'full'"):
        GradientParams(hops_per_step=0)
    assert GradientParams(hops_per_step=1).hops_per_step == 1
    assert GradientParams(hops_per_step="full").hops_per_step == "full"


def test_same_compares_arrays_or_two_nones():
    a = np.array([1, 2])
    assert gradients._same(None, None)
    assert not gradients._same(a, None) and not gradients._same(None, a)
    assert gradients._same(a, a.copy()) and not gradients._same(a, np.array([1, 3]))
    assert type(gradients._same(a, a.copy())) is bool


def test_regions_are_the_same_when_their_links_are(region):
    assert gradients._same_region(region, region)
    copy = gradients.RegionGraph(region.cells.copy(), region.indptr.copy(),
                                 region.indices.copy(), region.degree, region.outside.copy(),
                                 None, region.component)
    assert gradients._same_region(region, copy)
    for name in ("cells", "indptr", "indices", "outside"):
        changed = gradients.RegionGraph(**{**vars(copy), name: getattr(copy, name) + 1})
        assert not gradients._same_region(region, changed), name


def test_the_equator_is_where_both_counters_are_known_and_close():
    columns = {"a": np.array([0, 1, 2, -1, 3, 5], np.int32),
               "b": np.array([0, 3, 1, 2, 5, -1], np.int32)}
    ctx = SimpleNamespace(column=columns.__getitem__)
    np.testing.assert_array_equal(gradients.equator(ctx, "a", "b"), [1, 0, 1, 0, 0, 0])
    np.testing.assert_array_equal(gradients.equator(ctx, "a", "b", 2), [1, 1, 1, 0, 1, 0])
    np.testing.assert_array_equal(gradients.equator(ctx, "b", "a", 0), [1, 0, 0, 0, 0, 0])


def test_the_parent_bias_averages_the_root_counters_over_links_to_root_cells():
    """Cells 0-2 and 6 are root cells with counters; 8 is a root cell with N unknown, 9 a
    cell of a third module with counters; 3, 4, 5, 7 are the sub-module's region."""
    module = np.array([0, 0, 0, 1, 1, 1, 0, 1, 0, 2])
    links = np.array([(0, 3), (1, 3), (2, 4), (3, 4), (3, 6), (4, 5), (4, 7), (5, 6),
                      (7, 8), (7, 9)], dtype=np.int64)
    columns = {"N": np.array([0, 1, 2, -1, -1, -1, 3, -1, -1, 0], np.int32),
               "S": np.array([2, 1, 0, -1, -1, -1, 5, -1, 4, 0], np.int32)}
    ctx = SimpleNamespace(genome=SimpleNamespace(module_names=["body", "limb", "tail"]),
                          module=module, links=links, n_cells=10, column=columns.__getitem__)
    axes = [Axis(source="B"), Axis(source="A", seek=Seek(parent={"N": -2.0, "S": 0.5}))]
    cells = np.array([3, 4, 5, 7])
    bias = gradients._parent_bias(ctx, 1, cells, axes)
    # root values -2 N + S/2: 1.0, -1.5, -4.0 at cells 0-2 and -3.5 at cell 6; cell 3
    # touches 0, 1 and 6, cell 4 touches 2, cell 5 touches 6; cell 7 none: the lowest mean
    np.testing.assert_allclose(bias, [[0, -4 / 3], [0, -4.0], [0, -3.5], [0, -4.0]],
                               rtol=1e-15)
    apart = gradients._parent_bias(ctx, 1, cells[3:], axes)  # cell 7 alone: no root link
    np.testing.assert_array_equal(apart, [[0, 0]])


class Observer:
    """Records every step's gradient columns before and after the signals stage, with
    the positions and links the stage saw."""

    def __init__(self, names):
        self.names = names
        self.steps = []

    def _columns(self, ctx):
        return {n: ctx.column(n).copy() for n in self.names}

    @morphogen.hookimpl
    def on_stage_end(self, ctx, stage):
        if stage == "neighbours":
            self.before = self._columns(ctx)
        elif stage == "signals":
            self.steps.append((self.before, self._columns(ctx), ctx.positions.copy(),
                               ctx.links.copy()))


LETTERS = ["W", "E", "N", "S", "F", "B"]


def _grown(compiled, monkeypatch, **gradient):
    """A 27-cell tissue's 6 steps, on the numpy or the compiled path, observed."""
    from morphogen import kernels
    from morphogen.testing import small_genome

    monkeypatch.setattr(kernels, "enabled", lambda n: compiled)
    genome = small_genome(3, n_cells=27, behaviours={"gradients": {"compute": "always",
                                                                   **gradient}})
    genome["development"]["limits"]["max_steps"] = 6
    names = [*LETTERS, *(f"source:{a}" for a in LETTERS), "stopped"]
    observer = Observer(names)
    morphogen.develop(genome, seed=0, plugins=[observer])
    return observer.steps


def _expected(before, positions, links, params):
    """The step counter_step gives on the links of the picture (contacts: no longer than
    r_0 = 1.15, the tissue's)."""
    v = positions[links[:, 1]] - positions[links[:, 0]]
    touching = np.einsum("ij,ij->i", v, v) <= 1.15 ** 2
    base = region_base(Graph(links), 0, np.ones(len(positions), bool))
    region = base.region(touching[base.entry_link] if params.links == "contact" else None)
    g_in = np.stack([before[a] for a in LETTERS], axis=1)
    src_in = np.stack([before[f"source:{a}"] for a in LETTERS], axis=1)
    stop_in = before["stopped"] if params.g_max is not None else None
    axes = gradients.default_axes(3)
    return counter_step(region, g_in, src_in, stop_in, axes, LETTERS, params)


@pytest.mark.parametrize("gradient", [
    {"hops_per_step": 1, "source_hops_per_step": 1, "g_max": 2},
    {"hops_per_step": "full", "source_hops_per_step": 2, "links": "all", "g_max": 3,
     "quorum": "reversible", "equator_weight": 0.5},
])
@pytest.mark.parametrize("compiled", [False, True])
def test_each_step_of_a_development_is_the_counter_step_of_its_contacts(
        compiled, gradient, monkeypatch):
    """Either path's step of the columns is counter_step's on the region of the links in
    contact at that step's positions."""
    from morphogen import kernels

    if compiled and not kernels.exact_available():
        pytest.skip("numba not installed")
    params = GradientParams(**gradient)
    steps = _grown(compiled, monkeypatch, **gradient)
    assert len(steps) == 6
    moved = stopped = 0
    for k, (before, after, positions, links) in enumerate(steps):
        g, sources, stop = _expected(before, positions, links, params)
        for a, letter in enumerate(LETTERS):
            np.testing.assert_array_equal(after[letter], g[:, a], err_msg=f"{letter} {k}")
            np.testing.assert_array_equal(after[f"source:{letter}"], sources[:, a])
        np.testing.assert_array_equal(after["stopped"], stop)
        moved += sum(not np.array_equal(after[f"source:{a}"], before[f"source:{a}"])
                     for a in LETTERS)
        stopped += int(stop.sum())
    assert moved and stopped and 0 < steps[-1][1]["W"].max()


def test_contacts_are_the_links_no_longer_than_the_mean_r_0_on_either_path(monkeypatch):
    from morphogen import kernels
    from morphogen.neighbors import LinkGraph

    # cells 0, 1 of module 0 (r_0 1), cells 2, 3 of module 1 (r_0 2): mean 1.5 between
    x = np.array([[0, 0, 0], [1, 0, 0], [2.5, 0, 0], [4.5, 0, 0], [2.6, 0, 0]], float)
    links = np.array([(0, 1), (0, 4), (1, 2), (2, 3), (3, 4)], dtype=np.int64)
    module = np.array([0, 0, 1, 1, 0], np.int16)
    paths = [False, True] if kernels.exact_available() else [False]
    for compiled in paths:
        monkeypatch.setattr(kernels, "enabled", lambda n, on=compiled: on)
        ctx = SimpleNamespace(graph=LinkGraph(links, 5, x.copy()), step=4, positions=x,
                              module=module, memo={}, sa={"r_0": np.array([1.0, 2.0])})
        touching = gradients._contacts(ctx)
        # lengths 1 (r_0 1), 2.6 (1), 1.5 (1.5), 2 (2), 1.9 (1.5): equal lengths touch
        np.testing.assert_array_equal(touching, [1, 0, 1, 1, 0], err_msg=str(compiled))
        assert touching.dtype == bool
        ctx.positions = x * 0.3  # the same step: its contacts are kept
        assert gradients._contacts(ctx) is touching
        ctx.step = 5  # the next: measured again, every link shorter than its r_0
        ctx.graph._measured = None
        np.testing.assert_array_equal(gradients._contacts(ctx), [1, 1, 1, 1, 1])
        assert ctx.graph.memo("gradients")["contacts"][0] == 5


def test_r_0_squared_is_per_link_with_several_modules_and_memoised():
    ctx = SimpleNamespace(graph=Graph(LINKS), module=np.array([0, 0, 1, 1, 1, 0, 1]),
                          memo={}, sa={"r_0": np.array([1.0, 2.0])})
    # links (0,1) (0,5) (1,2) (2,3) (3,6) (4,5): r_0 1, 1, 1.5, 2, 2, 1.5
    squares = gradients._r_0_squared(ctx)
    np.testing.assert_array_equal(squares, [1, 1, 2.25, 4, 4, 2.25])
    assert gradients._r_0_squared(ctx) is squares
    np.testing.assert_array_equal(ctx.memo["r_0 table"], [[1, 1.5], [1.5, 2]])
    ctx.module = np.zeros(7, int)
    np.testing.assert_array_equal(gradients._r_0_squared(ctx), 1.0)
    one = SimpleNamespace(graph=Graph(LINKS), module=np.zeros(7, int), memo={},
                          sa={"r_0": np.array([1.5])})
    assert gradients._r_0_squared(one) == 2.25


def test_regions_are_memoised_per_cells_and_kept_links_on_either_path(monkeypatch):
    from morphogen import kernels
    from morphogen.neighbors import LinkGraph

    x = np.arange(7, dtype=float)[:, None] * np.array([[1.0, 0, 0]])
    paths = [False, True] if kernels.exact_available() else [False]
    for compiled in paths:
        monkeypatch.setattr(kernels, "enabled", lambda n, on=compiled: on)
        graph = LinkGraph(LINKS, 7, x.copy())
        contacts = {"now": np.array([True, True, False, True, True, True])}
        monkeypatch.setattr(gradients, "_contacts", lambda ctx, now=contacts: now["now"])
        ctx = SimpleNamespace(graph=graph, module=np.array([0, 0, 0, 0, 0, 1, 1]))
        every = gradients.region_graph(ctx, 0)
        np.testing.assert_array_equal(every.indices, [1, 0, 2, 1, 3, 2])
        np.testing.assert_array_equal(every.outside, [1, 0, 0, 1, 1])
        contact = gradients.region_graph(ctx, 0, contact=True)  # without the link (1, 2)
        np.testing.assert_array_equal(contact.indptr, [0, 1, 2, 3, 4, 4])
        assert contact.component[1] != contact.component[2]
        assert gradients.region_graph(ctx, 0, contact=True) is contact
        assert gradients.region_graph(ctx, 0) is every
        ctx.module = np.array([0, 0, 0, 0, 1, 1, 1])
        fewer = gradients.region_graph(ctx, 0, contact=True)
        np.testing.assert_array_equal(fewer.cells, [0, 1, 2, 3])
        contacts["now"] = np.array([True, True, False, False, True, True])  # nor (2, 3)
        cut = gradients.region_graph(ctx, 0, contact=True)
        np.testing.assert_array_equal(cut.indices, [1, 0])
        module1 = gradients.region_graph(ctx, 1, contact=True)
        np.testing.assert_array_equal(module1.cells, [4, 5, 6])
        assert gradients.region_graph(ctx, 0, contact=True) is cut


def test_the_compiled_rule_reads_the_module_parameters():
    params = GradientParams(hops_per_step="full", source_hops_per_step=2, equator_weight=0.5,
                            g_max=4, quorum="reversible")
    rule = gradients.module_rule(params, AXES, ["A", "B"], move_sources=True)
    plan = gradients._score_plan(AXES, ("A", "B"))
    assert rule[:2] == (-1, 2) and rule[6:] == (0.5, 4, True)
    assert all(r is p for r, p in zip(rule[2:6], plan, strict=True))
    held = gradients.module_rule(GradientParams(hops_per_step=3), AXES, ["A", "B"], False)
    assert held[:2] == (3, 0) and held[6:] == (1.0, -1, False)


def test_gradients_are_needed_by_a_reader_only():
    from morphogen.testing import small_genome

    def genome(gradient, **extra):
        data = small_genome(3, behaviours={"gradients": gradient, **extra})
        return morphogen.load_genome(data)

    assert not gradients.needed(genome({}), "tissue")
    assert gradients.needed(genome({}), "tissue", recording=True)
    assert gradients.needed(genome({"compute": "always"}), "tissue")
    assert gradients.needed(genome({"g_max": 4}), "tissue")
    assert not gradients.needed(morphogen.load_genome(small_genome(3)), "tissue")


def _genome(modules, dimensions=3):
    """What needed, axes_of and axis_name read of a genome: modules in order, each with
    its behaviours and division."""
    return SimpleNamespace(dimensions=dimensions, modules=modules,
                           module_names=tuple(modules))


def _module(gradients=None, column=None):
    """A module's behaviours without a ``grn`` block (a registry without the GRN)."""
    return SimpleNamespace(behaviours=SimpleNamespace(gradients=gradients),
                           division=SimpleNamespace(column=column))


def test_a_reader_of_the_counters_needs_them_a_module_of_its_own_names_them():
    own = GradientParams(axes=[Axis(source="X")])
    genome = _genome({"body": _module(GradientParams()), "limb": _module(own),
                      "tail": _module()})
    assert [a.source for a in gradients.axes_of(genome, "body")] == LETTERS
    assert gradients.axes_of(genome, "limb") is own.axes and gradients.axes_of(genome, "tail") == []
    assert gradients.axis_name(genome, "body", "W") == "W"
    assert gradients.axis_name(genome, "limb", "X") == "limb.X"
    assert not gradients.needed(genome, "limb") and not gradients.needed(genome, "tail")
    genome.modules["limb"].behaviours.grn = object()
    assert gradients.needed(genome, "limb")
    del genome.modules["limb"].behaviours.grn
    genome.modules["tail"].division.column = "limb.X"  # a division field reads limb's X
    assert gradients.needed(genome, "limb") and not gradients.needed(genome, "body")
    genome.modules["tail"].division.column = "X"  # the root's name for it: not limb's
    assert not gradients.needed(genome, "limb")


def _junction(triggered=None, freeze="triggered", g_max=None):
    """A sub-module (cells 0-4, axes A far from B with a pull to the root's N, and B) on
    the links (0,1) (0,5) (1,2) (2,3) (2,6) (3,4); root cells 5 and 6 hold N = 3 and 0.
    Both sources start on cell 1."""
    from morphogen.neighbors import LinkGraph

    links = np.array([(0, 1), (0, 5), (1, 2), (2, 3), (2, 6), (3, 4)], dtype=np.int64)
    module = np.array([1, 1, 1, 1, 1, 0, 0], np.int16)
    columns = {"N": np.array([-1] * 5 + [3, 0], np.int32), "stopped": np.zeros(7, bool)}
    for name in ("limb.A", "limb.B"):
        columns[name] = np.full(7, -1, np.int32)
        columns[f"source:{name}"] = np.zeros(7, bool)
        columns[f"source:{name}"][1] = True
    if triggered is not None:
        columns["triggered"] = np.array([*triggered, False, False])
    ctx = SimpleNamespace(graph=LinkGraph(links, 7, np.zeros((7, 3))), module=module,
                          links=links, n_cells=7, column=columns.__getitem__,
                          has_column=columns.__contains__, memo={},
                          genome=SimpleNamespace(module_names=("body", "limb")))
    axes = [Axis(source="A", seek=Seek(far_from=["B"], parent={"N": -2.0})),
            Axis(source="B")]
    params = GradientParams(axes=axes, links="all", freeze_sources=freeze, g_max=g_max)
    return ctx, columns, axes, params


@pytest.mark.parametrize("case", ["moves", "held", "one untriggered", "never held"])
def test_the_compiled_step_reads_the_parent_pull_and_the_trigger(case, monkeypatch):
    """One compiled step of _junction: A's source hops to the neighbour of higher
    g_B + bias (cell 2, next to the root's N = 0, rather than cell 0, next to N = 3: a
    tie without the bias), unless every region cell has triggered."""
    from morphogen import kernels

    if not kernels.exact_available():
        pytest.skip("numba not installed")
    monkeypatch.setattr(kernels, "enabled", lambda n: True)
    triggered = {"moves": None, "held": [True] * 5, "one untriggered": [True] * 4 + [False],
                 "never held": [True] * 5}[case]
    ctx, columns, axes, params = _junction(triggered, "never" if case == "never held"
                                           else "triggered")
    names = ["limb.A", "limb.B"]
    gradients._compiled_signals(ctx, 1, params, axes, names, ["A", "B"],
                                [f"source:{n}" for n in names])
    a_source = 1 if case == "held" else 2
    np.testing.assert_array_equal(np.flatnonzero(columns["source:limb.A"]), [a_source])
    np.testing.assert_array_equal(np.flatnonzero(columns["source:limb.B"]), [1])
    np.testing.assert_array_equal(columns["limb.B"], [1, 0, 1, -1, -1, -1, -1])
    assert not columns["stopped"].any()  # no g_max: no stops
    ctx, columns, axes, params = _junction(g_max=1)
    gradients._compiled_signals(ctx, 1, params, axes, names, ["A", "B"],
                                [f"source:{n}" for n in names])
    np.testing.assert_array_equal(columns["stopped"], [1, 0, 1, 0, 0, 0, 0])
