"""A run is a Model that never changes and a Data that ``engine.step`` advances."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from morphogen import checkpoint, engine
from morphogen.data import new_data
from morphogen.model import compile_model
from morphogen.scheduler import Simulation

BLOB = yaml.safe_load((Path(__file__).resolve().parents[1] / "genomes" / "blob.yaml")
                      .read_text())


def growing() -> dict:
    """The blob, growing to at most 40 cells."""
    genome = json.loads(json.dumps(BLOB))
    genome["development"].setdefault("limits", {})["max_cells"] = 40
    return genome


def advance(model, data, steps: int) -> None:
    if data.graph is None:
        engine.start(model, data)
    for _ in range(steps):
        engine.step(model, data)


def test_the_model_is_frozen():
    model = compile_model(growing())
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.dt = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        model.hooks["cell_forces"] = ()  # type: ignore[index]
    assert model.implemented("plan_divisions") and "division" in model.enabled_plugins


def test_one_model_serves_two_runs_stepped_in_turn():
    """Two Data of one Model, stepped alternately, grow what each grows alone: nothing
    of a run is kept in its Model."""
    model = compile_model(growing())
    a, b = new_data(model, seed=1), new_data(model, seed=2)
    for _ in range(30):
        advance(model, a, 1)
        advance(model, b, 1)
    alone_a, alone_b = Simulation(growing(), seed=1), Simulation(growing(), seed=2)
    alone_a.run(steps=30, finish=False)
    alone_b.run(steps=30, finish=False)
    np.testing.assert_array_equal(a.state.positions, alone_a.state.positions)
    np.testing.assert_array_equal(b.state.positions, alone_b.state.positions)
    assert a.state.n != b.state.n or not np.array_equal(a.state.positions, b.state.positions)


def test_a_checkpoint_is_the_data():
    """A run whose Data is captured and put into a fresh run goes on as the first."""
    sim = Simulation(growing(), seed=4)
    sim.run(steps=20, finish=False)
    arrays, meta = checkpoint.capture(sim)
    other = Simulation(growing(), seed=4)
    checkpoint.apply(other, arrays, meta)
    assert other.model is not sim.model and other.data.step == 20
    np.testing.assert_array_equal(other.run(steps=45).positions, sim.run(steps=45).positions)
