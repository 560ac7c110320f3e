"""Hip-spanning muscle (``structure.reach``): root flesh near a limb's muscle joins its group."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from morphogen.plugins import structure
from morphogen.plugins.structure import BONE, FLESH, MUSCLE, spread_muscle

from morphogen.genome import load_genome

QUADRUPED = Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml"


def test_spread_muscle_takes_root_flesh_within_reach_and_the_nearest_group():
    # a chain 0-1-2-3-4-5-6: muscle of group 0 at cell 0 (limb), group 1 at cell 6 (limb);
    # cells 1-5 in the root, cell 3 bone (crossed, not turned)
    links = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 6]])
    module = np.array([1, 0, 0, 0, 0, 0, 2])
    tissue = np.array([MUSCLE, FLESH, FLESH, BONE, FLESH, FLESH, MUSCLE], np.int8)
    group = np.array([0, -1, -1, -1, -1, -1, 1])
    x = np.c_[np.arange(7.0), np.zeros(7)]
    legs = np.array([0, 1])
    sides, ahead = np.array([0, 0]), np.array([1.0, 0.0])
    t, g = spread_muscle(links, module, tissue, group, np.array([2, 1]), x, legs, sides, ahead)
    assert t.tolist() == [MUSCLE, MUSCLE, MUSCLE, BONE, FLESH, MUSCLE, MUSCLE]
    assert g.tolist() == [0, 0, 0, -1, -1, 1, 1]
    t, g = spread_muscle(links, module, tissue, group, np.array([4, 1]), x, legs, sides,
                         ahead)
    assert t.tolist() == [MUSCLE, MUSCLE, MUSCLE, BONE, MUSCLE, MUSCLE, MUSCLE]
    assert g.tolist() == [0, 0, 0, -1, 0, 1, 1]
    assert tissue[1] == FLESH and group[1] == -1  # the inputs are left alone
    t0, g0 = spread_muscle(links, module, tissue, group, np.array([0, 0]), x, legs, sides,
                           ahead)
    assert (t0 == tissue).all() and (g0 == group).all()


def test_spread_muscle_extends_each_side_of_a_leg_as_its_own_group():
    # a leg of two groups (0 front at x = +1, 1 back at x = -1) under a root row
    x = np.array([[1.0, 0], [-1.0, 0], [2.0, 1], [0.9, 1], [-0.9, 1], [-2.0, 1]])
    links = np.array([[0, 3], [1, 4], [2, 3], [3, 4], [4, 5]])
    module = np.array([1, 1, 0, 0, 0, 0])
    tissue = np.array([MUSCLE, MUSCLE, FLESH, FLESH, FLESH, FLESH], np.int8)
    group = np.array([0, 1, -1, -1, -1, -1])
    _, g = spread_muscle(links, module, tissue, group, np.array([2, 2]), x, np.array([0, 0]),
                         np.array([0, 1]), np.array([1.0, 0.0]))
    assert g.tolist() == [0, 1, 0, 0, 1, 1]


def test_spread_muscle_leaves_limb_flesh_alone():
    links = np.array([[0, 1], [1, 2]])
    module = np.array([1, 1, 0])
    tissue = np.array([MUSCLE, FLESH, FLESH], np.int8)
    t, _ = spread_muscle(links, module, tissue, np.array([0, -1, -1]), np.array([3]),
                         np.zeros((3, 2)), np.array([0]), np.array([0]), np.ones(2))
    assert t.tolist() == [MUSCLE, FLESH, FLESH]  # reached only through limb flesh: not


@pytest.fixture(scope="module")
def seed0(quadruped0):
    return quadruped0


def test_reach_grows_each_leg_s_muscle_into_the_body(seed0):
    """The shipped quadruped (reach 2) against the same embryo with reach 0."""
    t = seed0.columns["tissue"].copy()
    g = seed0.columns["muscle_group"].copy()
    data = yaml.safe_load(QUADRUPED.read_text())
    for limb in ("short_limb", "long_limb"):
        data["modules"][limb]["behaviours"]["structure"]["reach"] = 0
    genome = seed0.genome
    try:
        seed0.genome = load_genome(data)
        structure.on_finish(None, seed0)
        before_t = seed0.columns["tissue"].copy()
        before_g = seed0.columns["muscle_group"].copy()
    finally:
        seed0.genome = genome
        structure.on_finish(None, seed0)
    assert (seed0.columns["tissue"] == t).all()  # a function of the genome: back as shipped
    assert (seed0.columns["muscle_group"] == g).all()
    new = (t == MUSCLE) & (before_t != MUSCLE)
    assert new.sum() > (before_t == MUSCLE).sum()  # more than doubles the muscle
    assert (before_t[new] == FLESH).all() and (seed0.module[new] == 0).all()
    assert (g[new] >= 0).all() and (g[~new] == before_g[~new]).all()
    assert len(np.unique(g[new])) == len(seed0.structure["muscle_groups"])  # every group
    sides = np.array([name[-1] for name in seed0.structure["muscle_groups"]])
    x_ahead = seed0.positions @ (seed0.positions[seed0.columns["source:F"]].mean(axis=0)
                                 - seed0.positions[seed0.columns["source:B"]].mean(axis=0))
    names = seed0.structure["muscle_groups"]
    paired = [leg for leg in {n[:-2] for n in names} if {f"{leg}.F", f"{leg}.B"} <= set(names)]
    assert len(paired) >= 3  # seed 0: one leg's muscle lies all on its front side
    for leg in paired:
        front, back = (names.index(f"{leg}.{s}") for s in "FB")
        assert x_ahead[new & (g == front)].mean() > x_ahead[new & (g == back)].mean()
    assert set(sides) == {"F", "B"}


def test_muscle_cells_gives_every_leg_two_groups_of_one_size(seed0):
    """``structure.muscle_cells``: each leg the same muscle, cut in two equal sides."""
    t = seed0.columns["tissue"].copy()
    g = seed0.columns["muscle_group"].copy()
    shipped = dict(seed0.structure)
    data = yaml.safe_load(QUADRUPED.read_text())
    for limb in ("short_limb", "long_limb"):
        data["modules"][limb]["behaviours"]["structure"]["muscle_cells"] = 20
    genome = seed0.genome
    try:
        seed0.genome = load_genome(data)
        structure.on_finish(None, seed0)
        mt = seed0.columns["tissue"].copy()
        mg = seed0.columns["muscle_group"].copy()
        names = list(seed0.structure["muscle_groups"])
        made_in = list(seed0.structure["group_modules"])
        schedules = structure.gait_schedules(seed0.genome, seed0)
        own = list(seed0.structure["schedules"])
    finally:
        seed0.genome = genome
        structure.on_finish(None, seed0)
    assert (seed0.columns["tissue"] == t).all() and (seed0.columns["muscle_group"] == g).all()
    assert seed0.structure == shipped and "group_modules" not in seed0.structure
    legs = sorted({n[:-2] for n in names})
    assert len(legs) == 4 and sorted(names) == sorted(f"{leg}.{s}" for leg in legs for s in "FB")
    counts = np.bincount(mg[mg >= 0], minlength=len(names))
    assert (counts == 10).all()  # 20 a leg, 10 a side, on every leg
    assert ((mt == MUSCLE) == (mg >= 0)).all()
    assert set(made_in) == {1, 2} and schedules == own  # each group keeps its limb's gait
    x_ahead = seed0.positions @ (seed0.positions[seed0.columns["source:F"]].mean(axis=0)
                                 - seed0.positions[seed0.columns["source:B"]].mean(axis=0))
    for leg in legs:
        front, back = (names.index(f"{leg}.{s}") for s in "FB")
        assert x_ahead[mg == front].mean() > x_ahead[mg == back].mean()
