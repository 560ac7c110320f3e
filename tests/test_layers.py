"""The core stands on its own: its schema and scheduler import no plugin and no physics."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Core modules and what they may not import (the floors above them).
CORE = ["genome.py", "scheduler.py", "fork.py", "state.py", "neighbors.py", "delaunay.py",
        "births.py", "integrate.py", "relax.py", "context.py", "hookspecs.py", "behaviour.py",
        "checkpoint.py", "atomic.py", "embryo.py", "errors.py"]
ABOVE = ("morphogen.plugins", "morphogen.physics", "morphogen.search", "morphogen.record")


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


@pytest.mark.parametrize("name", CORE)
def test_a_core_module_imports_nothing_above_it(name):
    above = sorted(m for m in _imports(ROOT / "morphogen" / name) if m.startswith(ABOVE))
    assert not above, f"morphogen/{name} imports {above}"


def test_the_physics_section_still_reaches_the_genome():
    import morphogen

    genome = morphogen.load_genome(ROOT / "genomes" / "quadruped.yaml")
    assert genome.physics.placement == "stable" and genome.physics.substeps == 4
    bare = morphogen.load_genome(ROOT / "genomes" / "blob.yaml")
    assert bare.physics.cell_size > 0  # the section's defaults
