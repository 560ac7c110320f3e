"""The mechanics stage: forces, Jacobians and energies summed over plugins, one
integrator (or FIRE) step, and the guard that stops an unstable run.

Functions of a run's :class:`~morphogen.model.Model` and
:class:`~morphogen.data.Data`; :mod:`morphogen.engine` calls :func:`mechanics`
once a step.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from morphogen import kernels
from morphogen.bits import same_bits
from morphogen.calls import call, call_each
from morphogen.data import Data
from morphogen.errors import PluginError, SimulationError
from morphogen.integrate import (
    IntegrationError,
    System,
    cell_error,
    stability_estimate,
    worst_cells,
)
from morphogen.model import Model
from morphogen.rows import any_true

#: The guard's bound: the largest move of a cell in one mechanics step, in units of the
#: smallest r_e.
MAX_STEP_MOVE = 1.0


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of the float array ``a`` is finite: ``np.isfinite(a).all()``,
    compiled once the loops are loaded, else for a large array in one sum when it is
    finite (a NaN or an infinity makes the sum non-finite; only an overflow of finite
    values needs the entrywise test)."""
    if kernels.loaded():
        return kernels.all_finite(a)
    if a.size < 4096:  # the entrywise test is cheaper than the error state's switch
        return bool(np.isfinite(a).all())
    with np.errstate(over="ignore", invalid="ignore"):
        total = a.sum()
    return bool(np.isfinite(total) or np.isfinite(a).all())


class evaluated_at:
    """Hooks called inside see ``x`` (N, dim) as ``ctx.positions``, not the state's.

    The one place trial positions are set: integrators evaluate forces,
    Jacobians and energies at positions that are not (yet) the cells'. A class,
    not a generator: entered several times a step, it costs a fifth as much.
    """

    __slots__ = ("_data", "_outer", "_x")

    def __init__(self, data: Data, x: np.ndarray) -> None:
        self._data = data
        self._x = x

    def __enter__(self) -> None:
        self._outer = self._data.trial_positions
        self._data.trial_positions = self._x

    def __exit__(self, *exc: object) -> None:
        self._data.trial_positions = self._outer


def total_force(model: Model, data: Data, x: np.ndarray) -> np.ndarray:
    """(N, dim) sum of every plugin's ``cell_forces`` at positions ``x``."""
    with evaluated_at(data, x):
        total = np.zeros_like(x)
        for name, f in call_each(model, data, "cell_forces"):
            f = np.asarray(f)
            if f.shape != x.shape:
                raise PluginError(f"plugin {name!r}: cell_forces at step {data.step} "
                                  f"returned shape {f.shape}, expected {x.shape} "
                                  "(cells, dimensions)")
            if not np.issubdtype(f.dtype, np.floating):
                raise PluginError(f"plugin {name!r}: cell_forces returned dtype "
                                  f"{f.dtype}, expected float")
            if not all_finite(f):
                bad = np.flatnonzero(~np.isfinite(f).all(axis=1))
                raise PluginError(f"plugin {name!r}: cell_forces at step {data.step} "
                                  f"returned non-finite forces for {len(bad)} cells "
                                  f"(first: {bad[:10].tolist()})")
            total += f
        return total


def energy(model: Model, data: Data) -> float:
    """Potential energy of the current configuration (sum of plugins')."""
    return float(sum(e for _, e in call_each(model, data, "potential_energy")))


def total_jacobian(model: Model, data: Data, x: np.ndarray) -> Any:
    """(N·dim, N·dim) sparse sum of every plugin's ``force_jacobian`` at ``x``, or None."""
    import scipy.sparse as sp

    with evaluated_at(data, x):
        total = None
        size = x.size
        for name, jac in call_each(model, data, "force_jacobian"):
            if not sp.issparse(jac):
                jac = sp.csr_matrix(np.asarray(jac, dtype=np.float64))
            if jac.shape != (size, size):
                raise PluginError(f"plugin {name!r}: force_jacobian returned shape "
                                  f"{jac.shape}, expected {(size, size)} (cells · dim)")
            total = jac if total is None else total + jac
        return total


def energy_at(model: Model, data: Data, x: np.ndarray) -> float:
    """Potential energy with the cells at (N, dim) ``x``."""
    with evaluated_at(data, x):
        return energy(model, data)


def _energy_before(model: Model, data: Data, x: np.ndarray) -> float:
    """Energy at the step's start: last step's end value when nothing changed since."""
    memo = data.energy_memo
    if memo is not None and memo[0] is data.graph and same_bits(memo[2], x):
        return float(memo[1])
    return energy_at(model, data, x)


def system(model: Model, data: Data) -> System:
    """The dynamics of the current step, as the integrators see it."""
    mobility = model.mobility[data.state.column("module")]
    return System(force=functools.partial(total_force, model, data), mobility=mobility,
                  jacobian=(functools.partial(total_jacobian, model, data)
                            if model.has_jacobian else None),
                  length=model.r_e_min, key=data.graph)


def stability(model: Model, data: Data) -> dict[str, Any]:
    """Largest stable dt estimates at the current positions (see ``stability_estimate``)."""
    if not data.hooks["cell_forces"] or data.graph is None or data.state.n < 2:
        return {}
    return stability_estimate(system(model, data), data.state.positions.copy())


def unstable(model: Model, data: Data, what: str, cells: list[int],
             suggested: float | None = None) -> SimulationError:
    """A SimulationError for this step, with the last good state (before it)."""
    estimate: dict[str, Any] = {}
    try:
        estimate = stability(model, data)
    except Exception:  # the estimate is advice only; never mask the real error
        estimate = {}
    dt_euler = estimate.get("dt_euler")
    if suggested is None:
        suggested = 0.5 * dt_euler if dt_euler else model.dt / 4
    bound = f"; largest stable explicit-Euler dt ~ {dt_euler:.3g}" if dt_euler else ""
    method = data.integrator.name
    other = ("" if method == "implicit"
             else " or development.numerics.method rkc / implicit (stable for stiff "
             "springs)")
    return SimulationError(
        f"step {data.step}: {what}; worst cells {cells}. The method "
        f"{method!r} with dt {model.dt:g} is unstable here{bound}: try "
        f"dt {suggested:.3g}{other}. The last good state (before step {data.step}) is "
        "saved.",
        step=data.step, cells=cells, suggested_dt=suggested,
        last_good=data.state.snapshot())


def may_divide(model: Model, data: Data) -> bool:
    """Whether some cell may still divide (else the embryo only settles)."""
    return (data.state.n < model.genome.development.limits.max_cells
            and any_true(data.state.column("can_divide"))
            and model.implemented("plan_divisions"))


def mechanics(model: Model, data: Data) -> None:
    """Move the cells by one step of the forces (or FIRE) and the constraints, guarded."""
    x = data.state.positions
    hooks = data.hooks
    if not (hooks["cell_forces"] or hooks["constrain_positions"]):
        return
    guard = model.genome.development.numerics.guard
    speed = None
    if hooks["cell_forces"] and data.fire is not None and not may_divide(model, data):
        sys_ = system(model, data)
        force = sys_.force(x)
        data.integrator.stats.force_evals += 1
        # the overdamped speed |F_i|/γ_i at the step's start: what an Euler step would move
        speed = float(cell_error(sys_.mobility[:, None] * force).max()) if len(x) else 0.0
        new = data.fire.advance(x, force, sys_.mobility)
        data.energy_memo = None
    elif hooks["cell_forces"]:
        new = _integrated(model, data, x, guard)
    else:
        new = x.copy()
    new, constrained = _constrained(model, data, new)
    if not all_finite(new):
        finite = np.isfinite(new).all(axis=1)
        worst = np.flatnonzero(~finite)[:10].tolist()
        raise unstable(model, data, f"non-finite positions in {int((~finite).sum())} cells",
                       worst)
    move = None  # (N,) squared moves of the step: for the guard and the settle speed
    if len(x) and (guard or speed is None):
        moved = new - x
        move = np.einsum("ij,ij->i", moved, moved)
    if guard:
        _guard(model, data, new, move, constrained)
    if speed is not None:  # FIRE: the overdamped speed at the step's start
        data.last_speed = speed
    else:
        data.last_speed = float(np.sqrt(np.max(move))) / model.dt if move is not None else 0.0
    data.state.positions = new
    if constrained and hooks["constrain_positions"]:
        data.energy_memo = None  # the projection moved cells: energy changed


def _integrated(model: Model, data: Data, x: np.ndarray, guard: bool) -> np.ndarray:
    """Positions after one integrator step from (N, dim) ``x``; with the guard on, a
    conservative system's energy must not rise."""
    if data.fire is not None and data.fire.iterations:
        data.fire.reset()
    check_energy = guard and model.conservative and data.hooks["potential_energy"]
    e0 = _energy_before(model, data, x) if check_energy else 0.0
    try:
        new = data.integrator.advance(x, system(model, data), model.dt)
    except IntegrationError as exc:
        raise unstable(model, data, str(exc), exc.cells, exc.suggested_dt) from None
    if check_energy and all_finite(new):
        e1 = energy_at(model, data, new)
        data.energy_memo = (data.graph, e1, new)
        slack = data.integrator.energy_slack(len(x), model.k_max, model.r_e_min)
        if not e1 <= e0 + 1e-9 * max(abs(e0), abs(e1), 1e-300) + slack:
            moved = cell_error(new - x)
            raise unstable(model, data, f"the mechanics step raised the potential energy "
                           f"from {e0:.6g} to {e1:.6g} (overdamped motion must lower it)",
                           worst_cells(moved))
    return new


def _constrained(model: Model, data: Data, new: np.ndarray) -> tuple[np.ndarray, bool]:
    """``new`` (N, dim) after every plugin's ``constrain_positions``; and whether the
    positions count as constrained (a plugin returned some, or none implements it)."""
    constrained = not data.hooks["constrain_positions"]
    for fn, ctx, name in data.hooks["constrain_positions"]:
        with evaluated_at(data, new):
            out = call(model, data, fn, ctx, name, "constrain_positions")
        if out is not None:
            out = np.asarray(out, dtype=np.float64)
            if out.shape != new.shape:
                raise PluginError(f"plugin {name!r}: constrain_positions returned shape "
                                  f"{out.shape}, expected {new.shape}")
            new = out
            constrained = True
    return new, constrained


def _guard(model: Model, data: Data, new: np.ndarray, move: np.ndarray | None,
           constrained: bool) -> None:
    """Raise when a cell moved more than the smallest r_e (``move``: (N,) squared moves),
    or linked cells came closer than half the smallest r_c."""
    if move is not None:
        bound = MAX_STEP_MOVE * model.r_e_min
        if move.max() > bound * bound:
            raise unstable(model, data, f"a cell moved {np.sqrt(move.max()):.3g} in one "
                           f"mechanics step, more than the smallest r_e = {bound:g} (an "
                           "explosion)", worst_cells(move))
    graph = data.graph
    if constrained and graph is not None and graph.n_links:
        r = graph.measure(new)[1]  # memoised: the next step's forces reuse it
        limit = 0.5 * model.r_c_min
        if r.min() < limit:
            close = graph.links[worst_cells(-r, 5)].reshape(-1)
            raise unstable(model, data, f"linked cells closer than r_c/2 = {limit:g} "
                           f"(closest {r.min():.3g})", list(dict.fromkeys(close.tolist())))
