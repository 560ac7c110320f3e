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

import numpy as np

from morphogen import Behaviour, DivisionPlan, hookimpl
from morphogen.genome import FixedDivision, GradientDivision, TipDivision
from morphogen.neighbors import link_gradient


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="division", default=True,
                     description="Division with probability p along the module's division "
                     "field S, daughters δ apart.")


@hookimpl
def plan_divisions(ctx) -> DivisionPlan | None:
    n, dim = ctx.n_cells, ctx.dim
    module = ctx.module
    p = ctx.sa["p"][module]
    draw = ctx.rng.random(n)
    allowed = ctx.column("can_divide") & ctx.enabled_cells()
    mothers = np.flatnonzero(allowed & (draw < p))
    left = ctx.capacity_left
    if len(mothers) > left:
        mothers = np.sort(ctx.rng.choice(mothers, size=left, replace=False))
    if not len(mothers):
        return None
    noise = ctx.rng.standard_normal((len(mothers), dim))
    directions = noise.copy()
    fields = [m.division for m in ctx.genome.modules.values()]
    mod = module[mothers]
    for index, field in enumerate(fields):
        sel = mod == index
        if not sel.any() or field.kind == "random":
            continue
        if isinstance(field, FixedDivision):
            unit = np.asarray(field.vector, dtype=np.float64)
            base = np.broadcast_to(unit / np.linalg.norm(unit), (int(sel.sum()), dim))
        else:
            assert isinstance(field, GradientDivision | TipDivision)
            grad = link_gradient(ctx.graph, ctx.positions,
                                 ctx.column(field.column).astype(np.float64))[mothers[sel]]
            norm = np.linalg.norm(grad, axis=1, keepdims=True)
            base = np.where(norm > 0, grad / np.where(norm > 0, norm, 1), noise[sel])
        directions[sel] = base + field.jitter * noise[sel]
    return DivisionPlan(mothers=mothers, directions=directions,
                        spacing=ctx.sa["delta"][mod])
