"""tools/morphology.py's measures on bodies whose answers are known (no physics run)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from tool_module import load_tool

from morphogen.physics.body import HOOF
from morphogen.physics.legs import find_legs
from morphogen.physics.testing import quadruped

morphology = load_tool("morphology")


def test_signed_margin_inside_outside_and_degenerate() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    assert morphology.signed_margin(np.array([0.5, 0.5]), square) == pytest.approx(0.5)
    assert morphology.signed_margin(np.array([0.5, 0.9]), square) == pytest.approx(0.1)
    assert morphology.signed_margin(np.array([2.0, 0.5]), square) == pytest.approx(-1.0)
    segment = np.array([[0.0, 0.0], [2.0, 0.0]])   # two feet: the COM is never inside
    assert morphology.signed_margin(np.array([1.0, 0.5]), segment) == pytest.approx(-0.5)
    assert morphology.signed_margin(np.array([0.0, 3.0]), segment[:1]) == pytest.approx(-3.0)
    assert morphology.signed_margin(np.array([0.0, 0.0]), np.zeros((0, 2))) == -math.inf


def test_spread_of_equal_and_unequal_values() -> None:
    assert morphology.spread([2.0, 2.0, 2.0]) == {"ratio": 1.0, "cv": 0.0}
    assert morphology.spread([1.0, 3.0])["ratio"] == pytest.approx(3.0)
    assert morphology.spread([0.0, 3.0])["ratio"] == math.inf


def test_legs_of_the_synthetic_quadruped() -> None:
    body = quadruped(splay=0.0)   # upright legs of 3 x 3 x 8 cells under a 12 x 6 x 4 box
    body = replace(body, group_names=tuple(f"leg{g // 2}.{'FB'[g % 2]}" for g in range(8)))
    found = morphology.leg_features(body)
    assert found["legs"] == 4 and found["leg_cells"] == [72] * 4
    # the hip is the top layer's centre (z = 7); the farthest cells are the foot's corners
    assert found["leg_length"] == pytest.approx([math.sqrt(1 + 1 + 49)] * 4)
    assert found["hoof"] == [8] * 4 and found["joint"] == [3] * 4
    assert len(set(found["muscle"])) == 1 and found["muscle"][0] > found["muscle_in_leg"][0] > 0
    # two groups a leg (front, back), every one of them muscle
    assert len(found["group_muscle"]) == 8 and min(found["group_muscle"]) > 0
    assert sum(found["group_muscle"]) == sum(found["muscle"])
    # front groups (x = rod + 1) lie two cells ahead of the back groups (x = rod - 1)
    assert found["fb_gap"] == pytest.approx([2.0] * 4)
    assert sorted(found["fore"]) == [False, False, True, True]


def test_rest_of_the_synthetic_quadruped_on_its_feet() -> None:
    body = quadruped(splay=0.0)
    body.tissue[body.positions[:, 2] == 0] = HOOF   # the foot soles are the hooves
    x = body.positions + np.array([0.0, 0.0, 0.5])   # cells of radius 0.5, soles on the floor
    rest = morphology.rest_features(body, find_legs(body), x, np.full(body.n, 0.5))
    assert rest["legs_down"] == 4 and rest["root_down"] == 0 and rest["hooves_down"] == 36
    # the body is symmetric: its COM is over (5.5, 2.5) of the feet's 12 x 6 hull
    assert rest["com_margin"] == pytest.approx(2.5) and rest["support_area"] == 55.0
    assert rest["hip_height"] == pytest.approx([7.5] * 4)
    assert max(rest["lean_deg"]) < 15.0
    lifted = x.copy()
    lifted[find_legs(body).cell_leg == 0, 2] += 1.0   # one leg off the floor
    rest = morphology.rest_features(body, find_legs(body), lifted, np.full(body.n, 0.5))
    assert rest["legs_down"] == 3 and rest["com_margin"] < 2.5


def test_summary_separates_a_feature_that_decides() -> None:
    rows = [{"distance_m": d, "walks": d >= 1.0, "scalars": {"reach": r, "noise": n}}
            for d, r, n in ((0.2, 1.0, 5.0), (0.5, 2.0, 1.0), (1.2, 3.0, 4.0),
                            (2.0, 4.0, 2.0))]
    by = {f["feature"]: f for f in morphology.summarize(rows)}
    assert by["reach"]["walker_above"] == 1.0 and by["reach"]["spearman"] == pytest.approx(1.0)
    assert by["reach"]["walkers"] == 3.5 and by["reach"]["non_walkers"] == 1.5
    assert by["noise"]["walker_above"] == 0.5
