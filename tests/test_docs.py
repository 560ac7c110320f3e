"""The README is a guide and the docs hold the studies; every command they show is valid."""

from __future__ import annotations

import importlib.util
import re
import shlex
from pathlib import Path

import pytest

from morphogen.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("*.md"))
ALL = [README, *PAGES]


def _shell_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, command) of every command in the file's ```sh blocks."""
    out, inside, pending, start = [], False, "", 0
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if line.startswith("```"):
            inside = line.strip() in ("```sh", "```bash") and not inside
            continue
        if not inside:
            continue
        if not pending:
            start = number
        pending += line.rstrip("\\").strip() + " "
        if line.rstrip().endswith("\\"):
            continue
        command = re.split(r"\s+#\s", pending.strip())[0].strip()
        pending = ""
        if command and not command.startswith("#"):
            out.append((start, command))
    return out


def _inline_commands(path: Path) -> list[tuple[int, str]]:
    """(line number, command) of inline code spans that run something: `.venv/bin/...`."""
    out = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        out += [(number, span) for span in re.findall(r"`(\.venv/bin/[^`]+)`", line)]
    return out


COMMANDS = [(p, n, c) for p in ALL for n, c in [*_shell_lines(p), *_inline_commands(p)]]


def test_the_readme_is_a_short_guide_linking_every_docs_page():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    for page in PAGES:
        assert f"](docs/{page.name})" in text, f"README does not link docs/{page.name}"
    assert "make demo" in text and "make test" in text


@pytest.mark.parametrize("path", ALL, ids=[p.name for p in ALL])
def test_every_relative_link_and_picture_exists(path):
    for target in re.findall(r"\]\(([^)\s]+)\)", path.read_text()):
        if re.match(r"^(https?:|mailto:|#)", target):
            continue
        assert (path.parent / target.split("#")[0]).exists(), f"{path.name}: {target}"


@pytest.mark.parametrize("path, line, command", COMMANDS,
                         ids=[f"{p.name}:{n}" for p, n, _ in COMMANDS])
def test_every_shown_command_is_valid(path, line, command):
    where = f"{path.name}:{line}: {command}"
    if "$" in command or "..." in command:  # a template (shell variables, elisions)
        return
    words = shlex.split(command.split(" > ")[0].split(" | ")[0])
    while words and "=" in words[0] and not words[0].startswith("-"):
        words.pop(0)  # VAR=value prefixes
    if not words:
        return
    program = words[0]
    if program.endswith("morphogen"):
        try:
            build_parser().parse_args(words[1:])
        except SystemExit as exc:
            raise AssertionError(f"{where}: bad arguments") from exc
    elif program.endswith("python") and words[1:2] == ["-m"]:
        assert importlib.util.find_spec(words[2]) is not None, where
    elif program.endswith("python"):
        script = ROOT / words[1]
        assert script.exists(), where
        source = script.read_text()
        for flag in (w.split("=")[0] for w in words[2:] if w.startswith("--")):
            assert flag in source, f"{where}: {script.name} has no flag {flag}"
    elif program in ("make",):
        targets = re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), re.M)
        assert all(t in targets for t in words[1:]), where


#: ``--set PATH=...``, ``--vary PATH+PATH=...``, ``--param PATTERN=...`` in a shown line
_GENOME_PATHS = re.compile(r"--(?:set|vary|param)[ =]['\"]?([^\s'\"=]+)")


def _shown_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of every line of the file's ```sh blocks and inline commands."""
    out, inside = [], False
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if line.startswith("```"):
            inside = line.strip() in ("```sh", "```bash") and not inside
            continue
        if inside:
            out.append((number, line))
        else:
            out += [(number, span) for span in re.findall(r"`(\.venv/bin/[^`]+)`", line)]
    return out


@pytest.mark.parametrize("path", ALL, ids=[p.name for p in ALL])
def test_every_genome_path_a_command_sets_is_a_version_2_path(path):
    from morphogen.migrate import migrate_path

    for number, line in _shown_lines(path):
        for paths in _GENOME_PATHS.findall(line):
            for one in paths.split("+"):
                v2 = migrate_path(one)
                assert v2 is None, f"{path.name}:{number}: {one} is a version-1 path ({v2})"
