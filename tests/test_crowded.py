"""A crowded machine: runs and sweeps at once give what each gives alone, bit for bit.

``tools/crowded.py`` measures it at full size (8 quadruped runs with a walk and 2
sweeps; docs/reliability.md); these tests run it small.
"""

from __future__ import annotations

import pytest
from tool_module import load_tool

crowded = load_tool("crowded")


@pytest.mark.slow  # 16 processes: about 20 s of the machine
def test_eight_runs_at_once_give_what_each_gives_alone(tmp_path):
    report = crowded.crowded(tmp_path, runs=8, sweeps=0, genome="disc2d", physics=False,
                             steps=40)
    assert report["exit_codes_together"] == [0] * 8 and report["exit_codes_alone"] == [0] * 8
    assert report["equal"], report["differs"]


@pytest.mark.slow
def test_two_sweeps_beside_two_walks_give_what_each_gives_alone(tmp_path):
    report = crowded.crowded(tmp_path, runs=2, sweeps=2, genome="quadruped", physics=True)
    assert not report["failed"] and report["equal"], report


def test_a_differing_run_is_named(tmp_path):
    from morphogen.cli import main

    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        assert main(["run", "disc2d", "--steps", "20", "--seed", str(seed), "--quiet",
                     "--out", str(tmp_path / name)]) == 0
    assert crowded.same_run(tmp_path / "a", tmp_path / "b") == []
    assert "embryo positions" in crowded.same_run(tmp_path / "a", tmp_path / "c")
