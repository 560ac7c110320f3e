"""Checkpoints: a run killed with SIGKILL and resumed grows the uninterrupted run's embryo."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import morphogen
from morphogen import checkpoint
from morphogen.cli import main
from morphogen.scheduler import Simulation

ROOT = Path(__file__).resolve().parents[1]
QUADRUPED = str(ROOT / "genomes" / "quadruped.yaml")
KILLED_SEED = "7"  # the seed of 0-15 that grows in fewest steps (891)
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
    data.setdefault("numerics", {})["settle"] = settle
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
    data["numerics"] = {"method": "rkc", "dt": 0.5}
    data["run"]["max_cells"] = 200
    whole = Simulation(data, seed=1).run(steps=160)
    path = tmp_path / "c.npz"
    Simulation(data, seed=1).run(steps=110, checkpoint_every=50, checkpoint_path=str(path))
    resumed = Simulation(data, seed=1)
    checkpoint.restore(resumed, path)
    embryo = resumed.run(steps=160)
    np.testing.assert_array_equal(embryo.positions, whole.positions)
    assert embryo.numerics == whole.numerics


def _cli(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "morphogen.cli", "run", QUADRUPED, "--seed", KILLED_SEED,
            "--out", str(out), "--quiet", *extra]


def test_kill_9_at_a_random_point_then_resume_gives_the_same_embryo(tmp_path):
    reference = tmp_path / "whole"
    subprocess.run(_cli(reference), check=True, capture_output=True)
    rng = np.random.default_rng(0)
    out = tmp_path / "killed"  # one kill a run; the physical-phase test kills another
    proc = subprocess.Popen(_cli(out, "--checkpoint-every", "40"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    marker = out / checkpoint.FILE_NAME
    deadline = time.monotonic() + 120
    while not marker.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(float(rng.uniform(0.0, 1.5)))
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert marker.exists()
    assert not list(out.glob(".*")), "no half-written temporary file is left as good"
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
    proc = subprocess.Popen(_cli(out, "--checkpoint-every", "300", *physics),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (out / "embryo.npz").exists() and time.monotonic() < deadline \
            and proc.poll() is None:
        time.sleep(0.01)
    time.sleep(0.3)  # inside the physical phase (3 s of it take about a second)
    killed_in_physics = proc.poll() is None and not (out / "physics.npz").exists()
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert killed_in_physics, "the kill was meant to land in the physical phase"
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
