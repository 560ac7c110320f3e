"""Checkpoints: a run killed with SIGKILL and resumed grows the uninterrupted run's embryo."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import paused_run
import pytest
import yaml

import morphogen
from morphogen import checkpoint, folder_lock
from morphogen.cli import main
from morphogen.scheduler import Simulation

ROOT = Path(__file__).resolve().parents[1]
QUADRUPED = str(ROOT / "genomes" / "quadruped.yaml")
KILLED_SEED = "7"  # the seed of 0-15 that grows in fewest steps (891)
KILLED_STEPS = 891
VOLATILE = {"timings", "timings_s", "time", "wall_seconds"}  # measurements, not results


def _same_embryo(a: Path, b: Path) -> None:
    with np.load(a / "embryo.npz") as x, np.load(b / "embryo.npz") as y:
        assert sorted(x.files) == sorted(y.files)
        for name in x.files:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert _without_wall_times(sa) == _without_wall_times(sb)


@pytest.mark.parametrize("genome, settle, every", [
    ("genomes/gradients.yaml", "dynamics", 25),
    ("genomes/blob.yaml", "fire", 40),
    ("genomes/disc2d.yaml", "dynamics", 30),
])
def test_a_resumed_run_is_the_uninterrupted_run_in_process(tmp_path, genome, settle, every):
    data = yaml.safe_load((ROOT / genome).read_text())
    data["development"].setdefault("numerics", {})["settle"] = settle
    whole = Simulation(data, seed=3).run()
    path = tmp_path / "checkpoint.npz"
    stopped = Simulation(data, seed=3)
    stopped.run(steps=2 * every + 7, checkpoint_every=every, checkpoint_path=str(path))
    resumed = Simulation(data, seed=3)
    checkpoint.restore(resumed, path)
    assert resumed.step == 2 * every
    embryo = resumed.run()
    np.testing.assert_array_equal(embryo.positions, whole.positions)
    np.testing.assert_array_equal(embryo.links, whole.links)
    for name, column in whole.columns.items():
        np.testing.assert_array_equal(embryo.columns[name], column, err_msg=name)
    assert (embryo.step, embryo.stop_reason) == (whole.step, whole.stop_reason)
    assert embryo.numerics == whole.numerics


def test_rkc_resumes_with_its_spectral_estimate(tmp_path):
    data = yaml.safe_load((ROOT / "genomes" / "blob.yaml").read_text())
    data["development"]["numerics"] = {"method": "rkc", "dt": 0.5}
    data["development"].setdefault("limits", {})["max_cells"] = 200
    whole = Simulation(data, seed=1).run(steps=160)
    path = tmp_path / "c.npz"
    Simulation(data, seed=1).run(steps=110, checkpoint_every=50, checkpoint_path=str(path))
    resumed = Simulation(data, seed=1)
    checkpoint.restore(resumed, path)
    embryo = resumed.run(steps=160)
    np.testing.assert_array_equal(embryo.positions, whole.positions)
    assert embryo.numerics == whole.numerics


def _args(out: Path, *extra: str) -> list[str]:
    return ["run", QUADRUPED, "--seed", KILLED_SEED, "--out", str(out), "--quiet", *extra]


def _cli(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "morphogen.cli", *_args(out, *extra)]


def kill_9_at(when: str, marker: Path, args: list[str]) -> None:
    """Run ``morphogen ARGS`` until it reports ``when`` (``step:N`` or ``frame:N``, see
    tests/paused_run.py), where it waits, and SIGKILL it there."""
    proc = paused_run.start(marker, when, args)
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL, "the run was not killed"


def _checkpoint_step(path: Path) -> int:
    with np.load(path, allow_pickle=False) as data:
        return int(json.loads(str(data["meta"]))["step"])


def _stray(folder: Path) -> list[Path]:
    """Temporary files left in ``folder`` (the lock file of a killed run is not one:
    the next run takes it)."""
    return [p for p in folder.glob(".*") if p.name != folder_lock.LOCK_NAME]


def test_kill_9_at_a_random_point_then_resume_gives_the_same_embryo(tmp_path):
    reference = tmp_path / "whole"
    subprocess.run(_cli(reference), check=True, capture_output=True)
    every = 40
    rng = np.random.default_rng(0)
    step = int(rng.integers(every + 1, KILLED_STEPS))  # after the first checkpoint
    step += step % every == 0                           # and not at one: steps are lost
    out = tmp_path / "killed"  # one kill a run; the physical-phase test kills another
    kill_9_at(f"step:{step}", tmp_path / "marker", _args(out, "--checkpoint-every", str(every)))
    assert _checkpoint_step(out / checkpoint.FILE_NAME) == step // every * every
    assert not _stray(out), "no half-written temporary file is left as good"
    resumed = subprocess.run([sys.executable, "-m", "morphogen.cli", "run", QUADRUPED,
                              "--seed", KILLED_SEED, "--resume", str(out), "--quiet"],
                             capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    _same_embryo(out, reference)


def test_a_damaged_or_foreign_checkpoint_exits_2(tmp_path, capsys):
    genome = str(ROOT / "genomes" / "blob.yaml")
    out = tmp_path / "run"
    assert main(["run", genome, "--out", str(out), "--quiet", "--steps", "60",
                 "--checkpoint-every", "50"]) == 0
    path = out / checkpoint.FILE_NAME
    assert main(["run", genome, "--seed", "5", "--resume", str(out), "--quiet"]) == 2
    assert "another genome or seed" in capsys.readouterr().err
    path.write_bytes(path.read_bytes()[:200])
    assert main(["run", genome, "--resume", str(out), "--quiet"]) == 2
    assert "not a readable checkpoint" in capsys.readouterr().err
    assert main(["run", genome, "--resume", str(tmp_path / "nowhere"), "--quiet"]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["run", genome, "--checkpoint-every", "5", "--quiet"]) == 2


def test_a_run_recorded_with_rerun_resumes_without_its_recording(tmp_path):
    pytest.importorskip("rerun")
    genome = str(ROOT / "genomes" / "blob.yaml")
    whole, out = tmp_path / "whole", tmp_path / "recorded"
    assert main(["run", genome, "--steps", "30", "--out", str(whole), "--quiet"]) == 0
    kill_9_at("step:15", tmp_path / "marker",
              ["run", genome, "--steps", "30", "--checkpoint-every", "10", "--out", str(out),
               "--rerun", str(out / "blob.rrd"), "--quiet"])
    assert _checkpoint_step(out / checkpoint.FILE_NAME) == 10
    assert not (out / "blob.rrd").exists(), "a cut recording is not left under its name"
    assert main(["run", genome, "--steps", "30", "--resume", str(out), "--quiet"]) == 0
    with np.load(out / "embryo.npz") as x, np.load(whole / "embryo.npz") as y:
        for name in x.files:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)


def test_checkpoints_hold_no_pickles(tmp_path):
    sim = Simulation(str(ROOT / "genomes" / "blob.yaml"), seed=0)
    sim.run(steps=31, checkpoint_every=30, checkpoint_path=str(tmp_path / "c.npz"))
    with np.load(tmp_path / "c.npz", allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)
    assert morphogen.develop(str(ROOT / "genomes" / "blob.yaml"), seed=0, steps=30).step == 30


def _without_wall_times(summary: dict) -> dict:
    summary = {k: v for k, v in summary.items() if k not in VOLATILE}
    if "physics" in summary:
        summary["physics"] = {k: v for k, v in summary["physics"].items() if k not in VOLATILE}
    return summary


def test_kill_9_in_the_physical_phase_then_resume_gives_the_same_behaviour(tmp_path):
    pytest.importorskip("pybullet")
    physics = ["--physics", "floor", "--seconds", "3"]
    reference = tmp_path / "whole"
    subprocess.run(_cli(reference, *physics), check=True, capture_output=True)
    out = tmp_path / "killed"
    kill_9_at("frame:100", tmp_path / "marker",
              _args(out, "--checkpoint-every", "300", *physics))
    assert (out / "embryo.npz").exists() and not (out / "physics.npz").exists(), \
        "the kill was meant to land in the physical phase"
    assert not _stray(out)
    resumed = subprocess.run([sys.executable, "-m", "morphogen.cli", "run", QUADRUPED,
                              "--seed", KILLED_SEED, "--resume", str(out), "--quiet", *physics],
                             capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    _same_embryo(out, reference)
    a, b = (json.loads((d / "summary.json").read_text()) for d in (out, reference))
    assert _without_wall_times(a) == _without_wall_times(b)
    with np.load(out / "physics.npz") as x, np.load(reference / "physics.npz") as y:
        for name in x.files:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)
