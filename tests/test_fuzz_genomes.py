"""Fuzzing: mutated genomes are valid or refused naming the field; valid ones grow or fail cleanly.

Each example takes a shipped genome and applies one to three mutations at
random places of its tree: a value replaced by another of any type
(numbers of every sign and size, NaN, infinities, strings, None, lists,
mappings), a key deleted, an unknown key added. Then either

- ``load_genome`` refuses it with a GenomeError whose message names the
  mutated field (or its parent), or
- it is valid, and a few steps of growth end normally or with a
  MorphogenError (never another exception), with finite positions.

Hypothesis runs derandomized and without the constants it gathers from the project's
modules loaded so far (which depend on the tests run before in the process), so every
run tries the same genomes, in any order of the suite; the number tried is reported
at the end of the test run (``fuzzed genomes``).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from morphogen.errors import GenomeError, MorphogenError
from morphogen.genome import load_genome
from morphogen.scheduler import Simulation

ROOT = Path(__file__).resolve().parents[1]
BASES = {p.stem: yaml.safe_load(p.read_text()) for p in sorted((ROOT / "genomes").glob("*.yaml"))}
EXAMPLES = 260  # per test; four tests: over 1,000 genomes per run
GROW_STEPS = 3

values = st.one_of(
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, 2**63, "", "x", "W", True, False]),
    st.text(max_size=6),
    st.none(),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.sampled_from(["a", "kind", "min", "W"]), st.integers(-2, 2), max_size=2),
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path to a value in a YAML tree (mapping keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out += _paths(value, (*prefix, index))
    return out


def _parent(tree: Any, path: tuple) -> Any:
    for key in path[:-1]:
        tree = tree[key]
    return tree


@st.composite
def mutated_genomes(draw, names: tuple[str, ...]) -> tuple[dict, list[tuple]]:
    genome = copy.deepcopy(BASES[draw(st.sampled_from(names))])
    touched: list[tuple] = []
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(genome)
        if not paths:
            break
        path = paths[draw(st.integers(0, len(paths) - 1))]
        parent = _parent(genome, path)
        action = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "g_maxx", "extra"]))] = draw(values)
        touched.append(path)
    return genome, touched


def _names_the_field(message: str, touched: list[tuple]) -> bool:
    """Whether the message names a mutated field, one of its parents or a sibling's key."""
    words = {str(k) for path in touched for k in path} | {"genome", "dimensions"}
    return any(w in message for w in words)


def _check(genome: dict, touched: list[tuple], record) -> None:
    try:
        loaded = load_genome(genome)
    except GenomeError as exc:
        message = str(exc)
        assert message and _names_the_field(message, touched), (touched, message)
        record("refused")
        return
    sim = Simulation(loaded, seed=0)  # what morphogen.develop runs
    try:
        embryo = sim.run(GROW_STEPS)
    except MorphogenError:
        record("failed cleanly")
        return
    assert np.isfinite(embryo.positions).all()
    if sim.implemented("potential_energy"):  # a grown body's energy is a number
        assert math.isfinite(embryo.energy), embryo.energy
    else:  # no plugin defines one: NaN says "none" (Embryo.energy)
        assert math.isnan(embryo.energy), embryo.energy
    record("grown")


@pytest.fixture(autouse=True)
def no_constants_from_loaded_modules(monkeypatch):
    """Hypothesis (6.13x) also draws numbers and strings found in the loaded modules of
    the project: which those are depends on what ran earlier in the worker. Off here
    (a private hook: an upgrade that moves it fails this fixture, not silently)."""
    from hypothesis.internal.conjecture import providers

    monkeypatch.setattr(providers, "_get_local_constants", providers.Constants)
    providers.CONSTANTS_CACHE.cache.clear()  # pools computed with them before
    yield
    providers.CONSTANTS_CACHE.cache.clear()


@pytest.fixture
def tally(record_property):
    counts: dict[str, int] = {}

    def record(outcome: str) -> None:
        counts[outcome] = counts.get(outcome, 0) + 1

    yield record
    record_property("fuzzed_genomes", sum(counts.values()))
    record_property("fuzz_outcomes", counts)


FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])
GROUPS = {
    "blob_and_discs": ("blob", "disc2d", "disc2d_regions"),
    "patterning": ("gradients", "regions"),
    "quadruped": ("quadruped",),
    "all": tuple(BASES),
}


@pytest.mark.parametrize("group", list(GROUPS))
def test_fuzzed_genomes_are_refused_by_field_or_grow(group, tally):
    @FUZZ
    @given(mutated_genomes(GROUPS[group]))
    def run(case):
        _check(*case, tally)

    run()
