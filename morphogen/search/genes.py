"""The continuous parameters CMA-ES searches over ("genes"), found in a genome file.

A gene is a float of the genome, with a search range: one written in the
file, or, for the default patterns, a default the file leaves out (the gait's
period, the physics' stiffnesses: written into the searched genomes). A value
written once under a YAML anchor and used twice (``short_limb: &limb_body``
... ``long_limb: *limb_body``) is *one* gene set at every place it is used:
the file states it once. ``--param PATTERN[=LO:HI]`` chooses genes by
``fnmatch`` patterns over dotted paths (``*`` also crosses dots; a key holding
a dot, ``groups[WSF.F]``, also matches as ``groups.WSF.F``); without it,
the default patterns :data:`DEFAULT_PATTERNS` take the gait and the tissue
stiffnesses, what the behaviour depends on without changing the body.

Default ranges (when ``=LO:HI`` is not given), by the field's last name:
``phase`` [0, 0.99], ``duty`` [0.1, 1], ``amplitude`` [0.05, 0.9],
``period`` [b/2, 2b], anything else [b/2, 3b/2] for a value b > 0 ([3b/2, b/2]
for b < 0); a 0 elsewhere needs an explicit range.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphogen.errors import UsageError
from morphogen.search.paths import join_path, set_path, split_path

#: Genes searched when no ``--param`` is given.
DEFAULT_PATTERNS = (
    "controller.gait.period",
    "controller.gait.amplitude",
    "controller.gait.duty",
    "controller.gait.groups.*.phase",
    "controller.gait.groups.*.duty",
    "physics.*_stiffness",
)

_RANGES = {"phase": (0.0, 0.99), "duty": (0.1, 1.0), "amplitude": (0.05, 0.9)}


@dataclass(frozen=True)
class Gene:
    """One searched float.

    Attributes:
        paths: every dotted path it is written to (more than one for an
            anchored block).
        base: its value in the genome file.
        lo, hi: the search range (CMA-ES works on (value - lo) / (hi - lo)).
    """

    paths: tuple[str, ...]
    base: float
    lo: float
    hi: float

    @property
    def name(self) -> str:
        return self.paths[0]

    def value(self, x: float) -> float:
        """Genome value at normalised coordinate ``x`` in [0, 1]."""
        return float(self.lo + float(np.clip(x, 0.0, 1.0)) * (self.hi - self.lo))

    def coordinate(self) -> float:
        """Normalised coordinate of the base value (clipped into [0, 1])."""
        return float(np.clip((self.base - self.lo) / (self.hi - self.lo), 0.0, 1.0))


def float_leaves(data: Any) -> list[tuple[tuple[str, ...], float]]:
    """Every float in YAML data as ``(paths, value)``; aliased leaves share one entry.

    ``data`` must be ``yaml.safe_load``'s output (aliases still shared).
    """
    found: dict[tuple[int, str], tuple[list[str], float]] = {}
    order: list[tuple[int, str]] = []

    def walk(node: Any, prefix: tuple[str | int, ...]) -> None:
        items = (node.items() if isinstance(node, dict)
                 else enumerate(node) if isinstance(node, list) else ())
        for key, value in items:
            keys = (*prefix, key)
            path = join_path(keys)
            if isinstance(value, float) and not isinstance(value, bool):
                ident = (id(node), str(key))
                if ident not in found:
                    found[ident] = ([], value)
                    order.append(ident)
                found[ident][0].append(path)
            else:
                walk(value, keys)

    walk(data, ())
    return [(tuple(found[i][0]), found[i][1]) for i in order]


def default_range(path: str, base: float) -> tuple[float, float]:
    """The search range of a gene without an explicit one (see the module docstring).

    Raises:
        UsageError: a value 0 with no rule for its name.
    """
    last = path.rsplit(".", 1)[-1]
    if last in _RANGES:
        return _RANGES[last]
    if last == "period" and base > 0:
        return base / 2, 2 * base
    if base > 0:
        return base / 2, 1.5 * base
    if base < 0:
        return 1.5 * base, base / 2
    raise UsageError(f"--param {path}: its value is 0; give a range: --param {path}=LO:HI")


def parse_param(text: str) -> tuple[str, tuple[float, float] | None]:
    """``PATTERN[=LO:HI]`` -> (pattern, range or None).

    Raises:
        UsageError: a malformed range.
    """
    pattern, sep, rng = text.partition("=")
    if not pattern.strip():
        raise UsageError(f"--param {text!r}: expected PATTERN[=LO:HI]")
    if not sep:
        return pattern.strip(), None
    lo_text, colon, hi_text = rng.partition(":")
    try:
        lo, hi = float(lo_text), float(hi_text)
    except ValueError:
        lo = hi = float("nan")
    if not colon or not lo < hi:
        raise UsageError(f"--param {text!r}: the range must be LO:HI with LO < HI")
    return pattern.strip(), (lo, hi)


def find_genes(data: Any, params: Sequence[tuple[str, tuple[float, float] | None]] = ()
               ) -> list[Gene]:
    """The genes of a genome file's data (``yaml.safe_load`` output).

    Args:
        data: the file's data, aliases shared.
        params: ``(pattern, range or None)``; empty: :data:`DEFAULT_PATTERNS`.

    Raises:
        UsageError: a pattern matching no float of the file, or no gene at all.
    """
    chosen = list(params) or [(p, None) for p in DEFAULT_PATTERNS]
    leaves = float_leaves(data)
    if isinstance(data, dict) and (params or data.get("body")):
        leaves += _default_leaves(data, {p for paths, _ in leaves for p in paths})
    genes: list[Gene] = []
    taken: set[tuple[str, ...]] = set()
    for pattern, rng in chosen:
        hits = [(paths, v) for paths, v in leaves
                if any(fnmatch.fnmatchcase(p, pattern)
                       or fnmatch.fnmatchcase(".".join(map(str, split_path(p))), pattern)
                       for p in paths)]
        if not hits and params:
            raise UsageError(f"--param {pattern}: matches no float of the genome (a number "
                              "written in the file as e.g. 1.0, not 1, or a float field "
                              "left at its default)")
        for paths, value in hits:
            if paths in taken:
                continue
            taken.add(paths)
            lo, hi = rng if rng is not None else default_range(paths[0], value)
            genes.append(Gene(paths=paths, base=value, lo=lo, hi=hi))
    if not genes:
        raise UsageError("evolve: no parameter to search (the genome has none of the default "
                          f"genes {', '.join(DEFAULT_PATTERNS)}); name some with --param")
    return genes


def _default_leaves(data: Any, written: set[str]) -> list[tuple[tuple[str, ...], float]]:
    """The float fields of the genome ``data`` stands for that the file leaves at their
    defaults (not at a path ``written``), with their default values."""
    from morphogen.genome import load_genome
    from morphogen.search.paths import plain

    full = load_genome(plain(data)).model_dump(mode="json", exclude_none=True)
    full.pop("expect", None)
    return [(paths, value) for paths, value in float_leaves(full) if paths[0] not in written]


def set_genes(data: Any, genes: Sequence[Gene], x: Sequence[float]) -> None:
    """Write each gene's value at normalised coordinates ``x`` into plain ``data``."""
    for gene, xi in zip(genes, x, strict=True):
        for path in gene.paths:
            set_path(data, path, gene.value(float(xi)))
