"""How a plugin declares itself: its name, its genome parameters, its per-cell columns."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel

Inherit = Literal["copy", "fill"]
Scope = Literal["module", "genome", "section"]


@dataclass(frozen=True)
class Column:
    """A per-cell state column that a plugin owns.

    Attributes:
        name: column name, unique across plugins (``"g_W"``).
        dtype: numpy dtype of one entry.
        fill: value of a cell that has not set it (initial cells too).
        inherit: what a daughter receives at division: ``"copy"`` her
            mother's value, ``"fill"`` the fill value.
        shape: trailing shape of one entry, ``()`` for a scalar per cell.
        gradient: the column is a gradient counter, listed in
            ``Embryo.gradients`` under its name.
    """

    name: str
    dtype: Any = np.float64
    fill: Any = 0
    inherit: Inherit = "copy"
    shape: tuple[int, ...] = ()
    gradient: bool = False


@dataclass(frozen=True)
class Behaviour:
    """The declaration a plugin returns from ``declare_behaviour``.

    Attributes:
        name: the key under which the genome enables and configures it.
        params: pydantic model of its genome parameters (``extra="forbid"``),
            or None when it takes none.
        scope: ``"module"``: configured per module under
            ``modules.<m>.behaviours.<name>``; ``"genome"``: once, under the
            genome's top-level ``plugins.<name>``; ``"section"``: a top-level
            section of the genome named ``<name>`` (always present, with its
            defaults), read by another phase than development (the physical
            phase's ``physics``): its plugin takes no part in development runs.
        default: enabled even when the genome does not name it (the
            self-assembly core); its parameters then take their defaults.
        columns: per-cell columns the plugin reads and writes.
        description: one line for ``morphogen plugins``.
        needed: for an always-on behaviour, a test ``needed(genome)``; when it
            returns False the plugin is left out of the run, so its hooks
            (and the stages only it implements) are not called.
        observes_all: the plugin reads every column (a recorder): plugins that
            compute columns only when something reads them compute them all
            (``ctx.recording``).
    """

    name: str
    params: type[BaseModel] | None = None
    scope: Scope = "module"
    default: bool = False
    columns: tuple[Column, ...] = field(default_factory=tuple)
    description: str = ""
    needed: Callable[[Any], bool] | None = None
    observes_all: bool = False


@dataclass(frozen=True)
class DivisionPlan:
    """Divisions a plugin asks for in one step (returned by ``plan_divisions``).

    Attributes:
        mothers: (M,) int indices of dividing cells, no repeats.
        directions: (M, dim) float division vectors S (normal to the
            cleavage plane); the core normalises them.
        spacing: (M,) float initial mother–daughter distance δ (length units).
    """

    mothers: np.ndarray
    directions: np.ndarray
    spacing: np.ndarray
