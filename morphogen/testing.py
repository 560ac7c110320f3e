"""Conformance checks for plugin authors.

Use them in your plugin's own test suite::

    from morphogen.testing import check_plugin, check_cell_forces, check_determinism

    def test_my_plugin():
        check_plugin(my_plugin)
        check_cell_forces(my_plugin)
        check_determinism(my_plugin)

Each check raises ``AssertionError`` with a message saying what is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from morphogen.behaviour import Behaviour
from morphogen.registry import declared_behaviour, plugin_name


def small_genome(dimensions: int = 3, n_cells: int = 40, seed: int = 0,
                 plugins: dict[str, Any] | None = None,
                 behaviours: dict[str, Any] | None = None) -> dict[str, Any]:
    """A small genome mapping: ``n_cells`` cells on a jittered lattice, no division.

    Args:
        dimensions: 2 or 3.
        n_cells: number of initial cells.
        seed: seed of the jitter (not of the run).
        plugins: the genome-wide behaviours (``development.behaviours``).
        behaviours: the module's ``behaviours`` block.
    """
    rng = np.random.default_rng(seed)
    side = int(np.ceil(n_cells ** (1 / dimensions)))
    grid = np.stack(np.meshgrid(*[np.arange(side)] * dimensions, indexing="ij"), -1)
    points = grid.reshape(-1, dimensions)[:n_cells].astype(float)
    points += rng.normal(0.0, 0.1, points.shape)
    module: dict[str, Any] = {
        "sa": {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15, "p": 0.0, "delta": 0.5}}
    if behaviours:
        module["behaviours"] = behaviours
    return {
        "schema_version": 2,
        "name": "conformance",
        "dimensions": dimensions,
        "development": {
            "start": {"positions": points.tolist()},
            "limits": {"max_steps": 5, "max_cells": n_cells, "settle_speed": None},
            "modules": {"tissue": module},
            "behaviours": plugins or {},
        },
    }


def check_plugin(plugin: Any) -> Behaviour:
    """The plugin registers, every hook name is known, and its declaration is valid.

    Returns the plugin's :class:`Behaviour`.
    """
    from morphogen.errors import PluginError

    try:
        behaviour = declared_behaviour(plugin, plugin_name(plugin))
    except PluginError as exc:
        raise AssertionError(str(exc)) from None
    assert behaviour.name and behaviour.name.isidentifier(), \
        f"behaviour name {behaviour.name!r} must be a Python identifier (it is a genome key)"
    assert behaviour.scope in ("module", "genome", "section"), f"scope {behaviour.scope!r}"
    if behaviour.params is not None:
        cfg = behaviour.params.model_config
        assert cfg.get("extra") == "forbid", \
            f"{behaviour.name}: params model must set extra='forbid' (typos must fail)"
        for fname, f in behaviour.params.model_fields.items():
            assert f.description, f"{behaviour.name}: parameter {fname!r} has no description"
    names = [c.name for c in behaviour.columns]
    assert len(names) == len(set(names)), f"{behaviour.name}: a column is declared twice"
    return behaviour


def _simulation(plugin: Any, genome: dict[str, Any] | None, dimensions: int, seed: int):
    from morphogen.scheduler import Simulation

    sim = Simulation(genome or small_genome(dimensions), seed=seed, plugins=[plugin])
    sim.start()
    return sim


def check_cell_forces(plugin: Any, genome: dict[str, Any] | None = None, seed: int = 0,
                      dimensions: Sequence[int] = (2, 3)) -> None:
    """``cell_forces`` returns (N, dim) finite float64 forces, the same every call.

    Args:
        plugin: the plugin object.
        genome: genome mapping to test on; default :func:`small_genome`.
        seed: run seed.
        dimensions: dimensions to test (ignored when ``genome`` is given).
    """
    behaviour = check_plugin(plugin)
    for dim in ([None] if genome is not None else dimensions):
        sim = _simulation(plugin, genome, dim or 3, seed)
        impls = [(fn, ctx) for fn, ctx, name in sim.data.hooks["cell_forces"]
                 if name == behaviour.name]
        assert impls, f"{behaviour.name}: no cell_forces hook, or it is not enabled"
        fn, ctx = impls[0]
        n, d = sim.state.n, sim.state.dim
        first = fn(ctx)
        if first is None:
            continue
        assert isinstance(first, np.ndarray), \
            f"{behaviour.name}: cell_forces returned {type(first).__name__}, expected ndarray"
        assert first.shape == (n, d), \
            f"{behaviour.name}: cell_forces shape {first.shape}, expected {(n, d)}"
        assert first.dtype == np.float64, \
            f"{behaviour.name}: cell_forces dtype {first.dtype}, expected float64"
        assert np.isfinite(first).all(), f"{behaviour.name}: cell_forces has non-finite values"
        again = _simulation(plugin, genome, dim or 3, seed)
        fn2, ctx2 = next((f, c) for f, c, name in again.data.hooks["cell_forces"]
                         if name == behaviour.name)
        second = fn2(ctx2)
        assert np.array_equal(first, second), \
            f"{behaviour.name}: cell_forces differs between two runs with the same seed"


def check_determinism(plugin: Any = None, genome: dict[str, Any] | None = None,
                      seed: int = 0, steps: int = 5) -> None:
    """Two developments with the same genome and seed are bit-identical."""
    from morphogen.scheduler import develop

    plugins = [plugin] if plugin is not None else []
    genome = genome or small_genome(3)
    a = develop(genome, seed=seed, plugins=plugins, steps=steps)
    b = develop(genome, seed=seed, plugins=plugins, steps=steps)
    assert a.positions.tobytes() == b.positions.tobytes(), \
        "positions differ between two runs with the same seed"
    assert np.array_equal(a.links, b.links), "links differ between two runs with the same seed"
    for name in a.columns:
        assert np.array_equal(a.columns[name], b.columns[name]), \
            f"column {name!r} differs between two runs with the same seed"
