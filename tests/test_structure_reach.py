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


def _genome_with(**fields):
    """The quadruped's genome with these limb structure fields set."""
    data = yaml.safe_load(QUADRUPED.read_text())
    for limb in ("short_limb", "long_limb"):
        data["modules"][limb]["behaviours"]["structure"].update(fields)
    return load_genome(data)


def _finished_with(embryo, **fields):
    """(tissue, muscle group, report) of ``embryo`` compiled under the quadruped's genome
    with these limb structure fields set (the embryo is only read)."""
    found = structure.born_tissues(embryo, _genome_with(**fields))
    return found.tissue, found.muscle_group, dict(found.report)


def _shipped(embryo):
    """(tissue, muscle group, report) of ``embryo`` under its own genome."""
    found = structure.born_tissues(embryo, embryo.genome)
    return found.tissue, found.muscle_group, dict(found.report)


def test_reach_grows_each_leg_s_muscle_into_the_body(seed0):
    """The quadruped's embryo with reach 2 against the same embryo with reach 0 (the
    shipped genome's matched muscle off and its hip joint one cell wide in both)."""
    shipped = _shipped(seed0)
    narrow_hip = [{"path": ["S", "S.tip"], "width": 1, "weights": {"S": 1}, "max": 1}]
    t, g, finished = _finished_with(seed0, muscle_cells=0, reach=2, joint=narrow_hip)
    before_t, before_g, _ = _finished_with(seed0, muscle_cells=0, reach=0, joint=narrow_hip)
    again = _shipped(seed0)
    assert (again[0] == shipped[0]).all()  # a function of the embryo and the genome
    assert (again[1] == shipped[1]).all()
    new = (t == MUSCLE) & (before_t != MUSCLE)
    assert new.sum() >= 10  # the hips gain muscle
    assert (before_t[new] == FLESH).all() and (seed0.module[new] == 0).all()
    assert (g[new] >= 0).all() and (g[~new] == before_g[~new]).all()
    x_ahead = seed0.positions @ (seed0.positions[seed0.columns["source:F"]].mean(axis=0)
                                 - seed0.positions[seed0.columns["source:B"]].mean(axis=0))
    names = finished["muscle_groups"]
    grown = {names[k] for k in np.unique(g[new])}
    paired = [leg for leg in {n[:-2] for n in grown} if {f"{leg}.F", f"{leg}.B"} <= grown]
    assert paired  # a leg whose hip muscle grew on both sides: front ahead of back
    for leg in paired:
        front, back = (names.index(f"{leg}.{s}") for s in "FB")
        assert x_ahead[new & (g == front)].mean() > x_ahead[new & (g == back)].mean()


def test_muscle_cells_gives_every_leg_two_groups_of_one_size(seed0):
    """``structure.muscle_cells``: each leg the same muscle, cut in two equal sides."""
    shipped = _shipped(seed0)[2]
    mt, mg, finished = _finished_with(seed0, muscle_cells=20)
    names = list(finished["muscle_groups"])
    made_in = list(finished["group_modules"])
    own = list(finished["schedules"])
    # the schedules a born embryo is given anew (a search's cached embryos)
    schedules = structure.gait_schedules(_genome_with(muscle_cells=20), names, made_in)
    assert _shipped(seed0)[2] == shipped
    legs = sorted({n[:-2] for n in names})
    assert len(legs) == 4
    counts = np.bincount(mg[mg >= 0], minlength=len(names))
    per_leg = {leg: sum(int(counts[names.index(f"{leg}.{s}")]) for s in "FB"
                        if f"{leg}.{s}" in names) for leg in legs}
    full = [leg for leg in legs if per_leg[leg] == 20]
    assert len(full) >= 2 and all(n <= 20 for n in per_leg.values())
    assert ((mt == MUSCLE) == (mg >= 0)).all()
    assert set(made_in) == {1, 2} and schedules == own  # each group keeps its limb's gait
    x_ahead = seed0.positions @ (seed0.positions[seed0.columns["source:F"]].mean(axis=0)
                                 - seed0.positions[seed0.columns["source:B"]].mean(axis=0))
    for leg in full:  # 20 a leg, 10 a side, the front group ahead of the back one
        front, back = (names.index(f"{leg}.{s}") for s in "FB")
        assert counts[front] == counts[back] == 10
        assert x_ahead[mg == front].mean() > x_ahead[mg == back].mean()


def test_matched_muscle_from_the_socket_reaches_legs_whose_muscle_lies_off_the_body(seed0):
    """On seed 0 a leg's own muscle may lie a joint cell away from the body, so from
    its muscle (muscle_from: muscle) the search finds no root flesh and it keeps a
    few cells; from every leg cell linked to the body (socket) each leg gets its 24."""
    def per_leg(groups: np.ndarray, names: list[str]) -> dict[str, list[int]]:
        counts = np.bincount(groups[groups >= 0], minlength=len(names))
        legs: dict[str, list[int]] = {}
        for k, name in enumerate(names):
            legs.setdefault(name.rpartition(".")[0], []).append(int(counts[k]))
        return legs

    _, g, shipped = _finished_with(seed0, muscle_from="muscle")
    assert min(sum(c) for c in per_leg(g, list(shipped["muscle_groups"])).values()) < 24
    t, g, finished = _finished_with(seed0, muscle_from="socket")
    legs = per_leg(g, list(finished["muscle_groups"]))
    assert len(legs) == 4 and all(c == [12, 12] for c in legs.values()), legs
    assert ((t == MUSCLE) == (g >= 0)).all()


def test_matched_muscle_at_the_hip_is_the_nearest_flesh_split_by_the_body_axis(seed0):
    """muscle_from: hip: each leg's 24 muscle cells are the root flesh nearest its
    hip, its front group ahead of its back group along the body's F-B axis."""
    before = structure.tissues(seed0, seed0.genome)
    t, g, finished = _finished_with(seed0, muscle_from="hip")
    names = list(finished["muscle_groups"])
    legs = sorted({n[:-2] for n in names})
    assert len(legs) == 4
    x_ahead = seed0.positions @ (seed0.positions[seed0.columns["source:F"]].mean(axis=0)
                                 - seed0.positions[seed0.columns["source:B"]].mean(axis=0))
    root_flesh = (seed0.module == 0) & (before == FLESH)
    for leg in legs:
        front, back = (names.index(f"{leg}.{s}") for s in "FB")
        mine = (g == front) | (g == back)
        assert mine.sum() == 24 and (g == front).sum() == (g == back).sum() == 12
        assert not (mine & (seed0.module == 0) & ~root_flesh).any()  # bone stays bone
        assert x_ahead[g == front].min() >= x_ahead[g == back].max() - 1e-9
    assert ((t == MUSCLE) == (g >= 0)).all()
