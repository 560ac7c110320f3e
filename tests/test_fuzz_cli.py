"""Bad command lines and broken input files exit 2 and name the flag or the file."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphogen.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
BLOB = str(ROOT / "genomes" / "blob.yaml")
QUADRUPED = str(ROOT / "genomes" / "quadruped.yaml")

VARY = "development.modules.body.behaviours.gradients.g_max=2,3"

#: (command line before the flag, flag, bad values): every one must exit 2 naming the flag
BAD = [
    (["run", BLOB], "--seed", ["abc", "1.5", ""]),
    (["run", BLOB], "--steps", ["0", "-4", "x"]),
    (["run", BLOB, "--out", "{tmp}"], "--checkpoint-every", ["0", "-1", "ten"]),
    (["run", BLOB], "--seconds", ["abc"]),
    (["run", BLOB], "--rerun", ["file.txt"]),
    (["run", BLOB, "--png", "{tmp}/x.png", "--steps", "3"], "--color-by", ["no_such_column"]),
    (["run", QUADRUPED, "--out", "{tmp}"], "--physics", ["no_such_scene"]),
    (["sweep", QUADRUPED, "--out", "{tmp}"], "--repeats", ["0", "-2", "many"]),
    (["sweep", QUADRUPED, "--out", "{tmp}"], "--workers", ["0", "x"]),
    (["sweep", QUADRUPED, "--out", "{tmp}"], "--seconds", ["0", "-1", "x"]),
    (["sweep", QUADRUPED, "--out", "{tmp}"], "--vary", ["no.such.path=1,2", "=1", "x"]),
    (["sweep", QUADRUPED, "--out", "{tmp}", "--vary", VARY], "--task", ["no_such_task"]),
    (["sweep", QUADRUPED, "--out", "{tmp}", "--vary", VARY], "--fitness", ["no_such_fitness"]),
    (["evolve", QUADRUPED, "--out", "{tmp}"], "--budget", ["0", "-3", "x"]),
    (["evolve", QUADRUPED, "--out", "{tmp}", "--budget", "4"], "--population", ["0", "1", "x"]),
    (["evolve", QUADRUPED, "--out", "{tmp}", "--budget", "4"], "--sigma", ["0", "-1", "x"]),
    (["evolve", QUADRUPED, "--out", "{tmp}", "--budget", "4"], "--param", ["no.such.*", "x=1"]),
    (["view"], "--web-port", ["70000", "-1", "x"]),
]
CASES = [(before, flag, value) for before, flag, values in BAD for value in values]


@pytest.mark.parametrize("before, flag, value", CASES,
                         ids=[f"{b[0]} {f} {v!r}" for b, f, v in CASES])
def test_a_bad_flag_value_exits_2_naming_the_flag(tmp_path, capsys, before, flag, value):
    argv = [a.replace("{tmp}", str(tmp_path / "out")) for a in before]
    if argv == ["view"]:
        recording = tmp_path / "r.rrd"
        recording.write_bytes(b"")
        argv.append(str(recording))
    code = _exit_code([*argv, flag, value, "--quiet"] if argv[0] != "view"
                      else [*argv, flag, value])
    err = capsys.readouterr().err
    assert code == 2, err
    assert flag in err or flag.lstrip("-") in err, err


def _exit_code(argv: list[str]) -> int:
    """The CLI's exit status (argparse's own errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


NUMERIC = [("run", "--seed"), ("run", "--steps"), ("sweep", "--repeats"),
           ("evolve", "--budget"), ("sweep", "--seconds")]


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.sampled_from(NUMERIC), st.text(alphabet="abcxyz.-+e ", min_size=1, max_size=6))
def test_non_numbers_for_numeric_flags_are_refused_by_the_parser(case, junk):
    command, flag = case
    try:
        float(junk)
        return  # a number after all
    except ValueError:
        pass
    parser = build_parser()
    with pytest.raises(SystemExit) as exit_info:
        parser.parse_args([command, BLOB, "--out", "x", flag, junk])
    assert exit_info.value.code == 2


def _truncate(path: Path, keep: int) -> None:
    path.write_bytes(path.read_bytes()[:keep])


def test_a_truncated_recording_exits_2_naming_it(tmp_path, capsys):
    pytest.importorskip("rerun")
    out = tmp_path / "rec.rrd"
    assert main(["run", BLOB, "--steps", "20", "--quiet", "--rerun", str(out)]) == 0
    capsys.readouterr()
    size = out.stat().st_size
    for keep in (300, size // 2):
        _truncate(out, keep)
        assert main(["view", str(out), "--web"]) == 2
        assert f"{out}: a damaged or truncated Rerun recording" in capsys.readouterr().err


def test_a_truncated_or_garbled_sweep_table_is_resumed_or_refused_naming_it(tmp_path, capsys,
                                                                            client):
    out = tmp_path / "sweep"
    argv = ["sweep", QUADRUPED, "--task", "walk", "--seconds", "0.2", "--repeats", "1",
            "--scheduler", client.scheduler.address, "--quiet", "--no-plots", "--out", str(out),
            "--vary", "development.modules.body.behaviours.gradients.g_max=2,3"]
    assert main(argv) == 0
    table = out / "results.csv"
    whole = table.read_bytes()
    _truncate(table, len(whole) - 7)                     # killed mid-row: resumed
    assert main([*argv, "--resume"]) == 0
    assert table.read_bytes().count(b"\n") == whole.count(b"\n")
    table.write_bytes(b"\x00\xff garbage, not a table\n")  # damaged: refused
    assert main([*argv, "--resume"]) == 2
    assert "results.csv" in capsys.readouterr().err
    (out / "sweep.json").write_text("{ not json")
    assert main([*argv, "--resume"]) == 2
    assert "sweep.json" in capsys.readouterr().err
