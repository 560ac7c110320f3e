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


def test_alternating_takes_the_statistic_asked_for(tmp_path):
    """Runs alternate revision, working tree, revision, ...; the median or the fastest
    of each side's runs is reported."""
    same = load_tool("same_embryos")
    counter = tmp_path / "runs"
    counter.write_text("0")
    code = ("import json, pathlib, sys\n"
            "p = pathlib.Path(sys.argv[2]); k = int(p.read_text()); p.write_text(str(k + 1))\n"
            "print(json.dumps({'t': [5.0, 1.0, 3.0, 2.0, 4.0, 9.0][k]}))\n")
    genome = str(tmp_path / "g.yaml")
    runs = {}
    for name, statistic in (("median", None), ("fastest", min)):
        counter.write_text("0")
        kwargs = {} if statistic is None else {"statistic": statistic}
        runs[name] = same.alternating(code, genome, 3, tmp_path, tmp_path,
                                      extra=(str(counter),), **kwargs)
    assert runs["median"] == {"revision": {"t": 4.0}, "working tree": {"t": 2.0}}
    assert runs["fastest"] == {"revision": {"t": 3.0}, "working tree": {"t": 1.0}}
