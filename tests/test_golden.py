"""The quadruped's walk against tests/golden/behaviour.json, and what the golden files hold.

The embryo digests are checked by each genome file's ``golden digests`` item (the pytest
plugin, ini option ``morphogen_golden``); ``tools/golden.py --update`` rewrites both files.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from morphogen import golden
from morphogen.shipped import genome_path, shipped_names

FOLDER = Path(__file__).resolve().parent / "golden"


def test_every_shipped_genome_has_its_golden_embryos():
    stored = golden.read(FOLDER, golden.EMBRYOS_FILE)
    assert sorted(stored) == shipped_names()
    for name, seeds in stored.items():
        assert sorted(seeds) == [str(s) for s in golden.SEEDS], name
        assert all(len(e["digest"]) == 64 and e["cells"] > 0 for e in seeds.values()), name


@pytest.mark.parametrize("seed", golden.SEEDS)
def test_the_quadrupeds_walk_is_the_golden_one(seed):
    stored = golden.read(FOLDER, golden.BEHAVIOUR_FILE).get(str(seed))
    assert stored, f"no golden walk for seed {seed}: run tools/golden.py --update"
    now = golden.behaviour_entry(golden.grow(genome_path(golden.BEHAVIOUR_GENOME), seed))
    how = golden.behaviour_difference(stored, now)
    assert how is None, (f"seed {seed}: the walk differs from {FOLDER / golden.BEHAVIOUR_FILE}"
                         f" ({how}); if meant, run tools/golden.py --update and say why")


def test_a_changed_embryo_is_named_with_how_it_changed():
    entry = {"digest": "a" * 64, "cells": 10, "types": {"body": 10}}
    assert golden.embryo_difference(entry, dict(entry)) is None
    assert golden.embryo_difference(entry, {**entry, "digest": "b" * 64}) == (
        "the same cells and types, other bits (positions, links, columns)")
    assert "cells 10 -> 11" in golden.embryo_difference(entry, {**entry, "cells": 11})
    assert golden.behaviour_difference({"distance": 1.0}, {"distance": 1.5}) == (
        "distance: 1.0 -> 1.5")
