"""The layers hold: the core imports nothing above it, no module reaches into another's
private names, and the command line stays a thin layer over functions."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "morphogen"
#: The application layer: the modules that may use the physical phase, recording and
#: search (they run whole jobs). Every other module of morphogen/ is core.
APPLICATION = {"cli.py", "pipeline.py", "pytest_plugin.py", "genome_tests.py", "golden.py"}
#: The floors above the core.
ABOVE = ("morphogen.plugins", "morphogen.physics", "morphogen.search", "morphogen.record")
CORE = sorted(p.name for p in PACKAGE.glob("*.py") if p.name not in APPLICATION)
#: Where private names may not be imported from another module.
SOURCES = sorted([*PACKAGE.rglob("*.py"), *(ROOT / "plugins").rglob("*.py"),
                  *(ROOT / "tools").glob("*.py"), *(ROOT / "tests").glob("*.py")])
#: The longest function of cli.py, in lines: it parses and prints; the work is elsewhere.
CLI_MAX_LINES = 60


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def test_every_module_of_the_package_is_core_or_application():
    assert "registry.py" in CORE and "checkpoint.py" in CORE and "genome.py" in CORE
    assert APPLICATION <= {p.name for p in PACKAGE.glob("*.py")}


@pytest.mark.parametrize("name", CORE)
def test_a_core_module_imports_nothing_above_it(name):
    above = sorted(m for m in _imports(PACKAGE / name) if m.startswith(ABOVE))
    assert not above, f"morphogen/{name} imports {above}"


def _private_imports(path: Path) -> list[str]:
    """``from M import _name`` of another module, and private modules of another package."""
    found = []
    package = path.parent
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            parts = node.module.split(".")
            if any(_private(p) for p in parts) and parts[0] == "morphogen" and \
                    _package_dir(parts[:-1]) != package:
                found.append(f"line {node.lineno}: from {node.module} import ...")
            for alias in node.names:
                same_package = _package_dir(parts) == package
                if _private(alias.name) and not same_package:
                    found.append(f"line {node.lineno}: from {node.module} import {alias.name}")
    return found


def _package_dir(parts: list[str]) -> Path | None:
    """The folder of the package ``parts`` names (morphogen.plugins is plugins/)."""
    if not parts or parts[0] != "morphogen":
        return None
    if parts[1:2] == ["plugins"]:
        return ROOT.joinpath("plugins", *parts[2:])
    return ROOT.joinpath(*parts)


@pytest.mark.parametrize("path", SOURCES, ids=[str(p.relative_to(ROOT)) for p in SOURCES])
def test_no_module_imports_a_private_name_of_another(path):
    assert not _private_imports(path), f"{path.relative_to(ROOT)}: {_private_imports(path)}"


def test_the_private_import_check_sees_one(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text("from morphogen.genome import _format\n"
                      "from morphogen._numba_kernels import x\n"
                      "from morphogen.genome import load_genome\n")
    assert len(_private_imports(sample)) == 2


def test_checkpoint_touches_no_private_attribute_of_another_object():
    tree = ast.parse((PACKAGE / "checkpoint.py").read_text())
    touched = sorted({f"line {n.lineno}: .{n.attr}" for n in ast.walk(tree)
                      if isinstance(n, ast.Attribute) and _private(n.attr)
                      and not (isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"))})
    assert not touched, f"morphogen/checkpoint.py reaches into private state: {touched}"


def test_no_function_of_the_command_line_is_long():
    tree = ast.parse((PACKAGE / "cli.py").read_text())
    long = sorted((n.end_lineno - n.lineno + 1, n.name) for n in ast.walk(tree)
                  if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
                  and n.end_lineno - n.lineno + 1 > CLI_MAX_LINES)
    assert not long, f"cli.py functions over {CLI_MAX_LINES} lines: {long}"


def test_the_physics_section_still_reaches_the_genome():
    import morphogen

    genome = morphogen.load_genome(ROOT / "genomes" / "quadruped.yaml")
    assert genome.physics.placement == "stable" and genome.physics.substeps == 4
    bare = morphogen.load_genome(ROOT / "genomes" / "blob.yaml")
    assert bare.physics.cell_size > 0  # the section's defaults
