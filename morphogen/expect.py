"""What a genome is for: the ``expect:`` block, its kinds of checks and their evaluation.

A genome may state what it grows::

    expect:
      seeds: 8            # a count (seeds 0..7) or a list of seeds
      quorum: 0.9         # the fraction of seeds each check must pass in
      checks:
        - {name: four legs, kind: pieces, modules: [short_limb, long_limb], count: 4}
        - {kind: types, pattern: "body.*", at_least: 27}

Each check has a ``kind``; the kinds of the embryo (cells, types, pieces,
fraction, symmetric_pieces) are defined here, plugins add
theirs through the ``expectation_kinds`` hook (the physical phase adds
``stands`` and ``walks``). A kind's check reads one grown embryo and returns
an :class:`Outcome`: the value it measured and whether it passed.
:func:`evaluate` grows the genome over its seeds and gathers the outcomes;
``morphogen test`` and the pytest plugin (:mod:`morphogen.pytest_plugin`)
report them.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, create_model, model_validator

from morphogen.strict import StrictModel


@dataclass(frozen=True)
class Outcome:
    """One check on one grown embryo.

    Attributes:
        value: what was measured (its unit is the kind's: cells, a count, a
            fraction, body lengths ...).
        passed: whether the value meets the check.
        detail: a few words on what the value is, for reports.
    """

    value: float
    passed: bool
    detail: str = ""


@dataclass(frozen=True)
class ExpectationKind:
    """A kind of check an ``expect:`` block may use.

    Attributes:
        name: the ``kind:`` value.
        params: the pydantic model of the check's fields; it must have a field
            ``kind: Literal[name]`` and may have the common ``name`` field
            (subclass :class:`CheckBase`).
        check: (embryo, params) -> :class:`Outcome`.
        description: one line, for the schema and ``morphogen plugins``.
    """

    name: str
    params: type[StrictModel]
    check: Callable[[Any, Any], Outcome]
    description: str = ""


class CheckBase(StrictModel):
    """Fields every check has."""

    name: str | None = Field(default=None, description="What the check is called in reports "
                             "and test names; default: its kind and fields.")
    quorum: float | None = Field(default=None, gt=0, le=1, description="The fraction of "
                                 "seeds this check must pass in; default: the block's.")

    def label(self) -> str:
        """The check's name, or its kind and fields."""
        if self.name:
            return self.name
        fields = self.model_dump(exclude={"name", "kind", "quorum"}, exclude_none=True)
        inner = ", ".join(f"{k}={v}" for k, v in fields.items())
        return f"{getattr(self, 'kind', '?')}({inner})"


def within(value: float, low: float | None, high: float | None) -> bool:
    """low <= value <= high, either bound optional."""
    return (low is None or value >= low) and (high is None or value <= high)


class _Range(CheckBase):
    min: float | None = Field(default=None, description="Smallest value that passes.")
    max: float | None = Field(default=None, description="Largest value that passes.")

    @model_validator(mode="after")
    def _bounds(self) -> _Range:
        if self.min is None and self.max is None:
            raise ValueError("give min, max or both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min {self.min} is above max {self.max}")
        return self


class CellsCheck(_Range):
    """The embryo's cell count (or one module's) is in [min, max]."""

    kind: Literal["cells"] = Field(description="Number of cells.")
    module: str | None = Field(default=None, description="Count this module's cells only; "
                               "default: all cells.")


class TypesCheck(CheckBase):
    """Cell types whose names match a pattern are present."""

    kind: Literal["types"] = Field(description="Cell types present.")
    pattern: str = Field(description="Shell-style pattern of cell type names "
                         "('<module>.<identity>'), e.g. 'body.*' or 'body.WSF'.")
    at_least: int = Field(default=1, ge=1, description="How many distinct matching types "
                          "must have at least one cell.")


class FractionCheck(_Range):
    """The fraction of cells whose type matches a pattern is in [min, max]."""

    kind: Literal["fraction"] = Field(description="Fraction of cells of some types.")
    pattern: str = Field(description="Shell-style pattern of cell type names.")
    module: str | None = Field(default=None, description="Among this module's cells only; "
                               "default: all cells.")


class PiecesCheck(CheckBase):
    """The cells of some modules form ``count`` connected pieces (over the links
    between cells of one module), each at least ``min_elongation`` long."""

    kind: Literal["pieces"] = Field(description="Connected pieces of modules (limbs).")
    modules: list[str] = Field(min_length=1, description="The modules whose cells count.")
    count: int = Field(ge=0, description="The number of pieces expected.")
    min_cells: int = Field(default=1, ge=1, description="A piece has at least this many "
                           "cells (smaller ones are not counted).")
    min_elongation: float | None = Field(default=None, ge=1.0, description="Each piece's "
                                         "length over its width (square root of the ratio of "
                                         "the two largest variances of its cell positions) "
                                         "is at least this.")


class SymmetricPiecesCheck(CheckBase):
    """The connected pieces of some modules are alike in size: the largest has at
    most ``max_ratio`` times the cells of the smallest."""

    kind: Literal["symmetric_pieces"] = Field(description="Pieces of like size (paired "
                                              "limbs).")
    modules: list[str] = Field(min_length=1, description="The modules whose pieces count.")
    max_ratio: float = Field(default=1.25, ge=1.0, description="Largest / smallest piece, "
                             "in cells.")
    min_cells: int = Field(default=1, ge=1, description="Pieces smaller than this are not "
                           "counted.")


def _module_index(embryo: Any, name: str) -> int:
    if name not in embryo.module_names:
        raise ValueError(f"module {name!r} is not one of the genome's "
                         f"({', '.join(embryo.module_names)})")
    return embryo.module_names.index(name)


def module_pieces(embryo: Any, modules: Sequence[str], min_cells: int = 1
                  ) -> list[np.ndarray]:
    """Cell indices of each connected piece of ``modules`` (links within one
    module), pieces of at least ``min_cells`` cells, largest first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    wanted = np.isin(embryo.module, [_module_index(embryo, m) for m in modules])
    a, b = embryo.links[:, 0], embryo.links[:, 1]
    inside = wanted[a] & wanted[b] & (embryo.module[a] == embryo.module[b])
    n = embryo.n_cells
    graph = coo_matrix((np.ones(int(inside.sum())), (a[inside], b[inside])), shape=(n, n))
    label = connected_components(graph, directed=False)[1]
    pieces = [np.flatnonzero(wanted & (label == p)) for p in np.unique(label[wanted])]
    pieces = [p for p in pieces if len(p) >= min_cells]
    return sorted(pieces, key=len, reverse=True)


def piece_headings(embryo: Any, modules: Sequence[str], min_cells: int = 1
                   ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where each connected piece of ``modules`` (a limb) starts and points: its base
    (the mean of its 3 cells nearest the root module's centre, (dim,)) and the unit
    vector from the base to its tip (its cell farthest from that centre, (dim,)),
    pieces largest first."""
    centre = embryo.positions[embryo.module == 0].mean(axis=0)
    found = []
    for piece in module_pieces(embryo, modules, min_cells):
        x = embryo.positions[piece]
        order = np.argsort(np.linalg.norm(x - centre, axis=1))
        base, tip = x[order[:3]].mean(axis=0), x[order[-1]]
        found.append((base, (tip - base) / np.linalg.norm(tip - base)))
    return found


def mean_angle_to(headings: Sequence[tuple[np.ndarray, np.ndarray]], point: Any) -> float:
    """Mean angle, degrees, between each limb's heading and the direction from its
    base to ``point`` (dim,) (``headings`` from :func:`piece_headings`)."""
    target = np.asarray(point, dtype=np.float64)
    angles = []
    for base, heading in headings:
        to = target - base
        angles.append(np.degrees(np.arccos(np.clip(heading @ to / np.linalg.norm(to),
                                                   -1.0, 1.0))))
    return float(np.mean(angles))


def elongation(points: np.ndarray) -> float:
    """Length over width of (n, dim) points: sqrt of the largest over the second
    largest variance along their principal axes (inf for a line, 1 for a ball)."""
    if len(points) < 2:
        return 1.0
    var = np.sort(np.linalg.eigvalsh(np.cov(points.T)))[::-1]
    return float(np.sqrt(var[0] / var[1])) if var[1] > 0 else float("inf")


def _types_matching(embryo: Any, pattern: str) -> np.ndarray:
    names = np.array(embryo.type_names, dtype=object)
    return np.array([fnmatch.fnmatchcase(str(n), pattern) for n in names], bool)


def _cells(embryo: Any, c: CellsCheck) -> Outcome:
    if c.module is None:
        n = embryo.n_cells
        return Outcome(n, within(n, c.min, c.max), "cells")
    n = int(np.sum(embryo.module == _module_index(embryo, c.module)))
    return Outcome(n, within(n, c.min, c.max), f"cells of {c.module}")


def _types(embryo: Any, c: TypesCheck) -> Outcome:
    match = _types_matching(embryo, c.pattern)
    present = np.unique(embryo.cell_type)
    n = int(match[present].sum())
    return Outcome(n, n >= c.at_least, f"types matching {c.pattern}")


def _fraction(embryo: Any, c: FractionCheck) -> Outcome:
    among = np.ones(embryo.n_cells, bool) if c.module is None \
        else embryo.module == _module_index(embryo, c.module)
    if not among.any():
        return Outcome(0.0, False, f"no cells in {c.module}")
    f = float(_types_matching(embryo, c.pattern)[embryo.cell_type[among]].mean())
    return Outcome(f, within(f, c.min, c.max), f"fraction of {c.pattern}")


def _pieces(embryo: Any, c: PiecesCheck) -> Outcome:
    pieces = module_pieces(embryo, c.modules, c.min_cells)
    ok = len(pieces) == c.count
    detail = "pieces"
    if c.min_elongation is not None and pieces:
        least = min(elongation(embryo.positions[p]) for p in pieces)
        ok = ok and least >= c.min_elongation
        detail = f"pieces (least elongation {least:.2f})"
    return Outcome(len(pieces), ok, detail)


def _symmetric(embryo: Any, c: SymmetricPiecesCheck) -> Outcome:
    sizes = [len(p) for p in module_pieces(embryo, c.modules, c.min_cells)]
    if len(sizes) < 2:
        return Outcome(float("nan"), False, f"{len(sizes)} piece(s): nothing to compare")
    ratio = max(sizes) / min(sizes)
    return Outcome(ratio, ratio <= c.max_ratio, "largest / smallest piece")


EMBRYO_KINDS: tuple[ExpectationKind, ...] = (
    ExpectationKind("cells", CellsCheck, _cells,
                    "number of cells (of the embryo, or of a module) in [min, max]"),
    ExpectationKind("types", TypesCheck, _types, "cell types matching a pattern present"),
    ExpectationKind("fraction", FractionCheck, _fraction,
                    "fraction of cells of matching types in [min, max]"),
    ExpectationKind("pieces", PiecesCheck, _pieces,
                    "number (and elongation) of connected pieces of modules"),
    ExpectationKind("symmetric_pieces", SymmetricPiecesCheck, _symmetric,
                    "pieces of modules alike in size"),
)


class ExpectBase(StrictModel):
    """What a genome is for: checks on what it grows, over seeds."""

    seeds: int | list[int] = Field(default=8, description="A count n (seeds 0 to n - 1) or "
                                   "a list of seeds.")
    quorum: float = Field(default=1.0, gt=0, le=1, description="The fraction of seeds in "
                          "which each check must pass.")

    @model_validator(mode="after")
    def _seeds(self) -> ExpectBase:
        s = self.seeds
        if isinstance(s, int) and s < 1:
            raise ValueError(f"seeds: a count must be >= 1, got {s}")
        if isinstance(s, list) and (not s or min(s) < 0 or len(set(s)) != len(s)):
            raise ValueError(f"seeds: a list of distinct seeds >= 0 is needed, got {s}")
        return self

    def seed_list(self) -> list[int]:
        """The seeds, as a list."""
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)


def expect_model(kinds: Sequence[ExpectationKind]) -> type[ExpectBase]:
    """The pydantic model of an ``expect:`` block whose checks may be of ``kinds``."""
    names = [k.name for k in kinds]
    doubled = {n for n in names if names.count(n) > 1}
    if doubled:
        from morphogen.errors import PluginError

        raise PluginError(f"expectation kind(s) declared twice: {', '.join(sorted(doubled))}")
    union: Any = kinds[0].params
    for k in kinds[1:]:
        union = union | k.params
    check = Annotated[union, Field(discriminator="kind")] if len(kinds) > 1 else union
    checks: Any = list[check]  # type: ignore[valid-type]
    return create_model(
        "Expect", __base__=ExpectBase,
        checks=(checks, Field(min_length=1, description="The checks, each with a kind: "
                              + ", ".join(names) + ".")))


@dataclass
class CheckReport:
    """One check over the seeds.

    Attributes:
        label: the check's name.
        kind: its kind.
        outcomes: seed -> :class:`Outcome`.
        quorum: the fraction of seeds that must pass.
        errors: seed -> message, for seeds whose check raised.
    """

    label: str
    kind: str
    quorum: float
    outcomes: dict[int, Outcome] = field(default_factory=dict)
    errors: dict[int, str] = field(default_factory=dict)

    @property
    def seeds(self) -> int:
        return len(self.outcomes) + len(self.errors)

    @property
    def passes(self) -> int:
        return sum(o.passed for o in self.outcomes.values())

    @property
    def passed(self) -> bool:
        """The check passes in at least ``quorum`` of the seeds (and raised in none)."""
        return not self.errors and self.passes >= self.quorum * self.seeds - 1e-9

    def failing(self) -> dict[int, str]:
        """seed -> what went wrong, for every seed that failed."""
        out = {s: f"{o.value:g} {o.detail}".strip() for s, o in self.outcomes.items()
               if not o.passed}
        out.update(self.errors)
        return dict(sorted(out.items()))

    def worst(self) -> str:
        """The value of the first failing seed, or when all pass the range of the
        values (a kind does not say whether larger is better)."""
        bad = self.failing()
        if bad:
            return next(iter(bad.values()))
        values = [o.value for o in self.outcomes.values()]
        if not values:
            return "-"
        low, high = min(values), max(values)
        return f"{low:g}" if low == high else f"{low:g} to {high:g}"
