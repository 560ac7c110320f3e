"""The benchmarks' comparisons with a revision: what each side runs, and bad options."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from tool_module import TOOLS, load_tool


def test_bench_sa_against_runs_the_same_scenes_on_both_sides():
    bench = load_tool("bench_sa")
    args = bench.parse_args(["--against", "a7c946b", "--sizes", "1e5", "--steps", "200",
                             "--lattice", "fcc", "--jitter", "0.07"])
    child = bench.scene_args(args, Path("out/x"))
    assert child[:2] == ["--sizes", "100000"]
    for option, value in (("--steps", "200"), ("--lattice", "fcc"), ("--jitter", "0.07"),
                          ("--blob-repeats", "0"), ("--path-steps", "0"), ("--out", "out/x")):
        assert child[child.index(option) + 1] == value
    assert "--against" not in child and "--threads" not in child   # a revision may lack it
    with pytest.raises(SystemExit) as exc:
        bench.parse_args(["--against", "HEAD", "--repeats", "0"])
    assert exc.value.code == 2


def test_bench_evaluation_own_genome_needs_a_file_of_the_repository(tmp_path, capsys,
                                                                   monkeypatch):
    monkeypatch.syspath_prepend(str(TOOLS))
    bench = load_tool("bench_evaluation")
    outside = tmp_path / "mine.yaml"
    outside.write_text(Path("genomes/blob.yaml").read_text())
    with pytest.raises(SystemExit) as exc:
        bench.main(["--against", "HEAD", "--own-genome", "--genome", str(outside),
                    "--repeats", "1"])
    assert exc.value.code == 2
    assert "not a file of this repository" in capsys.readouterr().err
    assert sys.modules["morphogen_tools_bench_evaluation"] is bench
