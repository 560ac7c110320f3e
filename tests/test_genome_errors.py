"""Bad genomes: each gives a GenomeError / exit status 2 naming the file and field, no traceback.

Every malformed genome below is a blob (:data:`BLOB`, the shipped blob with its
defaults written out) with one thing broken, written to
``tmp_path`` as YAML text, and checked three ways: ``load_genome`` raises
``GenomeError`` whose message names the file and the field path (on a
``FILE:LINE: field.path: message`` line); ``morphogen validate`` and
``morphogen run`` exit 2 with that message on stderr. A few run as real
subprocesses to show no traceback reaches the terminal and that YAML Python
tags are never executed.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import morphogen
from morphogen.cli import main

GENOMES = Path(__file__).resolve().parents[1] / "genomes"
#: genomes/blob.yaml with the fields the cases break written out; the development
#: section last, so that text appended at two spaces lands in it
BLOB = """\
schema_version: 2
name: blob
description: A blob of 600 cells.
dimensions: 3
development:
  limits:
    max_steps: 3000
    max_cells: 600
    settle_speed: 0.001
  numerics:
    method: euler
    dt: 0.1
  modules:
    body:
      sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}
      division: {kind: random}
"""
SA_LINE = "sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}"
DIVISION = "division: {kind: random}"
BODY = "development.modules.body."   # the field paths of the blob's one module
BODY_RE = re.escape(BODY)
MARKER = "@MARKER@"  # replaced by a path in tmp_path: the file a Python tag would create

assert SA_LINE in BLOB and DIVISION in BLOB and "dimensions: 3\n" in BLOB


def swap(old: str, new: str, text: str = BLOB) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def sa(**values: str) -> str:
    """blob.yaml with some self-assembly parameters replaced (YAML text of the value)."""
    line = SA_LINE
    for key, value in values.items():
        line, n = re.subn(rf"\b{key}: [^,}}]+", f"{key}: {value}", line)
        assert n == 1, key
    return swap(SA_LINE, line)


def division(flow: str) -> str:
    return swap(DIVISION, f"division: {flow}")


# (id, YAML text or bytes, field path the message must name or None, fragment it must contain)
CASES = [
    ("dimensions-string", swap("dimensions: 3", 'dimensions: "three"'), "dimensions", "'three'"),
    ("dimensions-4", swap("dimensions: 3", "dimensions: 4"), "dimensions", "2 or 3"),
    ("dimensions-bool", swap("dimensions: 3", "dimensions: true"), "dimensions", "2 or 3"),
    ("missing-modules", BLOB.split("  modules:")[0], "development.modules", "required"),
    ("empty-modules", BLOB.split("  modules:")[0] + "  modules: {}\n", "development.modules",
     "at least 1"),
    ("modules-list", swap("    body:\n", "    - body:\n"), "development.modules",
     "dictionary"),
    ("null-sa", swap(SA_LINE, "sa:"), BODY + "sa", "got None"),
    ("r_e-left-out-above-r_c", sa(r_c="1.05").replace(" r_e: 1.0,", ""), BODY + "sa.r_c",
     "less than r_e = 1.0"),
    ("r_c-equals-r_e", sa(r_c="1.0"), BODY + "sa.r_c", "less than r_e"),
    ("r_c-above-r_e", sa(r_c="1.2"), BODY + "sa.r_c", "0 < r_c < r_e < r_0 <= d"),
    ("r_e-above-r_0", sa(r_e="1.3"), BODY + "sa.r_e", "less than r_0"),
    ("r_0-above-d", sa(r_0="1.5"), BODY + "sa.r_0", "at most d"),
    ("nan", sa(p=".nan"), BODY + "sa.p", "finite"),
    ("infinity", sa(delta=".inf"), BODY + "sa.delta", "finite"),
    ("minus-infinity-dt", swap("dt: 0.1", "dt: -.inf"), "development.numerics.dt", "finite"),
    ("negative-p", sa(p="-0.1"), BODY + "sa.p", "greater than or equal to 0"),
    ("p-above-1", sa(p="1.5"), BODY + "sa.p", "less than or equal to 1"),
    ("delta-0", sa(delta="0"), BODY + "sa.delta", "greater than 0"),
    ("string-for-number", sa(d='"wide"'), BODY + "sa.d", "'wide'"),
    ("fractional-int", swap("max_steps: 3000", "max_steps: 2.5"), "development.limits.max_steps",
     "integer"),
    ("max_cells-0", swap("max_cells: 600", "max_cells: 0"), "development.limits.max_cells", "1"),
    ("unknown-method", swap("method: euler", "method: rk4"), "development.numerics.method",
     "'euler'"),
    ("unknown-module-plugin", BLOB + "      behaviours: {teleport: {}}\n",
     BODY + "behaviours.teleport", "not a known plugin"),
    ("unknown-genome-plugin", BLOB + "  behaviours:\n    teleport:\n",
     "development.behaviours.teleport", "not a known plugin"),
    ("plugin-typo", BLOB + "      behaviours: {adhesio: {}}\n",
     BODY + "behaviours.adhesio", "did you mean 'adhesion'"),
    ("unknown-top-level-key", BLOB + "colour: red\n", "colour", "unknown key"),
    ("unknown-sa-key", swap("r_e:", "r_eq:"), BODY + "sa.r_eq", "did you mean 'r_e'"),
    ("unknown-division-key", division("{kind: random, vector: [1, 0, 0]}"),
     BODY + "division.vector", "unknown key"),
    ("positions-wrong-length", BLOB + "  start:\n    positions: [[0, 0, 0], [1, 0]]\n",
     "development.start.positions.1", "expected 3"),
    ("positions-empty", BLOB + "  start:\n    positions: []\n",
     "development.start.positions", "at least 1"),
    ("start-module-missing", BLOB + "  start:\n    module: head\n",
     "development.start.module", "'head'"),
    ("vector-wrong-length", division("{kind: fixed, vector: [1, 0]}"),
     BODY + "division.vector", "expected 3"),
    ("vector-zero", division("{kind: fixed, vector: [0, 0, 0]}"),
     BODY + "division.vector", "not be zero"),
    ("vector-nan", division("{kind: fixed, vector: [.nan, 0, 1]}"),
     BODY + "division.vector.0", "finite"),
    ("division-kind-unknown", division("{kind: spiral}"), BODY + "division", "'spiral'"),
    ("division-kind-missing", division("{vector: [1, 0, 0]}"), BODY + "division", "kind"),
    ("empty-file", "", None, "empty"),
    ("only-a-comment", "# a genome, some day\n", None, "empty"),
    ("unbalanced-brackets", swap(DIVISION, "division: {kind: random"), None,
     "not valid genome YAML"),
    ("tab-indentation", swap("    division", "\tdivision"), None, "tabs"),
    ("python-tag", swap("name: blob", f'name: !!python/object/apply:os.system ["touch {MARKER}"]'),
     None, "!!python"),
    ("python-tag-alone", f'!!python/object/apply:os.system ["touch {MARKER}"]\n', None,
     "!!python"),
    ("custom-tag", swap("dimensions: 3", "dimensions: !three 3"), None, "tag"),
    ("duplicate-key", BLOB + "dimensions: 2\n", None, "duplicate key 'dimensions'"),
    ("duplicate-key-in-flow", sa(k="1.0, k: 2.0"), None, "duplicate key 'k'"),
    ("list-as-key", BLOB + "[1, 2]: x\n", None, "key must be a plain name"),
    ("two-documents", BLOB + "---\nname: again\n", None, "single document"),
    ("top-level-list", "- dimensions: 3\n- modules: {}\n", None, "must be a mapping"),
    ("top-level-scalar", "blob\n", None, "must be a mapping"),
    ("not-utf8", b"dimensions: 3\nname: \xff\xfe\n", None, "UTF-8"),
]

assert len({c[0] for c in CASES}) == len(CASES) >= 18


def write_case(tmp_path: Path, case_id: str, content: str | bytes) -> Path:
    path = tmp_path / f"{case_id}.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content.replace(MARKER, str(tmp_path / "EXECUTED")), encoding="utf-8")
    return path


def check_message(message: str, path: Path, field: str | None, fragment: str) -> None:
    assert str(path) in message
    assert fragment in message, message
    assert "Traceback" not in message
    if field is not None:
        # one problem line: FILE:LINE: field.path: message
        line = re.compile(rf"^\s*{re.escape(str(path))}:\d+: {re.escape(field)}: \S", re.M)
        assert line.search(message), message


@pytest.fixture(params=CASES, ids=[c[0] for c in CASES])
def bad(request, tmp_path):
    case_id, content, field, fragment = request.param
    path = write_case(tmp_path, case_id, content)
    yield path, field, fragment
    assert not (tmp_path / "EXECUTED").exists(), "a YAML Python tag was executed"


def test_load_genome_raises_genome_error(bad):
    path, field, fragment = bad
    with pytest.raises(morphogen.GenomeError) as info:
        morphogen.load_genome(path)
    assert isinstance(info.value, ValueError)
    check_message(str(info.value), path, field, fragment)


def test_validate_exits_2(bad, capsys):
    path, field, fragment = bad
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    check_message(err, path, field, fragment)


def test_run_exits_2(bad, capsys, tmp_path):
    path, field, fragment = bad
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "out")]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("morphogen run: ")
    check_message(err, path, field, fragment)
    assert not (tmp_path / "out").exists()


#: (case, command) run as real subprocesses: every case runs through ``main`` in-process
#: above; these show the console's exit status and stderr, and that no tag is executed
SUBPROCESS_CASES = [("python-tag", "validate"), ("python-tag-alone", "run"),
                    ("unbalanced-brackets", "run"), ("empty-file", "validate"),
                    ("r_c-equals-r_e", "run"), ("dimensions-string", "validate")]


@pytest.mark.parametrize(("case_id", "command"), SUBPROCESS_CASES,
                         ids=[f"{case}-{command}" for case, command in SUBPROCESS_CASES])
def test_command_line_exits_2_without_traceback(case_id, command, tmp_path):
    _, content, field, fragment = next(c for c in CASES if c[0] == case_id)
    path = write_case(tmp_path, case_id, content)
    proc = subprocess.run([sys.executable, "-m", "morphogen.cli", command, str(path)],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    check_message(proc.stderr, path, field, fragment)
    assert not (tmp_path / "EXECUTED").exists(), "a YAML Python tag was executed"


def test_validate_reports_every_bad_file_and_every_problem(tmp_path, capsys):
    two = write_case(tmp_path, "two-problems", sa(p="-1", delta="0"))
    nan = write_case(tmp_path, "nan", sa(r_0=".nan"))
    empty = write_case(tmp_path, "empty", "")
    files = [GENOMES / "blob.yaml", two, nan, GENOMES / "disc2d.yaml", empty]
    assert main(["validate", *map(str, files)]) == 2
    out, err = capsys.readouterr()
    assert out.splitlines() == [f"{GENOMES / 'blob.yaml'}: ok", f"{GENOMES / 'disc2d.yaml'}: ok"]
    assert f"{two}: 2 problems in genome" in err
    assert re.search(rf"{re.escape(str(two))}:\d+: {BODY_RE}sa\.p: .*\(got -1\)", err)
    assert re.search(rf"{re.escape(str(two))}:\d+: {BODY_RE}sa\.delta: .*\(got 0\)", err)
    assert re.search(rf"{re.escape(str(nan))}:\d+: {BODY_RE}sa\.r_0: .*finite", err)
    assert f"{empty}: the file is empty" in err
    assert "Traceback" not in err

    with pytest.raises(morphogen.GenomeError) as info:
        morphogen.load_genome(two)
    assert len(info.value.problems) == 2
    assert info.value.source == str(two)


def test_validate_good_files_print_ok(capsys):
    files = [str(GENOMES / "blob.yaml"), str(GENOMES / "disc2d.yaml")]
    assert main(["validate", *files]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines() == [f"{f}: ok" for f in files]
    assert err == ""


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.mark.parametrize(("text", "needle", "field"), [
    (swap("dimensions: 3", "dimensions: 4"), "dimensions: 4", "dimensions"),
    (swap(SA_LINE, "sa:\n        d: 1.4\n        r_c: 1.0\n        r_e: 1.0\n"
          "        r_0: 1.15\n        p: 0.05\n        delta: 0.5"), "r_c: 1.0",
     BODY + "sa.r_c"),
    (swap(SA_LINE, "sa:\n        d: 1.4\n        r_c: 0.6\n        r_e: 1.0\n"
          "        r_0: 1.15\n        p: 7\n        delta: 0.5"), "p: 7",
     BODY + "sa.p"),
    (BLOB + "  start:\n    positions:\n      - [0, 0, 0]\n      - [1, 0]\n", "- [1, 0]",
     "development.start.positions.1"),
    (BLOB + "  start:\n    module: head\n", "module: head", "development.start.module"),
], ids=["top-level", "nested-block", "nested-range", "list-item", "cross-field"])
def test_field_error_gives_its_line(tmp_path, text, needle, field):
    path = write_case(tmp_path, "lines", text)
    with pytest.raises(morphogen.GenomeError) as info:
        morphogen.load_genome(path)
    assert f"{path}:{line_of(text, needle)}: {field}: " in str(info.value), str(info.value)


def test_syntax_error_gives_its_line(tmp_path):
    text = BLOB + "dimensions: 2\n"
    path = write_case(tmp_path, "dup", text)
    with pytest.raises(morphogen.GenomeError, match=rf"line {line_of(text, 'dimensions: 2')},"):
        morphogen.load_genome(path)


def test_valid_genome_as_dict_loads():
    data = yaml.safe_load(BLOB)
    genome = morphogen.load_genome(data)
    assert genome.dimensions == 3
    assert genome.module_names == ("body",)
    assert genome.modules["body"].sa.r_c == 0.6
    assert genome.development.limits.max_cells == 600


def test_bad_dict_names_the_field():
    data = yaml.safe_load(sa(r_c="1.0"))
    with pytest.raises(morphogen.GenomeError,
                       match=r"<genome mapping>: development\.modules\.body\.sa\.r_c: must be less "
                       r"than r_e"):
        morphogen.load_genome(data)
    with pytest.raises(morphogen.GenomeError, match="must be a mapping"):
        morphogen.load_genome([data])  # type: ignore[arg-type]


def test_missing_file_is_named(tmp_path, capsys):
    missing = tmp_path / "no-such-genome.yaml"
    with pytest.raises(morphogen.GenomeError, match=r"no-such-genome\.yaml: no such file"):
        morphogen.load_genome(missing)
    with pytest.raises(morphogen.GenomeError, match=r"no-such-genome\.yaml: no such file"):
        morphogen.load_genome(str(missing))
    assert main(["validate", str(missing)]) == 2
    assert main(["run", str(missing), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("no-such-genome.yaml: no such file") == 2
    assert "Traceback" not in err


def test_directory_is_not_a_genome(tmp_path):
    with pytest.raises(morphogen.GenomeError, match=re.escape(str(tmp_path))):
        morphogen.load_genome(tmp_path)


def test_yaml_merge_keys_are_plain_data(tmp_path):
    text = swap(f"    {SA_LINE}\n", f"    sa: &sa {SA_LINE[4:]}\n") + (
        "    head:\n      sa: {<<: *sa, r_c: 0.5}\n")
    genome = morphogen.load_genome(write_case(tmp_path, "merge", text))
    assert genome.modules["head"].sa.r_c == 0.5
    assert genome.modules["head"].sa.d == 1.4

    duplicated = text.replace("r_c: 0.5}", "r_c: 0.5, r_c: 0.4}")
    with pytest.raises(morphogen.GenomeError, match="duplicate key 'r_c'"):
        morphogen.load_genome(write_case(tmp_path, "merge-dup", duplicated))
