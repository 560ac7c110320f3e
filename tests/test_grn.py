"""PF-II: the feed-forward GRN, cell types, module triggers, tip growth."""

from __future__ import annotations

import numpy as np
import pytest
from morphogen.plugins.grn import GRNParams, evaluate, weight_matrices

import morphogen


def _net(**kw):
    return GRNParams(segmentation=[{"name": "west", "weights": {"W": -1, "E": 1},
                                    "threshold": 0.5}],
                     identity=[{"name": "left", "all_of": ["west"]},
                               {"name": "right", "all_of": ["!west"]}], **kw)


def test_three_layers_split_cells_by_a_threshold_on_weighted_gradients():
    net = _net(steepness=20)
    g = np.array([[0, 6], [2, 4], [3, 3], [5, 1]], dtype=float)   # columns W, E
    seg, ident = evaluate(net, g, np.ones_like(g, dtype=bool), weight_matrices(net, ["W", "E"]))
    assert (seg[:, 0] > 0.5).tolist() == [True, True, False, False]
    assert ident.argmax(axis=1).tolist() == [0, 0, 1, 1]
    assert np.all(ident.max(axis=1) > 0.99)


def test_a_gene_reading_an_unreached_gradient_stays_off():
    net = _net()
    g = np.array([[0.0, 6.0]])
    seg, _ = evaluate(net, g, np.array([[True, False]]), weight_matrices(net, ["W", "E"]))
    assert seg[0, 0] == 0.0


def test_all_of_shorthand_expands_to_weights_and_threshold():
    gene = GRNParams.model_fields["identity"].annotation.__args__[0](
        name="x", all_of=["a", "!b", "c"])
    assert gene.weights == {"a": 1.0, "b": -1.0, "c": 1.0}
    assert gene.threshold == pytest.approx(1.5)


def test_regions_genome_paints_every_cell_with_a_typed_region():
    embryo = morphogen.develop("genomes/regions.yaml", seed=0)
    assert embryo.type_names[0] == "body"
    assert embryo.type_names[1:] == tuple(f"body.{n}" for n in
                                          ("WNF", "WNB", "WSF", "WSB", "ENF", "ENB", "ESF",
                                           "ESB"))
    counts = np.bincount(embryo.cell_type, minlength=len(embryo.type_names))
    assert counts[0] == 0, "every cell expresses an identity"
    assert np.all(counts[1:] > 0.01 * embryo.n_cells), "all eight regions exist"
    # west cells are nearer the W source than the E source
    x = embryo.positions
    w = x[embryo.columns["source:W"]][0]
    e = x[embryo.columns["source:E"]][0]
    west = np.isin(embryo.cell_type, [1, 2, 3, 4])
    dw, de = np.linalg.norm(x - w, axis=1), np.linalg.norm(x - e, axis=1)
    assert np.mean(dw[west] < de[west]) > 0.9


def _budding_genome():
    body_sa = {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.05, "delta": 0.5}
    return {"dimensions": 3, "development": {
        "limits": {"max_steps": 1500, "max_cells": 2000, "settle_speed": 0.01},
        "modules": {
            "body": {"sa": body_sa, "behaviours": {
                "gradients": {"g_max": 4},
                "adhesion": {"heterotypic": [{"with": "bud", "r_0": 1.0}]},
                "grn": {"segmentation": [{"name": "west", "weights": {"W": -1, "E": 1},
                                          "threshold": 2.5}],
                        "identity": [{"name": "tip", "all_of": ["west"]},
                                     {"name": "rest", "all_of": ["!west"]}],
                        "triggers": {"tip": "bud"}}}},
            "bud": {"sa": {**body_sa, "p": 0.2},
                    "division": {"kind": "tip", "column": "bud.S", "width": 1,
                                 "persistence": 0.0},
                    "behaviours": {"gradients": {"g_max": 9, "axes": [
                        {"source": "S", "seek": {"border": 1.0}},
                        {"source": "N", "seek": {"far_from": ["S"]}}]}}},
        }}}


def test_identity_triggers_a_sub_module_that_grows_from_its_tip():
    embryo = morphogen.develop(_budding_genome(), seed=0)
    bud = embryo.module == 1
    body = embryo.module == 0
    assert bud.sum() > 40, "the triggered region grew"
    assert body.sum() > 40
    assert np.all(embryo.gradients["bud.S"][body] == -1)
    assert embryo.gradients["bud.S"][bud].max() >= 6
    # the bud is elongated along its own axis: principal-axis ratio
    pts = embryo.positions[bud]
    ev = np.linalg.eigvalsh(np.cov(pts.T))
    assert np.sqrt(ev[-1] / ev[-2]) >= 2.0
    # differential adhesion: few links cross the body-bud interface
    cross = body[embryo.links[:, 0]] != body[embryo.links[:, 1]]
    assert cross.sum() < 0.1 * len(embryo.links)


def test_the_founding_patch_is_the_outermost_cell_and_its_neighbours_in_the_region():
    from types import SimpleNamespace

    from morphogen.plugins.grn import stump

    line = SimpleNamespace(positions=np.array([[float(i), 0.0, 0.0] for i in range(6)]),
                           links=np.array([[i, i + 1] for i in range(5)]), n_cells=6)
    region, body = np.array([2, 3, 4, 5]), np.arange(6)
    assert stump(line, region, body, 0).tolist() == [5], "farthest from the centre"
    assert stump(line, region, body, 2).tolist() == [3, 4, 5]
    assert stump(line, np.array([0, 1, 2]), body, 5).tolist() == [0, 1, 2], "inside only"


def test_grn_cross_references_are_checked():
    genome = _budding_genome()
    genome["development"]["modules"]["body"]["behaviours"]["grn"]["triggers"] = {"tip": "wing"}
    grn = genome["development"]["modules"]["body"]["behaviours"]["grn"]
    grn["segmentation"][0]["weights"] = {"Q": 1}
    with pytest.raises(morphogen.GenomeError) as info:
        morphogen.load_genome(genome)
    text = str(info.value)
    assert "grn.triggers.tip: 'wing' is not a module" in text
    assert "grn.segmentation.0.weights: 'Q' is not a gradient of module body" in text


def test_a_missing_corner_founds_its_limb_on_the_cell_most_like_it():
    """Seed 19 of the quadruped grows a body short from west to east: when it
    triggers, two of its four corner regions have no cell. Skipped, it grows two
    legs and lies on its side; with trigger_missing: nearest it grows four."""
    from pathlib import Path

    import yaml
    from morphogen.plugins.meristem import region_pieces

    import morphogen

    genome = yaml.safe_load((Path(__file__).resolve().parents[1] / "genomes"
                             / "quadruped.yaml").read_text())
    genome.pop("expect")
    # the legs are founded at step 424, then grow
    genome["development"].setdefault("limits", {})["max_steps"] = 600
    legs = {}
    for mode in ("skip", "nearest"):
        genome["development"]["modules"]["body"]["behaviours"]["grn"]["trigger_missing"] = mode
        embryo = morphogen.develop(genome, seed=19)
        legs[mode] = 0
        for index in (1, 2):  # each limb module's pieces of at least 5 cells
            limb = embryo.module == index
            piece = region_pieces(embryo.links, limb, embryo.n_cells)
            legs[mode] += int((np.bincount(piece[limb]) >= 5).sum())
    assert legs["skip"] == 2 and legs["nearest"] >= 4, legs


def _random_net(rng, letters, n_seg=6, n_ident=12):
    seg = [{"name": f"s{i}", "threshold": float(rng.normal()),
            "weights": {a: float(rng.normal()) for a in letters if rng.random() < 0.7}
            or {letters[0]: 1.0}} for i in range(n_seg)]
    ident = [{"name": f"i{k}", "all_of": [("!" if rng.random() < 0.5 else "") + f"s{i}"
                                          for i in rng.choice(n_seg, 3, replace=False)]}
             for k in range(n_ident)]
    return GRNParams(segmentation=seg, identity=ident, steepness=3.0)


@pytest.mark.parametrize("compiled", [False, True])
def test_each_cell_is_evaluated_on_its_own_any_subset_gets_the_bits_of_the_whole(compiled):
    rng = np.random.default_rng(5)
    letters = ["W", "E", "N", "S", "F"]
    net = _random_net(rng, letters)
    g = rng.integers(-1, 12, size=(301, len(letters))).astype(float)
    reached = g >= 0
    matrices = weight_matrices(net, letters)
    seg, ident = evaluate(net, g, reached, matrices, compiled=compiled)
    numpy_seg, numpy_ident = evaluate(net, g, reached, matrices)
    assert np.array_equal(seg, numpy_seg) and np.array_equal(ident, numpy_ident)
    for rows in (np.array([7]), rng.choice(301, 40, replace=False), np.arange(0, 301, 3)):
        sub_seg, sub_ident = evaluate(net, g[rows], reached[rows], matrices, compiled=compiled)
        assert np.array_equal(sub_seg, seg[rows]) and np.array_equal(sub_ident, ident[rows])
    # a gene reading an unreached axis is off; where every input is reached, none is
    reads = matrices[0] != 0
    assert np.all(seg[(~reached).astype(int) @ reads.T.astype(int) > 0] == 0.0)


def test_evaluating_only_the_cells_whose_counters_changed_grows_the_full_evaluations_embryo(
        monkeypatch):
    import morphogen.plugins.grn as grn

    def grown():
        e = morphogen.develop("genomes/regions.yaml", seed=1)
        return e.positions, e.cell_type, e.columns["expression:body"]

    evaluated = []
    stale = grn._stale

    def counted(*args):
        rows = stale(*args)
        evaluated.append(rows.mean())
        return rows

    monkeypatch.setattr(grn, "_stale", counted)
    incremental = grown()
    monkeypatch.setattr(grn, "_unchanged", lambda memo, module, g_all: False)
    monkeypatch.setattr(grn, "_stale", lambda memo, m, module, g_all:
                        np.ones(len(module), dtype=bool))
    full = grown()
    assert all(np.array_equal(a, b) for a, b in zip(incremental, full, strict=True))
    assert np.mean(evaluated) < 0.5, "most steps evaluate only a few cells again"


def test_compiled_identities_take_the_first_most_expressed_gene_as_numpy_does():
    from morphogen import kernels

    rng = np.random.default_rng(2)
    ident = np.round(rng.random((200, 7)), 1)  # ties among the levels
    codes = np.arange(10, 17)
    types, identity = kernels.identities(ident, 0.5, codes, 3)
    top = np.argmax(ident, axis=1)
    on = ident.max(axis=1) >= 0.5
    assert np.array_equal(identity, np.where(on, top, -1))
    assert np.array_equal(types, np.where(on, codes[top], 3))
