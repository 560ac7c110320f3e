"""Ablation: cut cells out of a developing embryo, then let development go on.

``morphogen run GENOME --ablate SELECTOR --at STEP`` (repeatable) removes, at
the start of step STEP (or, with ``--at end``, once development has stopped,
after which it resumes for up to ``development.limits.max_steps`` more steps), the cells a
selector names:

- a module name (``long_limb``): every cell of that module;
- a cell type (``body.WSF``, shell patterns allowed: ``body.WS*``);
- a half-space of the body's own frame, ``x>0``, ``z<-1.5`` ... : the axis
  (x ahead from the root module's B source to its F source, z up from its S
  source to its N source, y completing a right-handed frame; the lab frame
  when those sources are missing), a comparison, and a coordinate in length
  units measured from the centre of the cells.

The run's summary gains an ``ablation`` list: per cut, the step, the
selector, the cells removed and, for the last cut, the cells at the end and
the steps development ran after it (its recovery).
"""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphogen.errors import GenomeError
from morphogen.frames import body_axes

HALF_SPACE = re.compile(r"^\s*([xyz])\s*([<>])\s*(-?\d+(?:\.\d+)?(?:[eE]-?\d+)?)\s*$")


@dataclass(frozen=True)
class Cut:
    """One ablation: ``selector`` at ``step`` (None: when development has stopped)."""

    selector: str
    step: int | None


def parse_cuts(selectors: list[str], ats: list[str], max_steps: int) -> list[Cut]:
    """Pair ``--ablate`` with ``--at`` values (in order) into cuts, checked.

    Raises:
        GenomeError: unpaired flags, a step that is not an integer in
            [1, max_steps), or a malformed half-space.
    """
    if len(selectors) != len(ats):
        raise GenomeError(f"--ablate and --at come in pairs: got {len(selectors)} --ablate "
                          f"and {len(ats)} --at")
    cuts = []
    for selector, at in zip(selectors, ats, strict=True):
        if not selector.strip():
            raise GenomeError("--ablate: an empty selector")
        if re.match(r"^\s*[xyz]\s*[<>]", selector) and not HALF_SPACE.match(selector):
            raise GenomeError(f"--ablate {selector!r}: a half-space is AXIS<VALUE or "
                              "AXIS>VALUE, e.g. x>0 or z<-1.5")
        if at == "end":
            cuts.append(Cut(selector, None))
            continue
        if not re.fullmatch(r"\d+", at) or not 1 <= int(at) < max_steps:
            raise GenomeError(f"--at {at!r}: expected a step in [1, {max_steps}) "
                              "(development.limits.max_steps) or 'end'")
        cuts.append(Cut(selector, int(at)))
    timed = [c.step for c in cuts if c.step is not None]
    if timed != sorted(timed):
        raise GenomeError(f"--at: the cuts' steps must come in order, got {timed}")
    if any(c.step is None for c in cuts[:-1]):
        raise GenomeError("--at end: only the last cut can wait for the end of development")
    return cuts


def body_frame(sim: Any) -> np.ndarray:
    """(N, dim) cell positions in the body's own frame, centred (see the module
    docstring); the lab frame, centred, without the root module's sources."""
    x = sim.state.positions - sim.state.positions.mean(axis=0)
    if sim.genome.dimensions != 3:
        return x

    def source(letter: str) -> np.ndarray | None:
        name = f"source:{letter}"
        if name not in sim.state.columns:
            return None
        cells = np.flatnonzero(sim.state.column(name))
        return sim.state.positions[cells].mean(axis=0) if len(cells) else None

    axes = body_axes(*(source(a) for a in "SNFB"))
    return x if axes is None else x @ axes


def select(sim: Any, selector: str) -> np.ndarray:
    """(N,) bool: the cells ``selector`` names now.

    Raises:
        GenomeError: a selector that is neither a module, a cell type (or a
            pattern matching one) nor a half-space.
    """
    half = HALF_SPACE.match(selector)
    if half:
        axis, op, value = "xyz".index(half.group(1)), half.group(2), float(half.group(3))
        if axis >= sim.genome.dimensions:
            raise GenomeError(f"--ablate {selector!r}: the genome is "
                              f"{sim.genome.dimensions}D")
        coord = body_frame(sim)[:, axis]
        return coord > value if op == ">" else coord < value
    if selector in sim.genome.module_names:
        return sim.state.column("module") == sim.genome.module_names.index(selector)
    names = np.array(sim.type_names, dtype=object)
    match = np.array([fnmatch.fnmatchcase(str(t), selector) for t in names], bool)
    if match.any():
        return match[sim.state.column("cell_type")]
    raise GenomeError(f"--ablate {selector!r}: not a module ({', '.join(sim.genome.module_names)})"
                      ", a cell type (e.g. " + ", ".join(list(sim.type_names)[:3]) + ") or a "
                      "half-space such as x>0")


def develop_with_cuts(sim: Any, cuts: list[Cut], steps: int | None = None,
                      progress: Callable[[Any], None] | None = None) -> tuple[Any, list[dict]]:
    """Run ``sim`` to the end with ``cuts`` made on the way; the embryo and the
    ``ablation`` records (step, selector, cells_removed; the last one also
    cells_at_end and steps_after)."""
    limit = int(steps) if steps is not None else sim.genome.development.limits.max_steps
    records: list[dict[str, Any]] = []
    for cut in cuts:
        if cut.step is not None:
            if sim.step < cut.step:
                sim.run(cut.step, progress=progress, finish=False)
            if sim.stop_reason != "max_steps" and sim.step < cut.step:
                raise GenomeError(f"--at {cut.step}: development stopped at step {sim.step} "
                                  f"({sim.stop_reason}); cut with --at end instead")
        else:
            sim.run(limit, progress=progress, finish=False)
        removed = sim.remove_cells(select(sim, cut.selector), reason=cut.selector)
        records.append({"step": sim.step, "selector": cut.selector, "cells_removed": removed})
    cut_at = sim.step
    final = sim.step + limit if cuts and cuts[-1].step is None else limit
    embryo = sim.run(final, progress=progress)
    if records:
        records[-1].update(cells_at_end=embryo.n_cells, steps_after=sim.step - cut_at,
                           stop_reason=embryo.stop_reason)
    return embryo, records
