"""One command at a time in an output folder (morphogen.folder_lock): a second
``run``, ``sweep`` or ``evolve`` into a folder that a live run holds is refused
(exit 2, the holder named), and a run killed with SIGKILL leaves no lock held.

The holder is a real ``morphogen run`` stopped at a step it reports
(tests/paused_run.py), so no timing decides what the test sees.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import paused_run

from morphogen import folder_lock
from morphogen.cli import main

ROOT = Path(__file__).resolve().parents[1]
BLOB = str(ROOT / "genomes" / "blob.yaml")


def test_a_folder_a_live_run_holds_is_refused_and_a_killed_run_frees_it(tmp_path, capsys):
    out = tmp_path / "out"
    run = ["run", BLOB, "--steps", "10", "--checkpoint-every", "2", "--quiet"]
    holder = paused_run.start(tmp_path / "marker", "step:5", [*run, "--out", str(out)])
    try:
        others = [[*run, "--out", str(out)], [*run, "--resume", str(out)],
                  ["sweep", BLOB, "--vary", "development.modules.body.sa.p=0.1", "--out", str(out)],
                  ["evolve", BLOB, "--budget", "4", "--out", str(out)]]
        for command in others:
            assert main(command) == 2, command
            err = capsys.readouterr().err
            flag = "--resume" if "--resume" in command else "--out"
            assert err.startswith(f"morphogen {command[0]}: {flag} {out}: another morphogen "
                                  f"command (pid {holder.pid}: "), err
            assert err.count("\n") == 1, err
        assert sorted(p.name for p in out.iterdir()) == [folder_lock.LOCK_NAME, "checkpoint.npz"]
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        assert holder.wait() == -signal.SIGKILL
    assert (out / folder_lock.LOCK_NAME).exists(), "the killed run's lock file is left"
    assert main([*run, "--resume", str(out)]) == 0, capsys.readouterr().err
    assert (out / "embryo.npz").exists()
    assert not (out / folder_lock.LOCK_NAME).exists(), "a finished run removes its lock file"


def test_a_refused_genome_leaves_no_folder_behind(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dimensions: 3\nmodules: {}\n")
    out = tmp_path / "never"
    assert main(["run", str(bad), "--out", str(out), "--quiet"]) == 2
    assert not out.exists()


def test_the_lock_is_taken_again_once_released(tmp_path):
    with folder_lock.hold(tmp_path / "a"):
        assert folder_lock.holder(tmp_path / "a").startswith(f"pid {os.getpid()}: ")
    with folder_lock.hold(tmp_path / "a"):
        pass
    assert not (tmp_path / "a").exists(), "the lock made the folder and left nothing in it"
