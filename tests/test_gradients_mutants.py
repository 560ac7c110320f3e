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
    lone = region_base(Graph(LINKS), 2, np.array([True, False, True] + [False] * 4)).region(None)
    np.testing.assert_array_equal(neighbour_min(lone, col(1, 2)), col(U, U))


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


def test_the_seek_plan_indexes_the_rules_padded_with_a_zero_column():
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
    for axes in kept:
        gradients._score_plan(axes, ("A",))
    assert 0 < len(gradients._PLANS) <= 65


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
