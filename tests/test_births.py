"""Births inserted locally: the links stay those of a fresh Delaunay build, or nearly."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen
from morphogen.births import insert_births
from morphogen.neighbors import build_graph

D = 1.4


def _tissue(seed: int, side: int = 8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(*[np.arange(side, dtype=float)] * 3), -1).reshape(-1, 3)
    return grid + rng.normal(0, 0.15, grid.shape)


def _divide(x: np.ndarray, mothers: np.ndarray, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    offset = rng.normal(size=(len(mothers), 3))
    offset *= 0.25 / np.linalg.norm(offset, axis=1)[:, None]
    new = x.copy()
    new[mothers] -= offset
    return np.concatenate([new, x[mothers] + offset])


def _insert(graph, x: np.ndarray, mothers: np.ndarray, step: int):
    return insert_births(graph, x, mothers, D, np.zeros(len(x), np.int16), step)


def _links(graph) -> set[tuple[int, int]]:
    return set(map(tuple, graph.links.tolist()))


@pytest.mark.parametrize("seed", range(4))
def test_one_interior_birth_gives_the_fresh_builds_links_but_at_most_two(seed):
    x = _tissue(seed)
    module = np.zeros(len(x), np.int16)
    before = build_graph(x, D, module, 0)
    centre = int(np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1)))
    after = _divide(x, np.array([centre]), seed)
    inserted = _insert(before, after, np.array([centre]), 1)
    assert inserted is not None
    fresh = build_graph(after, D, np.zeros(len(after), np.int16), 1)
    differ = _links(inserted) ^ _links(fresh)
    assert len(differ) <= 2, differ
    near = np.linalg.norm(after - after[centre], axis=1) < 4 * D
    assert all(near[i] or near[j] for i, j in differ), "only links near the mother differ"
    assert inserted.n_cells == len(after)
    np.testing.assert_array_equal(inserted.reference[-1], after[-1])


def test_many_births_drift_little_from_fresh_builds():
    x = _tissue(7, side=9)
    rng = np.random.default_rng(3)
    graph = build_graph(x, D, np.zeros(len(x), np.int16), 0)
    extra = missing = total = 0
    for step in range(1, 30):
        mothers = rng.choice(len(x), size=3, replace=False)
        x = _divide(x, mothers, step)
        graph = _insert(graph, x, mothers, step)
        assert graph is not None
        fresh = build_graph(x, D, np.zeros(len(x), np.int16), step)
        extra += len(_links(graph) - _links(fresh))
        missing += len(_links(fresh) - _links(graph))
        total += fresh.n_links
    assert (extra + missing) / total < 0.005, (extra, missing, total)


def test_too_many_mothers_ask_for_a_full_rebuild():
    x = _tissue(0, side=6)
    graph = build_graph(x, D, np.zeros(len(x), np.int16), 0)
    mothers = np.arange(0, len(x), 4)
    assert _insert(graph, _divide(x, mothers, 0), mothers, 1) is None


def test_a_genome_growing_with_inserted_births_is_deterministic_and_linked():
    genome = {"dimensions": 3, "run": {"max_steps": 400, "max_cells": 300},
              "plugins": {"links": {"births": "insert"}},
              "modules": {"body": {"sa": {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15,
                                          "p": 0.02, "delta": 0.5}}}}
    a = morphogen.develop(genome, seed=0, steps=200)
    b = morphogen.develop(genome, seed=0, steps=200)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.links, b.links)
    assert np.bincount(a.links.reshape(-1), minlength=a.n_cells).min() > 0
