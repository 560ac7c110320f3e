"""Sweeps that share development (issue 14): a family of genomes that differ only in a
limb module grows its prefix once, and every embryo is the one grown from one cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import morphogen
from morphogen import fork
from morphogen.errors import GenomeError
from morphogen.physics.compile import body_columns
from morphogen.search.evaluation import EvalSpec, evaluate_family, evaluate_spec
from morphogen.search.paths import apply_overrides, parse_vary
from morphogen.search.sweep import families, fork_axes, grid

QUADRUPED = Path(__file__).resolve().parents[1] / "genomes" / "quadruped.yaml"
BODY = "development.modules.body.behaviours.gradients.g_max"
SHORT = "development.modules.short_limb.behaviours.gradients.g_max"
LONG = "development.modules.long_limb.behaviours.gradients.g_max"


@pytest.fixture(scope="module")
def quadruped() -> dict:
    data = yaml.safe_load(QUADRUPED.read_text())
    data.pop("expect")
    return data


def _limbs(data: dict, g: int, body: int = 5) -> dict:
    """The quadruped at body g_max ``body`` (about 200 cells, legs founded at about a
    third of its growth) and both limbs at g_max ``g``."""
    return apply_overrides(data, [(BODY, body), (SHORT, g), (LONG, g)])


def _same(a, b) -> bool:
    return (a.step == b.step and a.stop_reason == b.stop_reason
            and np.array_equal(a.positions, b.positions) and np.array_equal(a.links, b.links)
            and a.columns.keys() == b.columns.keys()
            and all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns)
            and all(np.array_equal(x, y) for x, y in zip(body_columns(a).values(),
                                                        body_columns(b).values(),
                                                        strict=True)))


def test_a_family_grows_bit_for_bit_the_embryos_grown_from_one_cell(quadruped):
    genomes = [_limbs(quadruped, g) for g in (3, 6)]
    prefix = fork.shared_prefix(genomes, seed=1)
    assert prefix is not None
    shared = prefix[1]["step"]
    family = list(fork.develop_family(genomes, seed=1))
    alone = [morphogen.develop(g, seed=1) for g in genomes]
    assert [e.n_cells for e in family] == [e.n_cells for e in alone]
    assert alone[0].n_cells != alone[1].n_cells, "the limbs differ"
    assert all(_same(a, b) for a, b in zip(family, alone, strict=True))
    assert 0 < shared < min(e.step for e in alone), "a prefix shared, then grown apart"
    limb = [i for i, name in enumerate(alone[0].module_names) if name != "body"]
    assert not np.isin(prefix[0]["column module"], limb).any(), "no limb cell in the prefix"


def test_only_non_root_modules_outside_their_sa_may_differ(quadruped):
    from morphogen.genome import load_genome

    base = load_genome(_limbs(quadruped, 4))
    assert fork.forkable_modules([base, load_genome(_limbs(quadruped, 5))]) == \
        ("short_limb", "long_limb")
    assert fork.forkable_modules([base, base]) == ()
    refused = {
        "root module 'body'": [(BODY, 6)],
        "development.modules.short_limb.sa": [("development.modules.short_limb.sa.r_c", 0.55)],
        "'physics'": [("physics.cell_mass", 0.05)],
    }
    for words, overrides in refused.items():
        other = load_genome(apply_overrides(_limbs(quadruped, 4), overrides))
        with pytest.raises(GenomeError, match=words):
            fork.forkable_modules([base, other])


def test_a_family_evaluation_gives_the_rows_of_lone_evaluations(quadruped):
    # body g_max 4 founds no limb: the prefix is its whole growth but the last step
    specs = [EvalSpec(key=str(i), genome=quadruped, seed=1, scene="floor", seconds=0.3,
                      fitness="distance", overrides=((BODY, 4), (SHORT, g), (LONG, g)))
             for i, g in enumerate((3, 6))]
    bad = EvalSpec(key="2", genome=quadruped, seed=1, scene="floor", seconds=0.3,
                   fitness="distance", overrides=((SHORT, -1),))
    together = evaluate_family([*specs, bad])
    alone = [evaluate_spec(s) for s in [*specs, bad]]
    timing = {"develop_s", "behave_s", "worker"}
    for a, b in zip(together, alone, strict=True):
        assert {k: v for k, v in a.items() if k not in timing} == \
            {k: v for k, v in b.items() if k not in timing}
    assert [r["status"] for r in together] == ["ok", "ok", "failed"]
    assert "g_max" in together[2]["error"]


def test_a_sweep_forks_along_limb_axes_only(quadruped):
    body = parse_vary(f"{BODY}=4,5")
    limbs = parse_vary(f"{SHORT}+{LONG}=3/4,5/6,7/8")
    sa = parse_vary("development.modules.short_limb.sa.r_c=0.5,0.6")
    assert fork_axes(quadruped, [body, limbs, sa]) == [False, True, False]
    plan = grid([body, limbs], repeats=2, seed=0)
    specs = [EvalSpec(key=str(i), genome=quadruped, seed=s) for i, _, _, s in plan]
    units = families(specs, plan, fork_axes(quadruped, [body, limbs]))
    assert len(units) == 2 * 2, "one family per body size and seed"
    assert all(isinstance(u, tuple) and len(u) == 3 for u in units)
    assert {tuple(s.key for s in u) for u in units} == {("0", "2", "4"), ("1", "3", "5"),
                                                         ("6", "8", "10"), ("7", "9", "11")}
    assert families(specs, plan, [False, False]) == specs
