"""pytest plugin: every genome file with an ``expect:`` block is a test module.

Installed with morphogen (entry point ``pytest11``), so ``pytest genomes/``
collects each ``*.yaml`` / ``*.yml`` genome that has an ``expect:`` block as
one collector, and each of its checks as a test item named after the check.
A genome is grown once per seed and process (the items of one file share the
report its collector keeps); an item fails when its check misses the block's
quorum, and its report lists the failing seeds with their values. ``-k``, ``-x`` and
``-n`` (pytest-xdist) apply as to any test. Other YAML files are ignored.

With the ini option ``morphogen_golden = FOLDER`` (this project sets
``tests/golden``), each genome file also has the item ``golden digests``: the
embryos it grows for the seeds of :data:`morphogen.golden.SEEDS` must match the
digests stored for it in ``FOLDER/embryos.json`` (``tools/golden.py --update``
writes them); the embryos its checks grew are reused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest


def _is_genome_with_expectations(path: Path) -> bool:
    """A YAML mapping with ``expect`` and ``development`` (or, version 1, ``modules``) at
    the top (read safely)."""
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    if "expect:" not in text or ("development:" not in text and "modules:" not in text):
        return False
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return True  # it looks like one: collect it, and let loading report the error
    return isinstance(data, dict) and "expect" in data and ("development" in data
                                                            or "modules" in data)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addini("morphogen_golden", "folder whose embryos.json holds the golden digests "
                  "of the genome files (morphogen.golden)", default="")


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> pytest.Collector | None:
    if file_path.suffix in (".yaml", ".yml") and _is_genome_with_expectations(file_path):
        return GenomeFile.from_parent(parent, path=file_path)
    return None


class GenomeFile(pytest.File):
    """A genome file: one item per check of its ``expect:`` block. It grows the genome
    over its seeds once, for the first of its items that runs in this process, and
    keeps the report for the others."""

    _grown: Any = None

    def report(self) -> Any:
        """The file's :class:`morphogen.genome_tests.GenomeReport`."""
        if self._grown is None:
            from morphogen.genome_tests import run_expectations

            self._grown = run_expectations(self.path, snapshot=self.golden_folder() is not None)
        return self._grown

    def golden_folder(self) -> Path | None:
        """The ``morphogen_golden`` folder, relative to the rootdir; None if not set."""
        folder = self.config.getini("morphogen_golden")
        return Path(self.config.rootpath, folder) if folder else None

    def collect(self) -> Any:
        from morphogen.genome import load_genome
        from morphogen.genome_tests import unique_labels

        genome = load_genome(self.path)  # a bad genome is a collection error, named
        for label in unique_labels(genome.expect.checks):
            yield ExpectationItem.from_parent(self, name=label)
        if self.golden_folder() is not None:
            yield GoldenItem.from_parent(self, name="golden digests")


class ExpectationFailed(Exception):
    """A check missed its quorum."""


class ExpectationItem(pytest.Item):
    """One check of a genome's ``expect:`` block over its seeds."""

    def runtest(self) -> None:
        assert isinstance(self.parent, GenomeFile)
        report = self.parent.report()
        check = next(c for c in report.checks if c.label == self.name)
        if not check.passed:
            raise ExpectationFailed(check)

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException],
                     style: Any = None) -> str:
        if isinstance(excinfo.value, ExpectationFailed):
            check = excinfo.value.args[0]
            lines = [f"{self.path.name}: {check.label!r} ({check.kind}) passed in "
                     f"{check.passes}/{check.seeds} seeds, quorum {check.quorum:.0%}",
                     "failing seeds:"]
            lines += [f"  seed {s}: {v}" for s, v in check.failing().items()]
            return "\n".join(lines)
        return str(super().repr_failure(excinfo))

    def reportinfo(self) -> tuple[Path, int | None, str]:
        return self.path, None, self.name


class GoldenItem(pytest.Item):
    """The genome's embryos over :data:`morphogen.golden.SEEDS` against the golden digests."""

    def runtest(self) -> None:
        from morphogen import golden

        assert isinstance(self.parent, GenomeFile)
        folder = self.parent.golden_folder()
        assert folder is not None
        stored = golden.read(folder, golden.EMBRYOS_FILE).get(self.path.stem)
        if not stored:
            raise ExpectationFailed(f"{folder / golden.EMBRYOS_FILE} has no entry for "
                                    f"{self.path.stem}: run tools/golden.py --update")
        grown = self.parent.report().embryos
        changed = []
        for seed in golden.SEEDS:
            if seed in grown:
                now = {k: grown[seed][k] for k in ("digest", "cells", "types")}
            else:
                now = golden.embryo_entry(golden.grow(self.path, seed))
            how = golden.embryo_difference(stored.get(str(seed), {}), now)
            if how is not None:
                changed.append(f"seed {seed}: {how}")
        if changed:
            raise ExpectationFailed(
                f"{self.path.name}: the embryos differ from {folder / golden.EMBRYOS_FILE}: "
                + "; ".join(changed) + ". If the change is meant, run tools/golden.py "
                "--update and say why in the commit.")

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException],
                     style: Any = None) -> str:
        if isinstance(excinfo.value, ExpectationFailed):
            return str(excinfo.value.args[0])
        return str(super().repr_failure(excinfo))

    def reportinfo(self) -> tuple[Path, int | None, str]:
        return self.path, None, self.name
