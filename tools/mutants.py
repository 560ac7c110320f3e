"""Mutation testing with mutmut 3, one module at a time (``make mutants``).

    .venv/bin/python tools/mutants.py                        # every module of the table
    .venv/bin/python tools/mutants.py morphogen/expect.py    # one of them
    .venv/bin/python tools/mutants.py --report               # the scores of the last runs

The modules and the test files that cover them are the table
``[tool.morphogen.mutants]`` of pyproject.toml; mutmut's own settings (what
it copies, pytest's flags) are ``[tool.mutmut]``. Each module runs in a
process of its own with its own folder ``mutants/<module>/`` (mutmut's copy
of the project, its mutants and its results; a second run goes on from
them), mutating only that module and running only that module's test files:
mutmut then runs each mutant against the tests that called its function.

Two things mutmut cannot see by itself, set here:

- ``morphogen.plugins`` is the folder ``plugins/`` (setuptools' package-dir):
  the editable install maps it to the working tree's ``plugins/``, which would
  run the tests against the unmutated hop counters. A finder placed first on
  ``sys.meta_path`` makes it the copy's top-level package ``plugins``, the name
  mutmut gives the mutants of ``plugins/gradients.py`` (and maps
  ``morphogen.genomes`` to the copy's ``genomes/``).
- Every module runs as in ``make test``, the compiled loops (numba) on: the
  compiled hop counters (morphogen/_numba_hops.py) are not mutated, but the
  glue in plugins/gradients.py that calls them is, and only the compiled path
  runs it. Once numba is loaded every graph takes that path, so the tests of
  the numpy path's glue force it (tests/test_gradients_mutants.py runs a
  small development on either path).

Tests that run ``morphogen`` in a child process exercise the working tree's
code, not the mutant: they are left out of the table's selection.

Prints, per module, killed / total and the surviving mutants' names; the
score counts a timeout as killed, as mutmut does. Exit 1 if a module's run
fails (its clean test run included).
"""

from __future__ import annotations

import argparse
import importlib.abc
import importlib.util
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = Path("mutants")
#: package-dir entries of pyproject.toml: the package and the folder mutmut copies it from
MAPPED_PACKAGES = {"morphogen.plugins": "plugins", "morphogen.genomes": "genomes"}


def table() -> dict[str, list[str]]:
    """``[tool.morphogen.mutants]``: module path -> the test files (with pytest flags)."""
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return dict(data["tool"]["morphogen"]["mutants"])


def dotted(module: str) -> str:
    """``morphogen/expect.py`` -> ``morphogen.expect``: the prefix of its mutants' names."""
    return Path(module).with_suffix("").as_posix().replace("/", ".")


def folder(module: str) -> Path:
    """``mutants/<module>``, relative to the repository root: one module's mutmut folder."""
    return MUTANTS / dotted(module)


class _Alias(importlib.abc.Loader):
    """Loads a module as the module already imported under another name."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.spec: Any = None

    def create_module(self, spec: Any) -> Any:
        module = importlib.import_module(self.name)
        self.spec = module.__spec__
        return module

    def exec_module(self, module: Any) -> None:
        module.__spec__ = self.spec  # the import gave it the alias's spec: put its own back


class _CopiedPackages(importlib.abc.MetaPathFinder):
    """Finds the package-dir packages in mutmut's copy: ``morphogen.plugins[.X]`` is the
    copy's top-level package ``plugins[.X]`` (the names mutmut gives its mutants, which
    a mutant's trampoline compares with its module's ``__name__``); ``morphogen.genomes``
    (data only) is the copy's ``genomes/``."""

    def __init__(self, base: Path) -> None:
        self.base = base

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        for package, where in MAPPED_PACKAGES.items():
            if fullname != package and not fullname.startswith(package + "."):
                continue
            if where == "plugins":
                return importlib.util.spec_from_loader(
                    fullname, _Alias(where + fullname[len(package):]))
            if fullname == package:
                folder = self.base / where
                return importlib.util.spec_from_file_location(
                    fullname, folder / "__init__.py", submodule_search_locations=[str(folder)])
        return None


def run_one(module: str, tests: list[str], commands: list[list[str]]) -> int:
    """Run mutmut's ``commands`` (``run``, ``show NAME`` ...) over ``module`` with
    ``tests``, in this process."""
    os.chdir(ROOT)
    from mutmut import configuration

    cfg = configuration.config()  # [tool.mutmut]; loaded once, read by every step below
    cfg.only_mutate = [module]
    cfg.pytest_add_cli_args_test_selection = list(tests)
    cfg.mutants_dir = folder(module)
    cfg.resolved_mutated_source_paths = [(ROOT / cfg.mutants_dir / p).resolve()
                                         for p in cfg.source_paths]
    cfg.log_file_path = str(cfg.mutants_dir / "mutmut-debug.log")
    sys.meta_path.insert(0, _CopiedPackages((ROOT / cfg.mutants_dir).resolve()))
    from mutmut.__main__ import cli

    try:
        for command in commands:
            cli(command, standalone_mode=False)
    except SystemExit as stop:
        return int(stop.code or 0)
    return 0


def survivors(module: str) -> list[str]:
    """The names of ``module``'s mutants that no test killed (mutmut's results)."""
    meta = ROOT / folder(module) / (module + ".meta")
    try:
        codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
    except (OSError, ValueError, KeyError):  # not run, or cut by a run stopped while saving
        return []
    return sorted(name for name, code in codes.items() if code == 0)


def score(module: str) -> dict[str, int] | None:
    """mutmut's counts for ``module`` (killed, survived, total, timeout ...), or None."""
    stats = ROOT / folder(module) / "mutmut-cicd-stats.json"
    if not stats.exists():
        return None
    return dict(json.loads(stats.read_text(encoding="utf-8")))


def report(modules: list[str]) -> None:
    print(f"{'module':<28} {'killed':>7} {'total':>6} {'score':>7}  survivors")
    for module in modules:
        s = score(module)
        if s is None:
            print(f"{module:<28} not run")
            continue
        killed = s["killed"] + s["timeout"]
        tested = s["total"] - s["skipped"]
        pct = 100.0 * killed / tested if tested else 0.0
        names = survivors(module)
        print(f"{module:<28} {killed:>7} {tested:>6} {pct:>6.1f}%  {len(names)}")
        for name in names:
            print(f"    {name}")
        other = tested - killed - len(names)
        if other:
            print(f"    ({other} neither killed nor surviving: no tests, suspicious or "
                  "segfault; see `mutmut results` in its folder)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", help="module paths of the table (default: all)")
    parser.add_argument("--report", action="store_true", help="print the last scores only")
    parser.add_argument("--show", metavar="MUTANT", help="print one mutant's diff "
                        "(a name from the list of survivors)")
    parser.add_argument("--rerun", metavar="MUTANT", nargs="+", help="run these mutants "
                        "again (names of one module's mutants)")
    parser.add_argument("--in-process", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    known = table()
    unknown = [m for m in args.modules if m not in known]
    if unknown:
        parser.error(f"not in [tool.morphogen.mutants] of pyproject.toml: {', '.join(unknown)} "
                     f"(known: {', '.join(known)})")
    modules = args.modules or list(known)
    if args.show or args.rerun:
        names = [args.show] if args.show else args.rerun
        owners = {m for m in known for name in names if name.startswith(dotted(m) + ".")}
        if len(owners) != 1:
            parser.error(f"{' '.join(names)}: not the mutants of one of {', '.join(known)}")
        module = owners.pop()
        command = ["show", args.show] if args.show else ["run", *args.rerun]
        return run_one(module, known[module], [command, ["export-cicd-stats"]])
    if args.in_process:
        return run_one(modules[0], known[modules[0]], [["run"], ["export-cicd-stats"]])
    failed = []
    if not args.report:
        for module in modules:
            print(f"== mutants of {module} against {' '.join(known[module])}", flush=True)
            done = subprocess.run([sys.executable, __file__, "--in-process", module], cwd=ROOT)
            if done.returncode != 0:
                failed.append(module)
    report(modules)
    if failed:
        print(f"mutants: the run failed for {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
