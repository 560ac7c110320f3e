"""The reference organism (paper Fig. 4): a body with 27 regions and four legs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from morphogen.scheduler import Simulation

GENOME = Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml"


def _pieces(embryo, mask):
    links, n = embryo.links, embryo.n_cells
    inside = mask[links[:, 0]] & mask[links[:, 1]]
    adj = sp.csr_matrix((np.ones(int(inside.sum())), (links[inside, 0], links[inside, 1])),
                        shape=(n, n))
    _, label = connected_components(adj, directed=False)
    return [np.flatnonzero((label == k) & mask) for k in np.unique(label[mask])]


@pytest.fixture(scope="module", params=[0, 1])
def grown(request):
    sim = Simulation(GENOME, seed=request.param)
    types_before_trigger = None
    embryo = None
    sim.start()
    while True:
        module = sim.state.column("module")
        if types_before_trigger is None:
            body_types = np.unique(sim.state.column("cell_type")[module == 0])
        reason = sim.step_once()
        if types_before_trigger is None and (sim.state.column("module") > 0).any():
            types_before_trigger = body_types
        if reason:
            embryo = sim.embryo()
            break
    return embryo, types_before_trigger


def test_the_body_expresses_all_27_identity_types_before_the_legs_form(grown):
    embryo, types = grown
    names = {embryo.type_names[t] for t in types}
    assert len({n for n in names if n.startswith("body.")}) == 27


def test_four_separate_elongated_legs(grown):
    embryo, _ = grown
    limb = embryo.module > 0
    legs = [p for p in _pieces(embryo, limb) if len(p) >= 5]
    assert len(legs) == 4, "exactly four legs (connected pieces of limb cells)"
    for cells in legs:
        assert len(np.unique(embryo.module[cells])) == 1, "a leg belongs to one limb module"
        ev = np.linalg.eigvalsh(np.cov(embryo.positions[cells].T))
        assert np.sqrt(ev[-1] / ev[-2]) >= 2.5, "each leg is elongated"
    modules = sorted(int(embryo.module[cells[0]]) for cells in legs)
    assert modules == [1, 1, 2, 2], "each limb module grows two legs"


def test_legs_and_body_stay_sorted(grown):
    """Repulsive-only heterotypic links keep a clean interface.

    A leg of radius ~1.5 cells touches the body only at its base, so the
    heterotypic links are those of a few base cross-sections: bounded by
    12% of all links (measured 4-6%), against ~35% if limb and body cells
    were mixed at random in these proportions.
    """
    embryo, _ = grown
    body = embryo.module == 0
    cross = body[embryo.links[:, 0]] != body[embryo.links[:, 1]]
    assert cross.mean() < 0.12
    f = body.mean()
    assert 2 * f * (1 - f) > 0.3


def test_legs_run_straight_along_the_body_s_n_axis(grown):
    """Limb polarity starts as the body's S-N gradient (heading, raked back and
    splayed from the body's mid-planes, one heading per leg) and persists, and the
    tip is the leading face along it, so every leg is a straight column hanging
    below the body, within 65 degrees of the S-N axis (rake and splay add up in
    the back legs: up to 62 degrees over seeds 0-7)."""
    from morphogen.physics.compile import upright

    embryo, _ = grown
    x = upright(embryo)   # +z: the body's S -> N axis
    for cells in [p for p in _pieces(embryo, embryo.module > 0) if len(p) >= 5]:
        axis = np.linalg.svd(x[cells] - x[cells].mean(axis=0), full_matrices=False)[2][0]
        assert abs(axis[2]) >= np.cos(np.radians(65)), "a leg runs along the body's S-N axis"
        assert x[cells, 2].max() < body_top_of_legs(x, embryo), "it hangs below the body"
        # raked back, the most tilted legs end 2.5-2.8 units below the body (seeds 0-7)
        assert x[cells, 2].min() < x[embryo.module == 0, 2].min() - 2.0, "well below"


def body_top_of_legs(x, embryo) -> float:
    """Height above which no leg cell may be: the body's mid-height."""
    z = x[embryo.module == 0, 2]
    return float((z.min() + z.max()) / 2)
