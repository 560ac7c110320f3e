"""The step protocol: stages in a fixed order, each calling one hook.

``step(model, data)`` advances a run's :class:`~morphogen.data.Data` by one
step of its :class:`~morphogen.model.Model`, stage by stage in the order of
:data:`morphogen.hookspecs.STAGES` (see :mod:`morphogen.hookspecs` for the
protocol itself). Each plugin's implementation gets that plugin's own context
(so ``ctx.params`` is its own); every stage is timed, what plugins return is
checked, and a stage no enabled plugin implements is skipped.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from morphogen import kernels
from morphogen.behaviour import DivisionPlan
from morphogen.calls import call, call_each
from morphogen.data import Data
from morphogen.embryo import Embryo
from morphogen.errors import GenomeError, PluginError
from morphogen.hookspecs import STAGES
from morphogen.integrate import make_integrator, worst_cells
from morphogen.mechanics import energy, may_divide, mechanics, unstable
from morphogen.model import Model
from morphogen.neighbors import LinkGraph

#: Per stage of ``hookspecs.STAGES``: the hooks of which some enabled plugin must implement
#: one for the stage to run (empty: it always runs).
STAGE_TRIGGERS: dict[str, tuple[str, ...]] = {
    "neighbours": (), "signals": ("compute_signals",), "expression": ("express_genes",),
    "fields": ("compute_fields",), "division": ("plan_divisions",),
    "mechanics": ("cell_forces", "constrain_positions"), "step_end": ()}

#: The smallest fraction of the links per cell a rebuild may keep.
MIN_LINKS_KEPT = 0.5


def timed(data: Data, stage: str, fn: Callable[[], Any]) -> Any:
    """``fn()``, its seconds added to ``data.timings[stage]``."""
    t0 = time.perf_counter()
    try:
        return fn()
    finally:
        data.timings[stage] += time.perf_counter() - t0


# --- links and divisions ---------------------------------------------------------

def update_links(model: Model, data: Data) -> None:
    """Rebuild (or keep) the neighbour links: the first ``update_links`` that returns a
    graph gives them.

    Raises:
        PluginError: a plugin returned something else than a graph of the current cells,
        or none built links. SimulationError: the guard saw the embryo fly apart.
    """
    for fn, ctx, name in data.hooks["update_links"]:
        graph = call(model, data, fn, ctx, name, "update_links")
        if graph is not None:
            if not isinstance(graph, LinkGraph) or graph.n_cells != data.state.n:
                raise PluginError(f"plugin {ctx.name!r}: update_links must return a "
                                  f"LinkGraph for {data.state.n} cells or None")
            if model.genome.development.numerics.guard and data.graph is not None:
                _check_links_kept(model, data, data.graph, graph)
            data.graph = graph
            data.born = False
            break
    if data.graph is None or data.graph.n_cells != data.state.n:
        raise PluginError("no plugin built the neighbour links for the current cells "
                          "(update_links)")


def _check_links_kept(model: Model, data: Data, old: LinkGraph, new: LinkGraph) -> None:
    """Raise when a rebuild keeps under MIN_LINKS_KEPT of the links per cell."""
    if old.n_links < 2 * old.n_cells or not old.n_cells:
        return  # too few links to tell a loss from a rearrangement
    before, after = old.n_links / old.n_cells, new.n_links / max(new.n_cells, 1)
    if after < MIN_LINKS_KEPT * before:
        lonely = np.flatnonzero(new.degree() == 0)
        cells = lonely[:10].tolist() if len(lonely) else worst_cells(-new.degree())
        raise unstable(model, data, f"the link graph lost {1 - after / before:.0%} of its "
                       f"links per cell in one rebuild ({before:.2f} -> {after:.2f}): the "
                       "embryo flew apart", cells)


def _planned(data: Data, name: str, plan: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A plugin's DivisionPlan checked: (K,) mothers, (K, dim) directions, (K,) spacing."""
    n, dim = data.state.n, data.state.dim
    if not isinstance(plan, DivisionPlan):
        raise PluginError(f"plugin {name!r}: plan_divisions returned "
                          f"{type(plan).__name__}, expected DivisionPlan or None")
    m = np.asarray(plan.mothers, dtype=np.int64).reshape(-1)
    d = np.asarray(plan.directions, dtype=np.float64)
    s = np.asarray(plan.spacing, dtype=np.float64).reshape(-1)
    if d.shape != (len(m), dim) or s.shape != (len(m),):
        raise PluginError(f"plugin {name!r}: plan_divisions at step {data.step}: "
                          f"{len(m)} mothers need directions ({len(m)}, {dim}) and "
                          f"spacing ({len(m)},), got {d.shape} and {s.shape}")
    if len(m) and (m.min() < 0 or m.max() >= n):
        raise PluginError(f"plugin {name!r}: plan_divisions named a cell outside "
                          f"0..{n - 1}")
    if not (np.isfinite(d).all() and np.isfinite(s).all() and (s > 0).all()):
        raise PluginError(f"plugin {name!r}: plan_divisions returned non-finite "
                          "directions or non-positive spacing")
    return m, d, s


def divide(model: Model, data: Data) -> None:
    """Divide the mothers every ``plan_divisions`` names: each mother and its daughter
    placed half a spacing either side of where the mother was."""
    plans = call_each(model, data, "plan_divisions")
    if not plans:
        return
    checked = [_planned(data, name, plan) for name, plan in plans]
    m = np.concatenate([c[0] for c in checked])
    if not len(m):
        return
    if len(np.unique(m)) != len(m):
        raise PluginError(f"a cell was named twice as a mother at step {data.step}")
    left = max(model.genome.development.limits.max_cells - data.state.n, 0)
    if len(m) > left:
        raise PluginError(f"plan_divisions asked for {len(m)} divisions but only {left} "
                          "cells may still be born (ctx.capacity_left)")
    d = np.concatenate([c[1] for c in checked])
    s = np.concatenate([c[2] for c in checked])
    norm = np.linalg.norm(d, axis=1)
    bad = norm == 0
    if bad.any():
        d[bad] = data.rng.standard_normal((int(bad.sum()), data.state.dim))
        norm[bad] = np.linalg.norm(d[bad], axis=1)
    offset = d / norm[:, None] * (0.5 * s)[:, None]
    x = data.state.positions
    centre = x[m].copy()
    x[m] = centre - offset
    daughters = data.state.add_cells(centre + offset, mothers=m, step=data.step)
    data.born = True
    if data.hooks["on_divided"]:
        call_each(model, data, "on_divided", mothers=m, daughters=daughters)


# --- the stages: what each does besides calling its hooks -----------------

def _stage_neighbours(model: Model, data: Data) -> str:
    timed(data, "neighbours", lambda: update_links(model, data))
    return ""


def _stage_signals(model: Model, data: Data) -> str:
    timed(data, "signals", lambda: call_each(model, data, "compute_signals"))
    return ""


def _stage_expression(model: Model, data: Data) -> str:
    timed(data, "expression", lambda: call_each(model, data, "express_genes"))
    return ""


def _stage_fields(model: Model, data: Data) -> str:
    data.state.column("can_divide")[:] = True   # the fields clear it afresh
    timed(data, "fields", lambda: call_each(model, data, "compute_fields"))
    return ""


def _stage_division(model: Model, data: Data) -> str:
    timed(data, "division", lambda: divide(model, data))
    if data.born:  # the daughters are linked before the mechanics moves them
        timed(data, "neighbours", lambda: update_links(model, data))
    return ""


def _stage_mechanics(model: Model, data: Data) -> str:
    timed(data, "mechanics", lambda: mechanics(model, data))
    return ""


def _stage_step_end(model: Model, data: Data) -> str:
    """The ``on_step_end`` hooks, then the first ``should_stop`` reason ('' if none)."""
    t0 = time.perf_counter()
    reason = ""
    if data.hooks["on_step_end"]:
        call_each(model, data, "on_step_end")
    for name, why in call_each(model, data, "should_stop"):
        reason = f"{name}: {why}"
        break
    data.timings["step_end"] += time.perf_counter() - t0
    return reason


#: The function of each stage of ``hookspecs.STAGES``; each returns a stop reason or ''.
STAGE_FUNCTIONS: dict[str, Callable[[Model, Data], str]] = {
    "neighbours": _stage_neighbours, "signals": _stage_signals,
    "expression": _stage_expression, "fields": _stage_fields,
    "division": _stage_division, "mechanics": _stage_mechanics,
    "step_end": _stage_step_end}


# --- running --------------------------------------------------------------

def start(model: Model, data: Data) -> None:
    """Build the first links and call ``on_start``; a long run that may grow large
    loads the compiled loops first (:func:`morphogen.kernels.worth_loading`)."""
    if kernels.worth_loading(model.genome.development.limits.max_cells, data.max_steps):
        kernels.available()
    timed(data, "neighbours", lambda: update_links(model, data))
    call_each(model, data, "on_start")


def settled(model: Model, data: Data) -> bool:
    """No cell may divide and the last step's speed is under ``limits.settle_speed``."""
    limit = model.genome.development.limits.settle_speed
    if limit is None:
        return False
    return not may_divide(model, data) and data.last_speed < limit


def disconnected(data: Data) -> bool:
    """Whether two or more cells have no link at all (they flew apart or never met)."""
    return data.state.n >= 2 and (data.graph is None or data.graph.n_links == 0)


def step(model: Model, data: Data) -> str:
    """Advance ``data`` by one step, stage by stage in the order of ``hookspecs.STAGES``;
    returns a stop reason or ''."""
    hooks = data.hooks
    observe = bool(hooks["on_stage_end"])  # on_stage_end: only when implemented
    reason = ""
    for stage, _ in STAGES:
        triggers = STAGE_TRIGGERS[stage]
        if triggers and not any(hooks[h] for h in triggers):
            continue  # no enabled plugin implements the stage: it costs nothing
        reason = STAGE_FUNCTIONS[stage](model, data) or reason
        if observe:
            call_each(model, data, "on_stage_end", stage=stage)
    data.step += 1
    if not reason and settled(model, data):
        reason = "settled"
    if not reason and data.step >= data.max_steps:
        reason = "max_steps"
    if reason in ("settled", "max_steps") and disconnected(data):
        reason = "disconnected"
    return reason


def remove_cells(model: Model, data: Data, mask: np.ndarray, reason: str = "ablation"
                 ) -> int:
    """Cut the cells where ``mask`` (N,) is True out of the embryo (an ablation);
    returns how many. The links are rebuilt from scratch at the next step, the
    integrator and the minimiser forget their motion, a stopped run may go on,
    and the ``on_removed`` hooks hear of it (``reason``).

    Raises:
        GenomeError: the cut would leave no cell.
    """
    mask = np.asarray(mask, bool)
    removed = int(mask.sum())
    if removed == data.state.n:
        raise GenomeError(f"the cut removes all {removed} cells")
    if removed:
        cells = data.state.column("id")[mask].copy()
        last = data.state.positions[mask].copy()
        data.state.remove(mask)
        data.graph = None
        data.born = True
        data.energy_memo = None
        stats = data.integrator.stats
        data.integrator = make_integrator(model.genome.development.numerics)
        data.integrator.stats = stats
        if data.fire is not None:
            data.fire.reset()
        if data.hooks["on_removed"]:
            call_each(model, data, "on_removed", cells=cells, positions=last, reason=reason)
    data.stop_reason = ""
    data.last_speed = float("inf")
    return removed


def numerics_summary(model: Model, data: Data) -> dict[str, Any]:
    """Method and counters of the integrator (``stability()`` gives the dt bounds)."""
    numerics = model.genome.development.numerics
    return {"method": numerics.method, "dt": numerics.dt, **data.integrator.stats.as_dict()}


def embryo(model: Model, data: Data) -> Embryo:
    """The current state as an :class:`Embryo` (copies)."""
    snap = data.state.snapshot()
    gradients = {c.name: snap[c.name] for c in data.state.columns.values() if c.gradient}
    return Embryo(
        positions=snap.pop("positions"),
        links=data.graph.links.copy() if data.graph is not None
        else np.empty((0, 2), np.int64),
        cell_type=snap["cell_type"].astype(np.int64),
        type_names=tuple(model.type_names),
        module=snap["module"].astype(np.int64),
        module_names=tuple(model.module_names),
        gradients=gradients,
        columns=snap,
        step=data.step,
        seed=data.seed,
        stop_reason=data.stop_reason,
        energy=energy(model, data) if data.hooks["potential_energy"] else float("nan"),
        timings=dict(data.timings),
        genome=model.genome,
        numerics=numerics_summary(model, data),
    )
