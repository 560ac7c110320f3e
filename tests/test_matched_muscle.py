"""Matched muscle (``body.<limb>.matched_muscle``): every leg the same muscle, however it grew."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from morphogen.plugins import structure
from morphogen.plugins.structure import FLESH, MUSCLE

from morphogen.genome import load_genome

QUADRUPED = Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml"


@pytest.fixture(scope="module")
def seed0(quadruped0):
    return quadruped0


def _genome_with(**fields):
    """The quadruped's genome with these fields of its limbs' matched muscle set."""
    data = yaml.safe_load(QUADRUPED.read_text())
    for limb in ("short_limb", "long_limb"):
        data["body"][limb] = {**data["body"][limb],
                              "matched_muscle": {**data["body"][limb]["matched_muscle"],
                                                 **fields}}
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


def test_muscle_cells_gives_every_leg_two_groups_of_one_size(seed0):
    """``matched_muscle.cells``: each leg the same muscle, cut in two equal sides."""
    shipped = _shipped(seed0)[2]
    mt, mg, finished = _finished_with(seed0, cells=20)
    names = list(finished["muscle_groups"])
    made_in = list(finished["group_modules"])
    own = list(finished["schedules"])
    # the schedules a born embryo is given anew (a search's cached embryos)
    schedules = structure.gait_schedules(_genome_with(cells=20), names)
    assert _shipped(seed0)[2] == shipped
    legs = sorted({n[:-2] for n in names})
    assert len(legs) == 4
    counts = np.bincount(mg[mg >= 0], minlength=len(names))
    per_leg = {leg: sum(int(counts[names.index(f"{leg}.{s}")]) for s in "FB"
                        if f"{leg}.{s}" in names) for leg in legs}
    full = [leg for leg in legs if per_leg[leg] == 20]
    assert len(full) >= 2 and all(n <= 20 for n in per_leg.values())
    assert ((mt == MUSCLE) == (mg >= 0)).all()
    assert set(made_in) == {1, 2} and schedules == own  # each group made in its limb
    x_ahead = seed0.positions @ (seed0.positions[seed0.columns["source:F"]].mean(axis=0)
                                 - seed0.positions[seed0.columns["source:B"]].mean(axis=0))
    for leg in full:  # 20 a leg, 10 a side, the front group ahead of the back one
        front, back = (names.index(f"{leg}.{s}") for s in "FB")
        assert counts[front] == counts[back] == 10
        assert x_ahead[mg == front].mean() > x_ahead[mg == back].mean()


def test_matched_muscle_from_the_socket_reaches_legs_whose_muscle_lies_off_the_body(seed0):
    """On seed 0 a leg's own muscle may lie a joint cell away from the body, so from
    its muscle (take: muscle) the search finds no root flesh and it keeps a
    few cells; from every leg cell linked to the body (socket) each leg gets its 24."""
    def per_leg(groups: np.ndarray, names: list[str]) -> dict[str, list[int]]:
        counts = np.bincount(groups[groups >= 0], minlength=len(names))
        legs: dict[str, list[int]] = {}
        for k, name in enumerate(names):
            legs.setdefault(name.rpartition(".")[0], []).append(int(counts[k]))
        return legs

    _, g, shipped = _finished_with(seed0, take="muscle")
    assert min(sum(c) for c in per_leg(g, list(shipped["muscle_groups"])).values()) < 24
    t, g, finished = _finished_with(seed0, take="socket")
    legs = per_leg(g, list(finished["muscle_groups"]))
    assert len(legs) == 4 and all(c == [12, 12] for c in legs.values()), legs
    assert ((t == MUSCLE) == (g >= 0)).all()


def test_matched_muscle_at_the_hip_is_the_nearest_flesh_split_by_the_body_axis(seed0):
    """take: hip (the default): each leg's 24 muscle cells are the root flesh nearest its
    hip, its front group ahead of its back group along the body's F-B axis."""
    before = structure.tissues(seed0, seed0.genome)
    t, g, finished = _finished_with(seed0, take="hip")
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
