"""The README is a guide and the docs hold the studies; every command they show is valid."""

from __future__ import annotations

import argparse
import functools
import importlib.util
import inspect
import re
import shlex
import sys
from pathlib import Path
from typing import Any, NoReturn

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


class _Parsed(Exception):
    """Raised in place of a tool's argument parsing, carrying its parser."""


@functools.cache
def _tool_module(script: Path) -> Any:
    """The tool ``script`` imported as a module (its ``main`` not called)."""
    spec = importlib.util.spec_from_file_location(f"shown_{script.stem}", script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _tool_parse(script: Path, args: list[str], *, parse: bool) -> argparse.ArgumentParser:
    """Call the tool's ``main`` with ``args`` up to its argument parsing, and return the
    parser it parses with; with ``parse``, the arguments are parsed first (a bad one
    exits 2). The tool itself does not run."""
    original = argparse.ArgumentParser.parse_args

    def stop(parser: argparse.ArgumentParser, given: Any = None, *rest: Any) -> NoReturn:
        if parse:
            original(parser, given, *rest)
        raise _Parsed(parser)

    main = _tool_module(script).main
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(argparse.ArgumentParser, "parse_args", stop)
        patch.setattr(sys, "argv", [str(script), *args])
        try:
            main(args) if inspect.signature(main).parameters else main()
        except _Parsed as parsed:
            return parsed.args[0]
    raise AssertionError(f"{script.name}: main() parses no arguments")


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for action in parser._actions for s in action.option_strings}


#: A shell variable in a shown command: ``$AXES`` (flags set on the lines before) or
#: ``$G`` inside a value.
_VARIABLE = re.compile(r"\$\{?\w+\}?")


@pytest.mark.parametrize("path, line, command", COMMANDS,
                         ids=[f"{p.name}:{n}" for p, n, _ in COMMANDS])
def test_every_shown_command_is_valid(path, line, command):
    """Each shown command's arguments parse with the real parser of the command or tool;
    one with an elision (``...``) or a shell variable standing for flags has each of its
    flags checked against that parser instead."""
    where = f"{path.name}:{line}: {command}"
    words = shlex.split(command.split(" > ")[0].split(" | ")[0].strip("()"))
    while words and (("=" in words[0] and not words[0].startswith("-"))
                     or words[0] in ("cd", "&&") or words[0].startswith("/tmp")):
        words.pop(0)  # VAR=value prefixes, a (cd DIR && ...) subshell's cd
    if not words or command.strip() == "...":
        return  # a variable assigned flags (their paths: the next test) or an elision alone
    program = _VARIABLE.sub("", words[0])
    partial = "..." in words or any(_VARIABLE.fullmatch(w) for w in words[1:])
    args = [_VARIABLE.sub("X", w) for w in words[1:] if w != "..." and not _VARIABLE.fullmatch(w)]
    if program.endswith("morphogen"):
        parser = build_parser()
        if partial:
            sub = parser._subparsers._group_actions[0].choices[args[0]]  # type: ignore[union-attr]
            unknown = [a.split("=")[0] for a in args if a.startswith("--")
                       and a.split("=")[0] not in _flags(sub)]
            assert not unknown, f"{where}: no flag {unknown}"
            return
        try:
            parser.parse_args(args)
        except SystemExit as exc:
            raise AssertionError(f"{where}: bad arguments") from exc
    elif program.endswith("python") and args[:1] == ["-m"]:
        assert importlib.util.find_spec(args[1]) is not None, where
    elif program.endswith("python"):
        script = ROOT / args[0]
        assert script.exists(), where
        if partial:
            flags = _flags(_tool_parse(script, [], parse=False))
            unknown = [a.split("=")[0] for a in args[1:] if a.startswith("--")
                       and a.split("=")[0] not in flags]
            assert not unknown, f"{where}: {script.name} has no flag {unknown}"
            return
        try:
            _tool_parse(script, args[1:], parse=True)
        except SystemExit as exc:
            raise AssertionError(f"{where}: bad arguments for {script.name}") from exc
    elif program == "make":
        targets = re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), re.M)
        assert all(t in targets for t in args), where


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
