"""The genomes and worlds that ship inside the package (``genomes/`` of the source tree).

``morphogen run quadruped`` grows the shipped quadruped when no file of that
name exists; :func:`genome_path` gives the file itself, so a pip user can copy
it and edit it::

    morphogen.genome_path("quadruped")          # .../morphogen/genomes/quadruped.yaml
    morphogen.genome_path("worlds/light_ahead")  # an environment file
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from morphogen.errors import GenomeError

PACKAGE = "morphogen.genomes"


def genome_folder() -> Path:
    """The folder of the shipped genomes (``worlds/`` beside them)."""
    return Path(str(resources.files(PACKAGE)))


def shipped_names() -> list[str]:
    """The names of the shipped genomes, sorted (``blob``, ``quadruped``, ...)."""
    return sorted(p.stem for p in genome_folder().glob("*.yaml"))


def genome_path(name: str) -> Path:
    """The file of the shipped genome (or world) ``name``, e.g. ``"quadruped"`` or
    ``"worlds/floor_and_ball"``; a ``.yaml`` suffix may be given or left out.

    Raises:
        GenomeError: no shipped genome of that name; the message lists the names.
    """
    stem = name[:-5] if name.endswith(".yaml") else name
    folder = genome_folder()
    path = (folder / f"{stem}.yaml").resolve()
    if path.is_file() and path.is_relative_to(folder.resolve()):
        return path
    worlds = sorted(f"worlds/{p.stem}" for p in (folder / "worlds").glob("*.yaml"))
    raise GenomeError(f"{name}: no such file, and no shipped genome of that name "
                      f"(shipped: {', '.join(shipped_names() + worlds)})")


def resolve(text: str | os.PathLike[str]) -> Path:
    """``text`` as a path when such a file exists or it names a folder, else the
    shipped genome of that name when there is one, else ``text`` (whose loading
    then says that there is no such file)."""
    path = Path(text)
    in_a_folder = len(path.parts) > 1 and path.parts[0] != "worlds"
    if path.exists() or in_a_folder:
        return path
    try:
        return genome_path(os.fspath(text))
    except GenomeError:
        return path


@dataclass(frozen=True)
class ShippedGenome:
    """One line of ``morphogen genomes``: ``name``, its ``description``'s first
    sentence, ``dimensions`` and the cells its ``expect:`` block asks for (``cells``,
    e.g. ``"600"`` or ``"380-520"``; ``"-"`` where it sets no count)."""

    name: str
    summary: str
    dimensions: int
    cells: str
    path: Path


def shipped_genomes() -> list[ShippedGenome]:
    """Every shipped genome, read as plain YAML (no plugin is loaded)."""
    found = []
    for name in shipped_names():
        path = genome_path(name)
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        text = " ".join(str(data.get("description") or "").split())
        summary = re.split(r"(?<!Fig)\.\s", text)[0].rstrip(".")
        if len(summary) > 72:
            summary = summary[:71].rsplit(" ", 1)[0] + "…"
        found.append(ShippedGenome(name=name, summary=summary,
                                   dimensions=int(data.get("dimensions", 3)),
                                   cells=_expected_cells(data), path=path))
    return found


def _expected_cells(data: dict) -> str:
    checks = ((data.get("expect") or {}).get("checks")) or []
    for check in checks:
        if isinstance(check, dict) and check.get("kind") == "cells":
            lo, hi = check.get("min"), check.get("max")
            if lo is not None and lo == hi:
                return str(lo)
            return f"{lo if lo is not None else ''}-{hi if hi is not None else ''}"
    return "-"
