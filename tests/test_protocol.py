"""The held-out protocol: train 0-15, validate 16-47, test 48-111, in blocks of 16."""

from __future__ import annotations

import pytest
from tool_module import load_tool

from morphogen.errors import UsageError
from morphogen.protocol import BLOCK, SPLITS, blocks, split_of, split_seeds


def test_the_splits_are_disjoint_blocks_of_sixteen():
    assert split_seeds("train") == list(range(16))
    assert split_seeds("validate") == list(range(16, 48))
    assert split_seeds("test") == list(range(48, 112))
    assert [len(b) for b in blocks("test")] == [BLOCK] * 4
    every = [s for r in SPLITS.values() for s in r]
    assert len(every) == len(set(every)) == 112
    assert split_seeds("train+validate") == list(range(48))
    assert split_of(15) == "train" and split_of(16) == "validate" and split_of(111) == "test"
    assert split_of(112) == "beyond"


@pytest.mark.parametrize("name", ["tset", "train+train", "", "train+"])
def test_a_bad_split_is_refused_naming_the_choices(name):
    with pytest.raises(UsageError, match="expected one of train, validate, test"):
        split_seeds(name)


def test_an_evolution_on_a_split_scores_every_candidate_on_its_seeds():
    from morphogen.search.evolve import Search

    fields = dict(genes=[], base={}, population=2, repeats=48, seed=7, structure_rate=0.0,
                  spec={}, es=None, rng=None, plan=None)
    on_split = Search(**fields, eval_seeds=tuple(split_seeds("train+validate")))
    assert [on_split.seed_of(r) for r in range(48)] == list(range(48))
    plain = Search(**{**fields, "repeats": 3})
    assert [plain.seed_of(r) for r in range(3)] == [7, 8, 9]  # without: seed, seed + 1, ...


def test_evolve_refuses_a_split_with_repeats_and_an_unknown_split(tmp_path, capsys):
    from morphogen.cli import main

    base = ["evolve", "quadruped", "--out", str(tmp_path / "x"), "--budget", "96"]
    assert main([*base, "--split", "train", "--repeats", "4"]) == 2
    assert "the split's seeds are the repeats" in capsys.readouterr().err
    assert main([*base, "--split", "holdout"]) == 2
    assert "expected one of train, validate, test" in capsys.readouterr().err


def test_walk_seeds_takes_a_split_and_counts_its_blocks():
    walk_seeds = load_tool("walk_seeds")
    rows = [{"seed": s, "stands": True, "walks": s % 2 == 0} for s in range(16, 48)]
    assert walk_seeds.block_counts(rows) == [
        {"seeds": "16-31", "n": 16, "stand": 16, "walk": 8},
        {"seeds": "32-47", "n": 16, "stand": 16, "walk": 8}]


def test_walk_seeds_counts_the_floor_walkers_that_reach_a_step():
    walk_seeds = load_tool("walk_seeds")
    rows = [{"walks": True, "steps_reached": 1}, {"walks": True, "steps_reached": 0},
            {"walks": True, "steps_reached": 3}, {"walks": False, "steps_reached": 2},
            {"walks": False, "steps_reached": 0}]
    assert walk_seeds.stairs_counts(rows) == {"walkers": 3, "walkers_on_a_step": 2,
                                              "on_a_step": 3}


def test_walk_seeds_climbs_stairs_of_the_rise_asked(monkeypatch):
    from types import SimpleNamespace

    from morphogen import pipeline
    from morphogen.physics.scene import load_scene

    walk_seeds = load_tool("walk_seeds")
    scenes = []
    monkeypatch.setattr(pipeline, "develop", lambda genome, seed: SimpleNamespace(
        n_cells=1, step=0))
    monkeypatch.setattr(walk_seeds, "stand_and_walk", lambda embryo, behave_seed: {})
    monkeypatch.setattr(pipeline, "behave", lambda embryo, scene, **kw: scenes.append(
        load_scene(scene)) or SimpleNamespace(metrics={"steps_reached": 1}))
    assert walk_seeds.one_seed({}, 0, 0, stairs=walk_seeds.stairs_scene(0.03))[
        "steps_reached"] == 1
    walk_seeds.one_seed({}, 0, 0, stairs=walk_seeds.stairs_scene(None))
    assert "steps_reached" not in walk_seeds.one_seed({}, 0, 0)
    assert [s.stairs.rise for s in scenes] == [0.03, 0.05]
    assert scenes[0].stairs.relative_to == scenes[1].stairs.relative_to == "front"


@pytest.mark.parametrize("flags", [["--rise", "0.03"], ["--stairs", "--rise", "0"]])
def test_walk_seeds_refuses_a_rise_without_stairs_or_above_none(flags, capsys):
    walk_seeds = load_tool("walk_seeds")
    with pytest.raises(SystemExit) as exit_:
        walk_seeds.main(["--seeds", "0", *flags])
    assert exit_.value.code == 2 and "--rise" in capsys.readouterr().err
