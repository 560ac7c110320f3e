"""morphogen.expect's kinds on embryos small enough to measure by hand.

Each value below is worked out from the cells' places, not read from a run: the
tests pin what each kind measures (the bounds, the pieces, their order, the
angles), so that a changed comparison or index in expect.py fails one of them
(``make mutants``, docs/reliability.md).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from pydantic import ValidationError

from morphogen.errors import PluginError
from morphogen.expect import (
    EMBRYO_KINDS,
    CellsCheck,
    CheckBase,
    CheckReport,
    ExpectationKind,
    FractionCheck,
    Outcome,
    PiecesCheck,
    SymmetricPiecesCheck,
    TypesCheck,
    elongation,
    expect_model,
    mean_angle_to,
    module_pieces,
    piece_headings,
    within,
)

KINDS = {k.name: k for k in EMBRYO_KINDS}


def embryo(positions, module, links, module_names, type_names=("t",), cell_type=None):
    """The fields of an embryo that the kinds read."""
    x = np.asarray(positions, dtype=np.float64)
    return SimpleNamespace(
        positions=x, n_cells=len(x), module=np.asarray(module, dtype=np.int64),
        links=np.asarray(links, dtype=np.int64).reshape(-1, 2),
        module_names=list(module_names), type_names=list(type_names),
        cell_type=np.zeros(len(x), np.int64) if cell_type is None
        else np.asarray(cell_type, dtype=np.int64))


@pytest.fixture
def limbs():
    """13 cells in the plane: a body square (cells 0-3, centre (0.5, 0.5)); a limb
    piece B of 3 cells going -x from the body (4-6) and a limb piece A of 5 cells
    going +x (7-11), both of module ``limb``; one ``arm`` cell (12) linked to A's tip.
    Types: body cells ``body.W`` (0), limb cells ``limb.S`` (2), the arm ``arm.S`` (3);
    type 1 (``body.F``) has no cell."""
    x = [(0, 0), (1, 0), (0, 1), (1, 1),
         (-1, .5), (-2, .5), (-3, .5),
         (2, .5), (3, .5), (4, .5), (5, .5), (6, .5),
         (7, .5)]
    module = [0] * 4 + [1] * 8 + [2]
    links = [(0, 1), (0, 2), (1, 3), (2, 3), (0, 4), (4, 5), (5, 6), (1, 7), (7, 8), (8, 9),
             (9, 10), (10, 11), (11, 12)]
    cell_type = [0] * 4 + [2] * 8 + [3]
    return embryo(x, module, links, ["body", "limb", "arm"],
                  ["body.W", "body.F", "limb.S", "arm.S"], cell_type)


def check(kind: str, **fields):
    return KINDS[kind].params.model_validate({"kind": kind, **fields})


def run(e, kind: str, **fields) -> Outcome:
    return KINDS[kind].check(e, check(kind, **fields))


def test_within_includes_both_bounds_and_either_may_be_missing():
    assert within(1.0, 1.0, 2.0) and within(2.0, 1.0, 2.0)
    assert not within(0.999, 1.0, None) and not within(2.001, None, 2.0)
    assert within(-5.0, None, None) and within(7.0, 1.0, None) and within(-7.0, None, 1.0)


def test_a_check_is_labelled_by_its_name_or_its_kind_and_fields():
    assert check("cells", min=3, name="enough").label() == "enough"
    assert check("cells", min=3, max=9, quorum=0.5).label() == "cells(min=3.0, max=9.0)"
    assert check("types", pattern="b*").label() == "types(pattern=b*, at_least=1)"
    # fields left unset are not listed; an empty name is no name
    assert check("cells", min=3).label() == "cells(min=3.0)"
    assert check("cells", max=2, name="").label() == "cells(max=2.0)"
    assert CheckBase().label() == "?()"


def test_range_checks_need_a_bound_in_order():
    with pytest.raises(ValidationError, match="give min, max or both"):
        CellsCheck(kind="cells")
    with pytest.raises(ValidationError, match=r"min 5\.0 is above max 4\.0"):
        CellsCheck(kind="cells", min=5, max=4)
    assert CellsCheck(kind="cells", min=4, max=4).max == 4


def test_cells_count_the_cells_of_the_embryo_or_of_a_module(limbs):
    assert run(limbs, "cells", min=13, max=13) == Outcome(13, True, "cells")
    assert not run(limbs, "cells", min=14).passed and not run(limbs, "cells", max=12).passed
    assert run(limbs, "cells", module="limb", min=8, max=8) == Outcome(
        8, True, "cells of limb")
    assert not run(limbs, "cells", module="arm", min=2).passed
    assert not run(limbs, "cells", module="limb", max=7).passed
    with pytest.raises(ValueError, match=r"module 'tail' is not one of the genome's "
                       r"\(body, limb, arm\)"):
        run(limbs, "cells", module="tail", min=1)


def test_types_counts_the_matching_types_that_have_cells(limbs):
    # body.W has cells, body.F none: one type of body.* is present
    assert run(limbs, "types", pattern="body.*") == Outcome(1, True, "types matching body.*")
    assert not run(limbs, "types", pattern="body.*", at_least=2).passed
    assert run(limbs, "types", pattern="*.S", at_least=2) == Outcome(
        2, True, "types matching *.S")
    # the pattern is case-sensitive and matches whole names
    assert run(limbs, "types", pattern="BODY.*").value == 0
    assert run(limbs, "types", pattern="limb").value == 0


def test_fraction_is_the_share_of_matching_cells_among_a_module_or_all(limbs):
    share = run(limbs, "fraction", pattern="*.S", min=0.6, max=0.7)
    assert share == Outcome(pytest.approx(9 / 13), True, "fraction of *.S")
    assert not run(limbs, "fraction", pattern="*.S", max=0.69).passed
    assert not run(limbs, "fraction", pattern="*.S", min=0.7).passed
    assert run(limbs, "fraction", pattern="limb.*", module="limb", min=1.0).value == 1.0
    assert run(limbs, "fraction", pattern="arm.*", module="limb", max=0.0).passed
    empty = embryo(limbs.positions, [0] * 13, limbs.links, ["body", "limb", "arm"])
    assert run(empty, "fraction", pattern="*", module="limb", min=0) == Outcome(
        0.0, False, "no cells in limb")


def test_pieces_are_connected_within_one_module_and_largest_first(limbs):
    got = module_pieces(limbs, ["limb", "arm"])
    assert [p.tolist() for p in got] == [[7, 8, 9, 10, 11], [4, 5, 6], [12]]
    assert [p.tolist() for p in module_pieces(limbs, ["limb", "arm"], min_cells=3)] == [
        [7, 8, 9, 10, 11], [4, 5, 6]]
    assert [p.tolist() for p in module_pieces(limbs, ["limb"], 4)] == [[7, 8, 9, 10, 11]]
    assert [p.tolist() for p in module_pieces(limbs, ["body"])] == [[0, 1, 2, 3]]
    assert run(limbs, "pieces", modules=["limb"], count=2) == Outcome(2, True, "pieces")
    assert not run(limbs, "pieces", modules=["limb", "arm"], count=2).passed
    assert run(limbs, "pieces", modules=["limb", "arm"], count=2, min_cells=2).passed


def test_elongation_is_the_root_of_the_two_largest_variances():
    assert elongation(np.zeros((1, 3))) == 1.0
    assert elongation(np.array([[0.0, 0.0], [1.0, 0.0]])) == math.inf
    assert elongation(np.array([[2.0, 1.0], [2.0, 1.0]])) == math.inf  # one place, twice
    # variances 18/5, 8/5 and 2/5 along x, y and z
    cross = np.array([(3, 0, 0), (-3, 0, 0), (0, 2, 0), (0, -2, 0), (0, 0, 1), (0, 0, -1)],
                     dtype=np.float64)
    assert elongation(cross) == pytest.approx(1.5)
    assert elongation(cross[:, [1, 0, 2]]) == pytest.approx(1.5)


def test_pieces_elongation_is_that_of_the_least_elongated_piece():
    # a 4 x 2 ladder (variances 10/7 and 2/7: elongation sqrt 5) and a 2 x 2 square (1)
    ladder = [(x, y) for y in (0, 1) for x in (0, 1, 2, 3)]
    square = [(10, 0), (11, 0), (10, 1), (11, 1)]
    links = [(i, i + 1) for i in (0, 1, 2, 4, 5, 6)] + [(i, i + 4) for i in range(4)]
    links += [(8, 9), (10, 11), (8, 10), (9, 11)]
    e = embryo(ladder + square, [0] * 12, links, ["body"])
    assert elongation(e.positions[:8]) == pytest.approx(math.sqrt(5))
    least = run(e, "pieces", modules=["body"], count=2, min_elongation=1.0)
    assert least == Outcome(2, True, "pieces (least elongation 1.00)")
    assert not run(e, "pieces", modules=["body"], count=2, min_elongation=1.01).passed
    assert not run(e, "pieces", modules=["body"], count=3, min_elongation=1.0).passed
    one = run(e, "pieces", modules=["body"], count=1, min_cells=5, min_elongation=2.2)
    assert one == Outcome(1, True, "pieces (least elongation 2.24)")


def test_symmetric_pieces_compare_the_largest_with_the_smallest(limbs):
    assert run(limbs, "symmetric_pieces", modules=["limb"], max_ratio=5 / 3) == Outcome(
        5 / 3, True, "largest / smallest piece")
    assert not run(limbs, "symmetric_pieces", modules=["limb"], max_ratio=1.66).passed
    # the arm's single cell is the smallest piece unless min_cells leaves it out
    assert run(limbs, "symmetric_pieces", modules=["limb", "arm"], max_ratio=5).value == 5
    assert run(limbs, "symmetric_pieces", modules=["limb", "arm"], min_cells=2).value == 5 / 3
    alone = run(limbs, "symmetric_pieces", modules=["limb"], min_cells=4)
    assert math.isnan(alone.value) and alone.passed is False
    assert alone.detail == "1 piece(s): nothing to compare"
    assert run(limbs, "symmetric_pieces", modules=["body", "arm"]).value == 4


def test_headings_go_from_the_three_cells_nearest_the_body_to_the_farthest(limbs):
    (base_a, head_a), (base_b, head_b) = piece_headings(limbs, ["limb"])
    np.testing.assert_allclose(base_a, [3.0, 0.5])  # mean of (2, 3, 4) at y = 0.5
    np.testing.assert_allclose(head_a, [1.0, 0.0])
    np.testing.assert_allclose(base_b, [-2.0, 0.5])
    np.testing.assert_allclose(head_b, [-1.0, 0.0])
    assert len(piece_headings(limbs, ["limb"], min_cells=4)) == 1
    # a limb bent upwards at its tip: the heading is the unit vector base -> tip
    bent = limbs.positions.copy()
    bent[11] = (6.0, 4.5)
    (base, heading), _ = piece_headings(SimpleNamespace(**{**vars(limbs), "positions": bent}),
                                         ["limb"])
    np.testing.assert_allclose(base, [3.0, 0.5])
    np.testing.assert_allclose(heading, [0.6, 0.8])


@pytest.fixture
def away():
    """A body square centred at (10, 20) (module 0), a limb of 8 cells going +x from it
    (11 to 18 at y = 20) and one of 3 going -y (10 at y = 18.5, 17.5, 16.5), module
    ``limb``, and one ``arm`` cell at (30, 30): the body is far from the origin and from
    the limbs' own centre."""
    x = [(9.5, 19.5), (10.5, 19.5), (9.5, 20.5), (10.5, 20.5)]
    x += [(float(i), 20.0) for i in range(11, 19)] + [(10.0, 18.5), (10.0, 17.5), (10.0, 16.5)]
    x += [(30.0, 30.0)]
    links = [(0, 1), (0, 2), (1, 3), (2, 3)] + [(i, i + 1) for i in range(4, 11)]
    links += [(12, 13), (13, 14)]
    return embryo(x, [0] * 4 + [1] * 11 + [2], links, ["body", "limb", "arm"])


def test_headings_are_measured_from_the_body_centre(away):
    (base_a, head_a), (base_b, head_b) = piece_headings(away, ["limb"])
    np.testing.assert_allclose(base_a, [12.0, 20.0])  # cells 11, 12, 13 are nearest
    np.testing.assert_allclose(head_a, [1.0, 0.0])
    np.testing.assert_allclose(base_b, [10.0, 17.5])
    np.testing.assert_allclose(head_b, [0.0, -1.0])
    with np.errstate(invalid="ignore"):  # a piece of one cell points nowhere
        assert len(piece_headings(away, ["limb", "arm"])) == 3
    assert len(piece_headings(away, ["limb", "arm"], min_cells=2)) == 2


def test_an_angle_at_the_end_of_the_cosine_range_is_0_or_180_degrees():
    # (h @ to) / |to| rounds to 1 + 2^-52 for these: the cosine is clipped to [-1, 1]
    v = np.array([-2.3, -0.2])
    assert mean_angle_to([(np.zeros(2), v / np.linalg.norm(v))], 3 * v) == 0.0
    w = np.array([-0.5, -0.3])
    assert mean_angle_to([(np.zeros(2), w / np.linalg.norm(w))], -3 * w) == 180.0


def test_the_mean_angle_to_a_point_is_in_degrees_per_limb(limbs):
    headings = piece_headings(limbs, ["limb"])
    # A points +x from (3, .5): (3, 3.5) is 90 degrees off; B points -x from (-2, .5)
    b_angle = math.degrees(math.acos(-5 / math.sqrt(34)))
    assert mean_angle_to(headings, (3, 3.5)) == pytest.approx((90 + b_angle) / 2)
    assert mean_angle_to(headings[:1], [10, 0.5]) == pytest.approx(0.0)
    assert mean_angle_to(headings[1:], [10, 0.5]) == pytest.approx(180.0)


def test_seeds_are_a_count_or_a_list_of_distinct_seeds():
    model = expect_model(EMBRYO_KINDS)
    cells = [{"kind": "cells", "min": 1}]
    assert model.model_validate({"checks": cells}).seed_list() == list(range(8))
    assert model.model_validate({"seeds": 3, "checks": cells}).seed_list() == [0, 1, 2]
    assert model.model_validate({"seeds": [4, 2], "checks": cells}).seed_list() == [4, 2]
    for bad in (0, [], [-1], [1, 1]):
        with pytest.raises(ValidationError, match="seeds"):
            model.model_validate({"seeds": bad, "checks": cells})


def test_the_expect_model_takes_each_kind_by_its_name():
    model = expect_model(EMBRYO_KINDS)
    block = model.model_validate({"checks": [{"kind": "types", "pattern": "a"},
                                             {"kind": "cells", "max": 2}]})
    assert [type(c) for c in block.checks] == [TypesCheck, CellsCheck]
    block = model.model_validate({"checks": [{"kind": "fraction", "pattern": "a", "min": 0.1},
                                             {"kind": "symmetric_pieces", "modules": ["a"]}]})
    assert [type(c) for c in block.checks] == [FractionCheck, SymmetricPiecesCheck]
    assert model.model_json_schema()["title"] == "Expect"
    # a bad field is reported under its check's kind, once (the kind discriminates)
    for kinds in (EMBRYO_KINDS, EMBRYO_KINDS[:2]):
        with pytest.raises(ValidationError) as bad:
            expect_model(kinds).model_validate({"checks": [{"kind": "cells", "min": "x"}]})
        assert [e["loc"] for e in bad.value.errors()] == [("checks", 0, "cells", "min")]
    with pytest.raises(ValidationError) as bad:
        expect_model(EMBRYO_KINDS[:1]).model_validate({"checks": [{"kind": "cells",
                                                                   "min": "x"}]})
    assert [e["loc"] for e in bad.value.errors()] == [("checks", 0, "min")]
    description = model.model_fields["checks"].description
    assert description == ("The checks, each with a kind: cells, types, fraction, pieces, "
                           "symmetric_pieces.")
    with pytest.raises(ValidationError):
        model.model_validate({"checks": []})
    only = expect_model(EMBRYO_KINDS[:1])
    assert type(only.model_validate({"checks": [{"kind": "cells", "min": 1}]}).checks[0]) \
        is CellsCheck
    with pytest.raises(ValidationError):
        only.model_validate({"checks": [{"kind": "types", "pattern": "a"}]})
    twice = (*EMBRYO_KINDS, ExpectationKind("cells", CellsCheck, KINDS["cells"].check),
             ExpectationKind("types", TypesCheck, KINDS["types"].check))
    with pytest.raises(PluginError, match=r"^expectation kind\(s\) declared twice: "
                       r"cells, types$"):
        expect_model(twice)
    assert {FractionCheck, PiecesCheck, SymmetricPiecesCheck} <= {
        k.params for k in EMBRYO_KINDS}


def test_a_report_passes_by_quorum_and_names_its_failing_seeds():
    report = CheckReport("c", "cells", 0.5, {0: Outcome(3, True, "cells"),
                                            2: Outcome(1.5, False, "cells"),
                                            1: Outcome(4, True, "cells")})
    assert (report.seeds, report.passes, report.passed) == (3, 2, True)
    assert report.failing() == {2: "1.5 cells"} and report.worst() == "1.5 cells"
    report.errors[1] = "ValueError: no"
    assert not report.passed
    assert report.failing() == {1: "ValueError: no", 2: "1.5 cells"}
    assert report.worst() == "ValueError: no"
    strict = CheckReport("c", "cells", 1.0, {0: Outcome(3, True), 1: Outcome(2, False)})
    assert not strict.passed and strict.failing() == {1: "2"}
    good = CheckReport("c", "cells", 1.0, {0: Outcome(3, True), 1: Outcome(7.5, True)})
    assert good.worst() == "3 to 7.5"
    assert CheckReport("c", "cells", 1.0, {5: Outcome(4, True)}).worst() == "4"
    assert CheckReport("c", "cells", 1.0).worst() == "-"
