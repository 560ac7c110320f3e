"""morphogen.checkpoint field by field: what a capture holds, what a restore puts back,
and each refusal's message (``make mutants``, docs/reliability.md)."""

from __future__ import annotations

import hashlib
import json
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from morphogen import checkpoint
from morphogen.checkpoint import CheckpointError
from morphogen.scheduler import Simulation

ROOT = Path(__file__).resolve().parents[1]
BLOB = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())


def with_numerics(genome: dict, **numerics: str) -> dict:
    """A copy of ``genome`` whose development numerics are ``numerics`` (the rest default)."""
    data = json.loads(json.dumps(genome))
    data["development"]["numerics"] = numerics
    return data


def fire_blob() -> dict:
    """The blob settling by FIRE once it has 12 cells (at step 80 of seed 3)."""
    data = json.loads(json.dumps(BLOB))
    data["development"].setdefault("numerics", {})["settle"] = "fire"
    data["development"].setdefault("limits", {})["max_cells"] = 12
    return data


@pytest.fixture(scope="module")
def stopped():
    """The FIRE-settled blob stopped after 90 steps, its capture. The link graph holds
    the modules it was built with, as the links plugin's ``births: insert`` keeps them."""
    sim = Simulation(fire_blob(), seed=3)
    sim.run(steps=90, finish=False)
    assert sim.fire.velocity is not None and sim.fire.iterations > 0
    sim.graph.memo("links")["module"] = sim.state.column("module").copy()
    arrays, meta = checkpoint.capture(sim)
    return sim, arrays, meta


class Dumped:
    def __init__(self, data: dict) -> None:
        self.data = data

    def model_dump(self, mode: str) -> dict:
        assert mode == "json"
        return json.loads(json.dumps(self.data))


def sha(data: dict) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode("utf-8")).hexdigest()


def test_the_digest_is_the_canonical_json_without_plugins_that_are_off():
    def genome(a, behaviours):
        return {"a": a, "development": {"m": 1, "behaviours": behaviours}}

    with_rerun = {"b": [1, 2], **genome(1.5, {"rerun": None, "x": {"k": 1}})}
    assert checkpoint.genome_digest(Dumped(with_rerun)) == sha(
        {"b": [1, 2], **genome(1.5, {"x": {"k": 1}})})
    assert checkpoint.genome_digest(Dumped({"a": 1, "development": {"m": 1}})) == sha(
        genome(1, {}))
    assert checkpoint.genome_digest(Dumped(genome(1, None))) == sha(genome(1, {}))
    assert checkpoint.genome_digest(Dumped(genome(2, {}))) != checkpoint.genome_digest(
        Dumped(genome(1, {})))


def test_a_capture_holds_every_column_the_links_and_the_run_counters(stopped):
    sim, arrays, meta = stopped
    state, graph = sim.state, sim.graph
    assert set(arrays) == ({"positions", "graph links", "graph reference", "graph module",
                            "fire velocity"} | {f"column {c}" for c in state.columns})
    np.testing.assert_array_equal(arrays["graph module"], state.column("module"))
    assert arrays["graph module"] is not graph.memo("links")["module"]
    np.testing.assert_array_equal(arrays["positions"], state.positions)
    for name in state.columns:
        np.testing.assert_array_equal(arrays[f"column {name}"], state.column(name))
    np.testing.assert_array_equal(arrays["graph links"], graph.links)
    np.testing.assert_array_equal(arrays["graph reference"], graph.reference)
    np.testing.assert_array_equal(arrays["fire velocity"], sim.fire.velocity)
    assert arrays["positions"] is not state.positions
    assert arrays["graph links"] is not graph.links
    assert arrays["fire velocity"] is not sim.fire.velocity
    assert meta["format"] == checkpoint.FORMAT == 1
    assert meta["genome"] == checkpoint.genome_digest(sim.genome)
    assert (meta["seed"], meta["step"], meta["born"], meta["stop_reason"]) == (
        3, 90, sim.born, sim.stop_reason)
    assert meta["last_speed"] == sim.last_speed
    assert (meta["n"], meta["next_id"], meta["columns"]) == (
        state.n, state.next_id, list(state.columns))
    assert meta["rng"] == json.loads(json.dumps(sim.rng.bit_generator.state))
    assert meta["graph"] == {"n_cells": graph.n_cells, "built_step": graph.built_step}
    assert meta["integrator"] == json.loads(json.dumps(sim.integrator.memory(graph)))
    fire = sim.fire
    assert meta["fire"] == {"step": fire.step, "alpha": fire.alpha, "downhill": fire.downhill,
                            "iterations": fire.iterations}
    assert checkpoint.capture(sim, digest="given")[1]["genome"] == "given"


def test_a_capture_before_any_links_or_fire_velocity():
    sim = Simulation(fire_blob(), seed=1)
    arrays, meta = checkpoint.capture(sim)
    assert meta["graph"] is None and meta["step"] == 0
    assert not any(k.startswith("graph") for k in arrays)
    assert sim.fire.velocity is None and "fire velocity" not in arrays
    assert meta["fire"]["iterations"] == 0
    plain = Simulation(with_numerics(BLOB, settle="dynamics"), seed=1)
    assert plain.fire is None and checkpoint.capture(plain)[1]["fire"] is None


def test_apply_puts_the_whole_state_back(stopped):
    sim, arrays, meta = stopped
    other = Simulation(fire_blob(), seed=3)
    checkpoint.apply(other, arrays, meta)
    state = other.state
    assert (state.n, state.next_id) == (sim.state.n, sim.state.next_id)
    np.testing.assert_array_equal(state.positions, sim.state.positions)
    assert state.positions is not arrays["positions"]
    for name in state.columns:
        np.testing.assert_array_equal(state.column(name), sim.state.column(name))
    assert (other.step, other.born, other.last_speed, other.stop_reason) == (
        sim.step, sim.born, sim.last_speed, sim.stop_reason)
    assert other.rng.bit_generator.state == sim.rng.bit_generator.state
    g, h = other.graph, sim.graph
    np.testing.assert_array_equal(g.links, h.links)
    np.testing.assert_array_equal(g.reference, h.reference)
    assert (g.n_cells, g.built_step) == (h.n_cells, h.built_step)
    assert g.links is not arrays["graph links"]
    np.testing.assert_array_equal(g.memo("links")["module"], arrays["graph module"])
    assert g.memo("links")["module"] is not arrays["graph module"]
    assert json.dumps(other.integrator.memory(g), sort_keys=True) == json.dumps(
        sim.integrator.memory(h), sort_keys=True)  # as text: NaN counters compare equal
    f, e = other.fire, sim.fire
    np.testing.assert_array_equal(f.velocity, e.velocity)
    assert f.velocity is not arrays["fire velocity"]
    assert (f.step, f.alpha, f.downhill, f.iterations) == (e.step, e.alpha, e.downhill,
                                                           e.iterations)
    assert type(f.downhill) is int and type(f.iterations) is int
    # the two runs go on alike
    np.testing.assert_array_equal(other.run(steps=30).positions, sim.run(steps=30).positions)


def test_apply_without_a_stop_reason_or_a_fire_velocity(stopped):
    _, arrays, meta = stopped
    meta = {**meta, "stop_reason": "quiescent"}
    del meta["stop_reason"]
    arrays = {k: v for k, v in arrays.items() if k != "fire velocity"}
    other = Simulation(fire_blob(), seed=3)
    other.data.stop_reason = "left over"
    checkpoint.apply(other, arrays, meta)
    assert other.stop_reason == "" and other.fire.velocity is None
    done = Simulation(fire_blob(), seed=3)
    checkpoint.apply(done, *checkpoint.capture(Simulation(fire_blob(), seed=3)))
    assert done.graph is None


def test_apply_takes_born_from_the_state(stopped):
    _, arrays, meta = stopped
    for born in (True, False):
        other = Simulation(fire_blob(), seed=3)
        checkpoint.apply(other, arrays, {**meta, "born": born})
        assert other.born is born


def test_a_fire_state_is_put_back_only_where_both_runs_settle_by_fire(stopped):
    _, arrays, meta = stopped
    dynamics = with_numerics(fire_blob(), settle="dynamics")
    plain = Simulation(dynamics, seed=3)
    checkpoint.apply(plain, arrays, meta)  # a fork that settles by dynamics instead
    assert plain.fire is None and plain.step == 90
    fire = Simulation(fire_blob(), seed=3)
    fresh = (fire.fire.step, fire.fire.alpha, fire.fire.iterations)
    checkpoint.apply(fire, {k: v for k, v in arrays.items() if k != "fire velocity"},
                     {**meta, "fire": None})
    assert (fire.fire.step, fire.fire.alpha, fire.fire.iterations) == fresh


def test_rkc_keeps_its_spectral_estimate_tied_to_the_restored_links():
    data = with_numerics(BLOB, method="rkc")
    sim = Simulation(data, seed=3)
    sim.run(steps=70, finish=False)
    arrays, meta = checkpoint.capture(sim)
    assert meta["integrator"]["scalars"]["_rho_key"] is True  # the estimate is this graph's
    other = Simulation(data, seed=3)
    checkpoint.apply(other, arrays, meta)
    assert other.integrator._rho_key is other.graph
    assert other.integrator._rho == sim.integrator._rho > 0


def test_checkpoints_are_stored_uncompressed(tmp_path, stopped):
    path = checkpoint.save(stopped[0], tmp_path / "c.npz")
    with zipfile.ZipFile(path) as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}


def test_a_restore_names_the_file_whose_arrays_are_damaged(tmp_path, stopped):
    path = tmp_path / "c.npz"
    checkpoint.save(stopped[0], path)
    with np.load(path) as data:
        kept = {k: data[k] for k in data.files if k != "column cell_type"}
    np.savez(path, **kept)
    with pytest.raises(CheckpointError, match=rf"^{re.escape(str(path))}: damaged cell state"):
        checkpoint.restore(Simulation(fire_blob(), seed=3), path)


def test_apply_refuses_other_columns_and_damaged_arrays(stopped):
    _, arrays, meta = stopped
    other = Simulation(fire_blob(), seed=3)
    with pytest.raises(CheckpointError, match=r"^here: its columns differ from this run's "
                       r"plugins' \(a plugin was added or removed since\)$"):
        checkpoint.apply(other, arrays, {**meta, "columns": meta["columns"][:-1]},
                         source="here")
    column = next(k for k in arrays if k.startswith("column "))
    short = {k: v for k, v in arrays.items() if k != column}
    with pytest.raises(CheckpointError, match=rf"^<state>: damaged cell state \(.*{column}"):
        checkpoint.apply(other, short, meta)
    bent = {**arrays, column: arrays[column][:3]}
    with pytest.raises(CheckpointError, match=r"^f.npz: damaged cell state \("):
        checkpoint.apply(other, bent, meta, source="f.npz")


def test_load_names_what_is_wrong_with_the_file(tmp_path, stopped):
    sim = stopped[0]
    missing = tmp_path / "none.npz"
    with pytest.raises(CheckpointError, match=rf"^{re.escape(str(missing))}: no checkpoint "
                       r"\(run with --checkpoint-every N to write one\)$"):
        checkpoint.load(missing)
    path = tmp_path / "c.npz"
    checkpoint.save(sim, path)
    arrays, meta = checkpoint.load(path)
    assert "meta" not in arrays and meta == checkpoint.capture(sim)[1]
    np.testing.assert_array_equal(arrays["positions"], sim.state.positions)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[:300])
    with pytest.raises(CheckpointError,
                       match=rf"^{re.escape(str(cut))}: not a readable checkpoint \("):
        checkpoint.load(cut)
    no_meta = tmp_path / "no_meta.npz"
    np.savez(no_meta, positions=np.zeros(3))
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        checkpoint.load(no_meta)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, meta=np.array(json.dumps({"format": 1})),
             x=np.array([{"a": 1}], dtype=object))
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        checkpoint.load(pickled)
    for wrong, name in (({"format": 2}, "v2"), ([1], "list"), ({}, "none")):
        other = tmp_path / f"{name}.npz"
        np.savez(other, meta=np.array(json.dumps(wrong)))
        with pytest.raises(CheckpointError, match=rf"^{re.escape(str(other))}: not a "
                           r"morphogen checkpoint of format 1$"):
            checkpoint.load(other)


def test_restore_takes_only_the_runs_own_checkpoint(tmp_path, stopped):
    sim = stopped[0]
    path = tmp_path / "c.npz"
    checkpoint.save(sim, path)
    with pytest.raises(CheckpointError, match=rf"^{re.escape(str(path))}: the checkpoint is "
                       r"of another genome or seed \(seed 3\); resume with the run's own "
                       r"genome file and --seed$"):
        checkpoint.restore(Simulation(fire_blob(), seed=4), path)
    changed = fire_blob()
    limits = changed["development"].setdefault("limits", {})
    limits["max_steps"] = limits.get("max_steps", 100) + 1
    with pytest.raises(CheckpointError, match="another genome or seed"):
        checkpoint.restore(Simulation(changed, seed=3), path)
    same = Simulation(fire_blob(), seed=3)
    checkpoint.restore(same, path)
    assert same.step == 90
    np.testing.assert_array_equal(same.state.positions, sim.state.positions)
