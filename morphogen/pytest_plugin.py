"""pytest plugin: every genome file with an ``expect:`` block is a test module.

Installed with morphogen (entry point ``pytest11``), so ``pytest genomes/``
collects each ``*.yaml`` / ``*.yml`` genome that has an ``expect:`` block as
one collector, and each of its checks as a test item named after the check.
A genome is grown once per seed and process (the items of one file share the
report its collector keeps); an item fails when its check misses the block's
quorum, and its report lists the failing seeds with their values. ``-k``, ``-x`` and
``-n`` (pytest-xdist) apply as to any test. Other YAML files are ignored.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest


def _is_genome_with_expectations(path: Path) -> bool:
    """A YAML mapping with ``modules`` and ``expect`` at the top (read safely)."""
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    if "expect:" not in text or "modules:" not in text:
        return False
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return True  # it looks like one: collect it, and let loading report the error
    return isinstance(data, dict) and "expect" in data and "modules" in data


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

            self._grown = run_expectations(self.path)
        return self._grown

    def collect(self) -> Any:
        from morphogen.genome import load_genome
        from morphogen.genome_tests import unique_labels

        genome = load_genome(self.path)  # a bad genome is a collection error, named
        for label in unique_labels(genome.expect.checks):
            yield ExpectationItem.from_parent(self, name=label)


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
