"""Division: each cell allowed to divide does so with probability p per step.

The division vector S (normal to the cleavage plane) comes from the module's
division field: ``random`` (uniform direction), ``fixed`` (one vector),
``gradient`` (the local gradient of a per-cell column over the links) or
``tip`` (apical meristem: the ``meristem`` field plugin lets only the top of
each connected piece of the module's region divide; they divide along the
counter's gradient, so each piece — each limb — elongates). Mother
and daughter end δ apart, centred on the mother's old position. When more
cells want to divide than ``run.max_cells`` allows, a random subset does.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from morphogen.plugins.division_fields import (
    DIVISION_KINDS,
    FixedDivision,
    GradientDivision,
    Polarity,
    TipDivision,
)

from morphogen import Behaviour, Column, DivisionPlan, hookimpl, kernels
from morphogen.neighbors import link_gradient
from morphogen.rows import all_true, any_nonzero, any_true


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="division", default=True,
                     description="Division with probability p along the module's division "
                     "field S, daughters δ apart.")


POLARITY = "polarity"


def _remembers(genome) -> bool:
    return any(isinstance(m.division, TipDivision) and m.division.persistence > 0
               for m in genome.modules.values())


@hookimpl
def division_kinds() -> list[type]:
    return list(DIVISION_KINDS)


def _vector_problems(genome) -> list[str]:
    """A fixed division vector must have one number per dimension and not be zero."""
    problems = []
    for name, module in genome.modules.items():
        field = module.division
        if isinstance(field, FixedDivision):
            where = f"development.modules.{name}.division.vector"
            if len(field.vector) != genome.dimensions:
                problems.append(f"{where}: has {len(field.vector)} numbers, expected "
                                f"{genome.dimensions} (dimensions) (got {field.vector})")
            elif math.hypot(*field.vector) == 0:
                problems.append(f"{where}: must not be zero (got {field.vector})")
    return problems


@hookimpl
def check_genome(genome) -> list[str] | None:
    from morphogen.plugins.environment import signal_columns
    from morphogen.plugins.gradients import axes_of

    root = genome.module_names[0]
    letters = [a.source for a in axes_of(genome, root)]
    problems = _vector_problems(genome)
    for name, module in genome.modules.items():
        field = module.division
        if not isinstance(field, TipDivision):
            continue
        signals = signal_columns(genome)
        polarity = field.polarity
        if polarity is None:
            continue
        uses = [("polarity.heading", letter) for letter in polarity.heading
                if letter not in signals]
        uses += [(f"polarity.splay.{pair}", letter) for pair in polarity.splay or {}
                 for letter in pair.split("-")]
        for where, letter in uses:
            if letter not in letters:
                problems.append(f"development.modules.{name}.division.{where}: {letter!r} is not a "
                                f"gradient of the root module {root} "
                                f"({', '.join(letters) or 'it has none'})")
    return problems or None


@hookimpl
def genome_columns(genome) -> list[Column]:
    if not _remembers(genome):
        return []
    return [Column(POLARITY, np.float64, 0.0, "copy", (genome.dimensions,))]


@hookimpl
def plan_divisions(ctx) -> DivisionPlan | None:
    n, dim = ctx.n_cells, ctx.dim
    module = ctx.module
    p = ctx.sa["p"][module]
    draw = ctx.rng.random(n)
    allowed = ctx.column("can_divide") & ctx.enabled_cells()
    fields = [m.division for m in ctx.genome.modules.values()]
    ours = ctx.memo.get("ours")
    if ours is None:  # a function of the genome: once per run
        ours = ctx.memo["ours"] = np.array([isinstance(f, DIVISION_KINDS) for f in fields])
    if not all_true(ours):  # a module of another plugin's kind: that plugin divides its cells
        allowed &= ours[module]
    for index, field in enumerate(fields):
        if isinstance(field, TipDivision) and field.polarity is not None:
            _initial_heading(ctx, index, field.polarity)
    mothers = np.flatnonzero(allowed & (draw < p))
    left = ctx.capacity_left
    if len(mothers) > left:
        mothers = np.sort(ctx.rng.choice(mothers, size=left, replace=False))
    if not len(mothers):
        return None
    noise = ctx.rng.standard_normal((len(mothers), dim))
    directions = noise.copy()
    mod = module[mothers]
    for index, field in enumerate(fields):
        sel = mod == index
        if not any_true(sel) or field.kind == "random":
            continue
        if isinstance(field, FixedDivision):
            unit = np.asarray(field.vector, dtype=np.float64)
            base = np.broadcast_to(unit / np.linalg.norm(unit), (int(sel.sum()), dim))
        else:
            assert isinstance(field, GradientDivision | TipDivision)
            grad = link_gradient(ctx.graph, ctx.positions,
                                 ctx.column(field.column).astype(np.float64), mothers[sel])
            norm = np.linalg.norm(grad, axis=1, keepdims=True)
            base = np.where(norm > 0, grad / np.where(norm > 0, norm, 1), noise[sel])
            if isinstance(field, TipDivision) and field.persistence > 0:
                base = persisted_axis(ctx.column(POLARITY), mothers[sel], base, field.persistence)
        directions[sel] = base + field.jitter * noise[sel]
    return DivisionPlan(mothers=mothers, directions=directions,
                        spacing=ctx.sa["delta"][mod])


def persisted_axis(polarity: np.ndarray, mothers: np.ndarray, axis: np.ndarray,
             persistence: float) -> np.ndarray:
    """(M, dim) unit division vectors blending the remembered polarity with the local axis.

    A cell with no polarity yet (zero vector) takes the axis. The result is
    remembered and passed to both daughters.
    """
    before = polarity[mothers]
    known = np.linalg.norm(before, axis=1, keepdims=True) > 0
    blend = np.where(known, persistence * before + (1 - persistence) * axis, axis)
    norm = np.linalg.norm(blend, axis=1, keepdims=True)
    unit = np.where(norm > 0, blend / np.where(norm > 0, norm, 1), axis)
    polarity[mothers] = unit
    return unit


def _initial_heading(ctx, index: int, field: Polarity) -> None:
    """Give the cells that just joined module ``index`` their first polarity.

    The cells of the module with no polarity yet whose root-module counters
    are still set (the step they switched) take the least-squares gradient of
    Σ_a w_a g_a over their links to cells where those counters are set too
    (``field.heading``), as a unit vector; plus ``field.outward`` × the unit
    vector away from their linked root-module cells (the sum of the link
    vectors to them, negated); plus, for each ``A-B: w`` of ``field.splay``,
    w × the unit gradient of |g_A − g_B| (away from the plane midway between
    the two poles, whichever side the cell is on). With
    ``field.shared`` every connected piece of those cells takes the
    mean of its cells' headings.
    """
    from morphogen.plugins.gradients import axis_name

    polarity = ctx.column(POLARITY)
    if kernels.loaded():
        found = kernels.fresh_cells(ctx.module, index, polarity)
        if found is None:
            return
        fresh = found
    else:
        in_module = ctx.module == index
        if not any_true(in_module):
            return
        fresh = in_module & ~any_nonzero(polarity)
        if not any_true(fresh):
            return
    root = ctx.genome.module_names[0]
    splay = {tuple(pair.split("-")): w for pair, w in (field.splay or {}).items()}
    letters = sorted(set(field.heading) | {a for pair in splay for a in pair})
    counters = {a: ctx.column(a if a.startswith("env:") else axis_name(ctx.genome, root, a))
                for a in letters}
    valid = np.all(np.stack(list(counters.values())) >= 0, axis=0)
    fresh &= valid
    if not fresh.any():
        return
    cells = np.flatnonzero(fresh)
    if field.frame == "axes":
        grad = np.repeat(axes_heading(ctx, field.heading)[None, :], len(cells), axis=0)
    else:
        value = cast(np.ndarray, sum(w * counters[a].astype(np.float64)
                                     for a, w in field.heading.items()))
        grad = _unit(_fresh_gradient(ctx, value, valid, fresh, cells))
    for (a, b), w in splay.items():
        if field.splay_frame == "axes":
            grad = grad + w * _pole_side(ctx, a, b, counters, cells)
            continue
        away = np.abs(counters[a].astype(np.float64) - counters[b])
        grad = grad + w * _unit(_fresh_gradient(ctx, away, valid, fresh, cells))
    if field.outward:
        n, dim = ctx.n_cells, ctx.dim
        links_i, links_j = ctx.links[:, 0], ctx.links[:, 1]
        root_cells = ctx.module == 0
        away = np.zeros((n, dim))
        first = fresh[links_i] & root_cells[links_j]
        second = fresh[links_j] & root_cells[links_i]
        vec = ctx.positions[links_j] - ctx.positions[links_i]
        np.add.at(away, links_i[first], -vec[first])
        np.add.at(away, links_j[second], vec[second])
        grad = grad + field.outward * _unit(away[cells])
    grad = _unit(grad)
    if field.shared:
        from morphogen.plugins.meristem import region_pieces

        piece = region_pieces(ctx.links, fresh, ctx.n_cells)[cells]
        _, piece = np.unique(piece, return_inverse=True)
        mean = np.zeros((piece.max() + 1, ctx.dim))
        np.add.at(mean, piece, grad)
        grad = _unit(mean)[piece]
    polarity[cells] = grad


def _fresh_gradient(ctx, value: np.ndarray, valid: np.ndarray, fresh: np.ndarray,
                    cells: np.ndarray) -> np.ndarray:
    """(len(cells), dim) least-squares gradient of the (N,) ``value`` at ``cells`` over
    the links between ``valid`` cells that touch a ``fresh`` one."""
    i, j = ctx.links[:, 0], ctx.links[:, 1]
    use = valid[i] & valid[j] & (fresh[i] | fresh[j])
    i, j = i[use], j[use]
    dx = ctx.positions[j] - ctx.positions[i]
    dc = value[j] - value[i]
    n, dim = ctx.n_cells, ctx.dim
    moment = np.zeros((n, dim, dim))
    rhs = np.zeros((n, dim))
    outer = dx[:, :, None] * dx[:, None, :]
    np.add.at(moment, i, outer)
    np.add.at(moment, j, outer)
    np.add.at(rhs, i, dx * dc[:, None])
    np.add.at(rhs, j, dx * dc[:, None])
    return np.einsum("nij,nj->ni", np.linalg.pinv(moment[cells], hermitian=True), rhs[cells])


def axes_heading(ctx, heading: dict[str, float]) -> np.ndarray:
    """(dim,) unit Σ_a w_a × the unit vector from the root's ``a`` source to the root
    module's centre (zeros where a source has no cell or the sum vanishes)."""
    root = ctx.module == 0
    total = np.zeros(ctx.dim)
    if not root.any():  # no root cells (cut away): no sources, no heading
        return total
    centre = ctx.positions[root].mean(axis=0)
    for letter, weight in heading.items():
        source = _source_position(ctx, letter)
        if source is not None:
            total += weight * _unit((centre - source)[None, :])[0]
    return _unit(total[None, :])[0]


def _source_position(ctx, letter: str) -> np.ndarray | None:
    """(dim,) mean position of the root's ``letter`` source cells; None without any."""
    name = f"source:{letter}"
    where = np.flatnonzero(ctx.column(name)) if name in ctx.columns else np.zeros(0, np.int64)
    return ctx.positions[where].mean(axis=0) if len(where) else None


def _pole_side(ctx, a: str, b: str, counters: dict[str, np.ndarray],
               cells: np.ndarray) -> np.ndarray:
    """(k, dim) the unit vector from the root's ``b`` source to its ``a`` source,
    signed toward the pole each of ``cells`` is nearer by its counters (0 on a tie,
    or when a source has no cell)."""
    ends = [_source_position(ctx, letter) for letter in (a, b)]
    if ends[0] is None or ends[1] is None:
        return np.zeros((len(cells), ctx.dim))
    axis = _unit((ends[0] - ends[1])[None, :])[0]
    side = np.sign(counters[b][cells].astype(np.float64) - counters[a][cells])
    return side[:, None] * axis[None, :]


def _unit(v: np.ndarray) -> np.ndarray:
    """(M, dim) rows scaled to length 1 (zero rows stay zero)."""
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(norm > 0, v / np.where(norm > 0, norm, 1), 0.0)
