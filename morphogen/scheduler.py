"""The step protocol: stages in a fixed order, each calling one hook.

See :mod:`morphogen.hookspecs` for the protocol itself. The scheduler calls
each plugin's implementation with that plugin's own context (so ``ctx.params``
is its own), times every stage, checks what plugins return, and skips every
hook that no enabled plugin implements.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
import pluggy

from morphogen import kernels
from morphogen.behaviour import DivisionPlan
from morphogen.context import StageContext
from morphogen.embryo import Embryo
from morphogen.errors import (
    GenomeError,
    MorphogenError,
    PluginError,
    SimulationError,
    plugin_deadline,
)
from morphogen.genome import SelfAssembly, load_genome
from morphogen.hookspecs import ALL_HOOKS, STAGES
from morphogen.integrate import (
    IntegrationError,
    System,
    cell_error,
    make_integrator,
    stability_estimate,
    worst_cells,
)
from morphogen.neighbors import LinkGraph
from morphogen.registry import PluginRegistry, new_manager
from morphogen.relax import Fire
from morphogen.state import CellState

#: Hooks called with a run's ``ctx`` (the others take the genome, at set-up).
RUN_HOOKS = tuple(h for h in ALL_HOOKS if h not in (
    "declare_behaviour", "genome_columns", "genome_cell_types", "check_genome",
    "expectation_kinds", "division_kinds"))

SA_FIELDS = tuple(SelfAssembly.model_fields)

#: Per stage of ``hookspecs.STAGES``: the hooks of which some enabled plugin must implement
#: one for the stage to run (empty: it always runs).
STAGE_TRIGGERS: dict[str, tuple[str, ...]] = {
    "neighbours": (), "signals": ("compute_signals",), "expression": ("express_genes",),
    "fields": ("compute_fields",), "division": ("plan_divisions",),
    "mechanics": ("cell_forces", "constrain_positions"), "step_end": ()}

#: The guard's bounds: the largest move of a cell in one mechanics step, in units of the
#: smallest r_e, and the smallest fraction of the links per cell a rebuild may keep.
MAX_STEP_MOVE = 1.0
MIN_LINKS_KEPT = 0.5


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of the float array ``a`` is finite: ``np.isfinite(a).all()``,
    in one sum when it is finite (a NaN or an infinity makes the sum non-finite; only
    an overflow of finite values needs the entrywise test)."""
    with np.errstate(over="ignore", invalid="ignore"):
        total = a.sum()
    return bool(np.isfinite(total) or np.isfinite(a).all())


class Simulation:
    """One development run of a genome.

    Args:
        genome: a loaded genome, a path, or a mapping.
        seed: seed of the run's single ``numpy.random.Generator``.
        plugins: extra plugin objects, enabled for this run.
        recorder: a recording plugin (same hooks as any plugin), or None.
    """

    def __init__(self, genome: Any, *, seed: int | None = 0, plugins: Sequence[Any] = (),
                 recorder: Any = None, allow_outside_paths: bool = False) -> None:
        extra = [*plugins, *([recorder] if recorder is not None else [])]
        self.registry = PluginRegistry(extra)
        self.genome = load_genome(genome, registry=self.registry,
                                  allow_outside_paths=allow_outside_paths)
        if seed is None:
            warnings.warn("no seed given: using seed 0", stacklevel=2)
            seed = 0
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.dt = float(self.genome.development.numerics.dt)
        self.step = 0
        self.born = True
        self.graph: LinkGraph | None = None
        self.trial_positions: np.ndarray | None = None
        self.type_names: list[str] = ["cell"]
        self.stop_reason = ""
        self.timings: dict[str, float] = {name: 0.0 for name, _ in STAGES}
        self.last_speed = float("inf")
        self._max_steps = self.genome.development.limits.max_steps
        self._time_limit = self.genome.development.limits.plugin_time_limit
        self.module_names = self.genome.module_names
        self.sa_table = {f: np.array([getattr(m.sa, f) for m in self.genome.modules.values()],
                                     dtype=np.float64) for f in SA_FIELDS}
        self._mobility_table = 1.0 / self.sa_table["gamma"]
        # scalars of the (constant) table that every step's mechanics reads
        self._k_max = float(np.max(self.sa_table["k"]))
        self._r_e_min = float(np.min(self.sa_table["r_e"]))
        self._r_c_min = float(np.min(self.sa_table["r_c"]))
        self.integrator = make_integrator(self.genome.development.numerics)
        numerics = self.genome.development.numerics
        #: The FIRE minimiser's state while settling (None unless ``numerics.settle: fire``).
        self.fire = (Fire(self.dt, numerics.fire_dt_max * self.dt)
                     if numerics.settle == "fire" else None)
        self._energy_memo: tuple[Any, float, np.ndarray] | None = None  # (graph, E, x)
        self._stop_reason = ""
        self._stages: dict[str, Callable[[], None]] = {
            stage: getattr(self, f"_stage_{stage}") for stage, _ in STAGES}
        self._enable_plugins()
        self._check_jacobians()
        columns = [c for e in self._enabled for c in e.behaviour.columns]
        for _, found in self._call_setup("genome_columns"):
            columns.extend(found)
        try:
            self.state = CellState(self.genome.dimensions, columns, capacity=64)
        except ValueError as exc:
            raise PluginError(str(exc)) from None
        self._declare_cell_types()
        self._place_initial_cells()

    def _call_setup(self, hook_name: str) -> list[tuple[str, Any]]:
        """Call a set-up hook (argument ``genome``) of every enabled plugin."""
        out = []
        for impl in reversed(getattr(self.pm.hook, hook_name).get_hookimpls()):
            result = impl.function(genome=self.genome)
            if result is not None:
                out.append((impl.plugin_name, result))
        return out

    def _declare_cell_types(self) -> None:
        per_module: dict[str, list[str]] = {m: [] for m in self.module_names}
        for name, found in self._call_setup("genome_cell_types"):
            for module, types in dict(found).items():
                if module not in per_module:
                    raise PluginError(f"plugin {name!r}: genome_cell_types names module "
                                      f"{module!r}, which the genome does not have")
                per_module[module].extend(types)
        self.type_names = []
        self.module_type = np.zeros(len(self.module_names), dtype=np.int32)
        for m, module in enumerate(self.module_names):
            self.module_type[m] = len(self.type_names)
            self.type_names.append(module)
            self.type_names.extend(f"{module}.{t}" for t in per_module[module])
        self.type_index = {t: i for i, t in enumerate(self.type_names)}

    # --- set-up ------------------------------------------------------------

    def _enable_plugins(self) -> None:
        genome, self._enabled = self.genome, []
        self.pm: pluggy.PluginManager = new_manager()
        self._contexts: dict[str, StageContext] = {}
        modules = list(genome.modules.values())
        for entry in self.registry:
            b = entry.behaviour
            if b.scope == "section":
                continue  # a genome section read by another phase: no part in development
            if b.scope == "module":
                per_module = tuple(getattr(m.behaviours, b.name) for m in modules)
                on = any(p is not None for p in per_module)
                params = next((p for p in per_module if p is not None), None)
            else:
                params = getattr(genome.development.behaviours, b.name, None)
                per_module = tuple(params for _ in modules)
                on = params is not None or b.name in self.registry.extra_names
                if params is None and b.params is not None and on:
                    params = b.params()
            if not on or (b.default and b.needed is not None and not b.needed(genome)):
                continue
            self.pm.register(entry.plugin, name=b.name)
            self._enabled.append(entry)
            self._contexts[b.name] = StageContext(self, b.name, params, per_module)
        self.observed = any(e.behaviour.observes_all for e in self._enabled)
        try:
            self.pm.check_pending()
        except pluggy.PluginValidationError as exc:
            raise PluginError(str(exc)) from None
        self._impls: dict[str, list[tuple[Callable, StageContext, str]]] = {}
        for hook_name in RUN_HOOKS:
            impls = []
            for impl in reversed(getattr(self.pm.hook, hook_name).get_hookimpls()):
                if impl.hookwrapper or impl.wrapper:
                    raise PluginError(f"plugin {impl.plugin_name!r}: hook wrappers are not "
                                      f"supported ({hook_name})")
                impls.append((impl.function, self._contexts[impl.plugin_name],
                              impl.plugin_name))
            self._impls[hook_name] = impls

    def implemented(self, hook_name: str) -> bool:
        """Whether any enabled plugin implements ``hook_name``."""
        return bool(self._impls.get(hook_name))

    @property
    def enabled_plugins(self) -> list[str]:
        return [e.behaviour.name for e in self._enabled]

    def _place_initial_cells(self) -> None:
        genome = self.genome
        positions = genome.development.start.positions or [[0.0] * genome.dimensions]
        module = self.module_names.index(genome.start_module)
        new = self.state.add_cells(np.array(positions, dtype=np.float64), step=0, module=module)
        self.state.column("cell_type")[new] = self.module_type[module]

    # --- hook calls ----------------------------------------------------------

    def _call_each(self, hook_name: str, **kwargs: Any) -> list[tuple[str, Any]]:
        out = []
        for fn, ctx, name in self._impls[hook_name]:
            result = self._call(fn, ctx, name, hook_name, kwargs)
            if result is not None:
                out.append((name, result))
        return out

    def _call(self, fn: Callable, ctx: StageContext, name: str, hook_name: str,
              kwargs: dict[str, Any] | None = None) -> Any:
        """One plugin's hook: its exceptions and overruns blamed on it, with the state saved.

        A plugin that raises anything but a MorphogenError, or runs longer than
        ``run.plugin_time_limit`` seconds, stops the run with a PluginError
        naming the plugin, the hook (and so the stage) and the step; the error
        carries the state at the start of the hook (``last_good``).
        """
        limit = self._time_limit
        t0 = time.perf_counter() if limit else 0.0
        try:
            if limit:
                with plugin_deadline(limit, name, hook_name, self.step):
                    result = fn(ctx=ctx, **kwargs) if kwargs else fn(ctx)
            else:  # no deadline: the call alone (it runs several times a step)
                result = fn(ctx=ctx, **kwargs) if kwargs else fn(ctx)
        except MorphogenError as exc:
            if isinstance(exc, PluginError) and exc.last_good is None:
                exc.last_good = self.state.snapshot()
                exc.step = self.step if exc.step is None else exc.step
            raise
        except Exception as exc:
            raise PluginError(f"plugin {name!r} raised {type(exc).__name__} in {hook_name} at "
                              f"step {self.step}: {exc}", step=self.step, plugin=name,
                              hook=hook_name, last_good=self.state.snapshot()) from exc
        elapsed = time.perf_counter() - t0 if limit else 0.0
        if limit and elapsed > limit:
            raise PluginError(f"plugin {name!r} took {elapsed:.3g} s in "
                              f"{hook_name} at step {self.step}, over run.plugin_time_limit = "
                              f"{limit:g} s", step=self.step, plugin=name, hook=hook_name,
                              last_good=self.state.snapshot())
        return result

    def _timed(self, stage: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            return fn()
        finally:
            self.timings[stage] += time.perf_counter() - t0

    # --- stages -------------------------------------------------------------

    def _update_links(self) -> None:
        for fn, ctx, name in self._impls["update_links"]:
            graph = self._call(fn, ctx, name, "update_links")
            if graph is not None:
                if not isinstance(graph, LinkGraph) or graph.n_cells != self.state.n:
                    raise PluginError(f"plugin {ctx.name!r}: update_links must return a "
                                      f"LinkGraph for {self.state.n} cells or None")
                if self.genome.development.numerics.guard and self.graph is not None:
                    self._check_links_kept(self.graph, graph)
                self.graph = graph
                self.born = False
                break
        if self.graph is None or self.graph.n_cells != self.state.n:
            raise PluginError("no plugin built the neighbour links for the current cells "
                              "(update_links)")

    def _check_links_kept(self, old: LinkGraph, new: LinkGraph) -> None:
        """Raise when a rebuild keeps under MIN_LINKS_KEPT of the links per cell."""
        if old.n_links < 2 * old.n_cells or not old.n_cells:
            return  # too few links to tell a loss from a rearrangement
        before, after = old.n_links / old.n_cells, new.n_links / max(new.n_cells, 1)
        if after < MIN_LINKS_KEPT * before:
            lonely = np.flatnonzero(new.degree() == 0)
            cells = lonely[:10].tolist() if len(lonely) else worst_cells(-new.degree())
            raise self._unstable(f"the link graph lost {1 - after / before:.0%} of its links "
                                 f"per cell in one rebuild ({before:.2f} -> {after:.2f}): the "
                                 "embryo flew apart", cells)

    def _divide(self) -> None:
        plans = self._call_each("plan_divisions")
        if not plans:
            return
        n, dim = self.state.n, self.state.dim
        mothers, dirs, gaps = [], [], []
        for name, plan in plans:
            if not isinstance(plan, DivisionPlan):
                raise PluginError(f"plugin {name!r}: plan_divisions returned "
                                  f"{type(plan).__name__}, expected DivisionPlan or None")
            m = np.asarray(plan.mothers, dtype=np.int64).reshape(-1)
            d = np.asarray(plan.directions, dtype=np.float64)
            s = np.asarray(plan.spacing, dtype=np.float64).reshape(-1)
            if d.shape != (len(m), dim) or s.shape != (len(m),):
                raise PluginError(f"plugin {name!r}: plan_divisions at step {self.step}: "
                                  f"{len(m)} mothers need directions ({len(m)}, {dim}) and "
                                  f"spacing ({len(m)},), got {d.shape} and {s.shape}")
            if len(m) and (m.min() < 0 or m.max() >= n):
                raise PluginError(f"plugin {name!r}: plan_divisions named a cell outside "
                                  f"0..{n - 1}")
            if not (np.isfinite(d).all() and np.isfinite(s).all() and (s > 0).all()):
                raise PluginError(f"plugin {name!r}: plan_divisions returned non-finite "
                                  "directions or non-positive spacing")
            mothers.append(m)
            dirs.append(d)
            gaps.append(s)
        m = np.concatenate(mothers)
        if not len(m):
            return
        if len(np.unique(m)) != len(m):
            raise PluginError(f"a cell was named twice as a mother at step {self.step}")
        left = max(self.genome.development.limits.max_cells - n, 0)
        if len(m) > left:
            raise PluginError(f"plan_divisions asked for {len(m)} divisions but only {left} "
                              "cells may still be born (ctx.capacity_left)")
        d = np.concatenate(dirs)
        s = np.concatenate(gaps)
        norm = np.linalg.norm(d, axis=1)
        bad = norm == 0
        if bad.any():
            d[bad] = self.rng.standard_normal((int(bad.sum()), dim))
            norm[bad] = np.linalg.norm(d[bad], axis=1)
        offset = d / norm[:, None] * (0.5 * s)[:, None]
        x = self.state.positions
        centre = x[m].copy()
        x[m] = centre - offset
        daughters = self.state.add_cells(centre + offset, mothers=m, step=self.step)
        self.born = True
        if self._impls["on_divided"]:
            self._call_each("on_divided", mothers=m, daughters=daughters)

    @contextlib.contextmanager
    def evaluated_at(self, x: np.ndarray) -> Iterator[None]:
        """Hooks called inside see ``x`` (N, dim) as ``ctx.positions``, not the state's.

        The one place trial positions are set: integrators evaluate forces,
        Jacobians and energies at positions that are not (yet) the cells'.
        """
        outer = self.trial_positions
        self.trial_positions = x
        try:
            yield
        finally:
            self.trial_positions = outer

    def total_force(self, x: np.ndarray) -> np.ndarray:
        """(N, dim) sum of every plugin's ``cell_forces`` at positions ``x``."""
        with self.evaluated_at(x):
            total = np.zeros_like(x)
            for name, f in self._call_each("cell_forces"):
                f = np.asarray(f)
                if f.shape != x.shape:
                    raise PluginError(f"plugin {name!r}: cell_forces at step {self.step} "
                                      f"returned shape {f.shape}, expected {x.shape} "
                                      "(cells, dimensions)")
                if not np.issubdtype(f.dtype, np.floating):
                    raise PluginError(f"plugin {name!r}: cell_forces returned dtype "
                                      f"{f.dtype}, expected float")
                if not all_finite(f):
                    bad = np.flatnonzero(~np.isfinite(f).all(axis=1))
                    raise PluginError(f"plugin {name!r}: cell_forces at step {self.step} "
                                      f"returned non-finite forces for {len(bad)} cells "
                                      f"(first: {bad[:10].tolist()})")
                total += f
            return total

    def energy(self) -> float:
        """Potential energy of the current configuration (sum of plugins')."""
        return float(sum(e for _, e in self._call_each("potential_energy")))

    # --- numerics (see morphogen.integrate) -----------------------------------

    def _check_jacobians(self) -> None:
        """Refuse a method that needs Jacobians when a force plugin provides none."""
        forces = {name for _, _, name in self._impls["cell_forces"]}
        with_jac = {name for _, _, name in self._impls["force_jacobian"]}
        self._has_jacobian = bool(forces) and forces <= with_jac
        self._conservative = forces <= {name for _, _, name in self._impls["potential_energy"]}
        missing = sorted(forces - with_jac)
        if self.integrator.needs_jacobian and missing:
            raise PluginError(
                f"development.numerics.method {self.integrator.name!r} needs the force "
                "Jacobian, but "
                f"plugin(s) {', '.join(map(repr, missing))} implement cell_forces without "
                "force_jacobian; add a force_jacobian hook (return None if the forces do not "
                "depend on positions) or use method euler, rk23 or rkc")

    def total_jacobian(self, x: np.ndarray) -> Any:
        """(N·dim, N·dim) sparse sum of every plugin's ``force_jacobian`` at ``x``, or None."""
        import scipy.sparse as sp

        with self.evaluated_at(x):
            total = None
            size = x.size
            for name, jac in self._call_each("force_jacobian"):
                if not sp.issparse(jac):
                    jac = sp.csr_matrix(np.asarray(jac, dtype=np.float64))
                if jac.shape != (size, size):
                    raise PluginError(f"plugin {name!r}: force_jacobian returned shape "
                                      f"{jac.shape}, expected {(size, size)} (cells · dim)")
                total = jac if total is None else total + jac
            return total

    def _energy_before(self, x: np.ndarray) -> float:
        """Energy at the step's start: last step's end value when nothing changed since."""
        memo = self._energy_memo
        if memo is not None and memo[0] is self.graph and np.array_equal(memo[2], x):
            return float(memo[1])
        return self._energy_at(x)

    def _energy_at(self, x: np.ndarray) -> float:
        with self.evaluated_at(x):
            return self.energy()

    def system(self) -> System:
        """The dynamics of the current step, as the integrators see it."""
        mobility = self._mobility_table[self.state.column("module")]
        return System(force=self.total_force, mobility=mobility,
                      jacobian=self.total_jacobian if self._has_jacobian else None,
                      length=self._r_e_min, key=self.graph)

    def forget_caches(self) -> None:
        """Drop what is kept only to save work (the energy of the last state): after the
        state was replaced from outside, e.g. by :func:`morphogen.checkpoint.apply`."""
        self._energy_memo = None

    def stability(self) -> dict[str, Any]:
        """Largest stable dt estimates at the current positions (see ``stability_estimate``)."""
        if not self._impls["cell_forces"] or self.graph is None or self.state.n < 2:
            return {}
        return stability_estimate(self.system(), self.state.positions.copy())

    def _unstable(self, what: str, cells: list[int], suggested: float | None = None
                  ) -> SimulationError:
        """A SimulationError for this step, with the last good state (before it)."""
        estimate: dict[str, Any] = {}
        try:
            estimate = self.stability()
        except Exception:  # the estimate is advice only; never mask the real error
            estimate = {}
        dt_euler = estimate.get("dt_euler")
        if suggested is None:
            suggested = 0.5 * dt_euler if dt_euler else self.dt / 4
        bound = f"; largest stable explicit-Euler dt ~ {dt_euler:.3g}" if dt_euler else ""
        other = ("" if self.integrator.name == "implicit"
                 else " or development.numerics.method rkc / implicit (stable for stiff "
                 "springs)")
        return SimulationError(
            f"step {self.step}: {what}; worst cells {cells}. The method "
            f"{self.integrator.name!r} with dt {self.dt:g} is unstable here{bound}: try "
            f"dt {suggested:.3g}{other}. The last good state (before step {self.step}) is "
            "saved.",
            step=self.step, cells=cells, suggested_dt=suggested,
            last_good=self.state.snapshot())

    def _mechanics(self) -> None:
        x = self.state.positions
        if not (self._impls["cell_forces"] or self._impls["constrain_positions"]):
            return
        guard = self.genome.development.numerics.guard
        speed = None
        if self._impls["cell_forces"] and self.fire is not None and not self._may_divide():
            system = self.system()
            force = system.force(x)
            self.integrator.stats.force_evals += 1
            # the overdamped speed |F_i|/γ_i at the step's start: what an Euler step would move
            speed = float(cell_error(system.mobility[:, None] * force).max()) if len(x) else 0.0
            new = self.fire.advance(x, force, system.mobility)
            self._energy_memo = None
        elif self._impls["cell_forces"]:
            if self.fire is not None and self.fire.iterations:
                self.fire.reset()
            check_energy = guard and self._conservative and self._impls["potential_energy"]
            e0 = self._energy_before(x) if check_energy else 0.0
            try:
                new = self.integrator.advance(x, self.system(), self.dt)
            except IntegrationError as exc:
                raise self._unstable(str(exc), exc.cells, exc.suggested_dt) from None
            if check_energy and all_finite(new):
                e1 = self._energy_at(new)
                self._energy_memo = (self.graph, e1, new)
                slack = self.integrator.energy_slack(len(x), self._k_max, self._r_e_min)
                if not e1 <= e0 + 1e-9 * max(abs(e0), abs(e1), 1e-300) + slack:
                    moved = cell_error(new - x)
                    raise self._unstable(f"the mechanics step raised the potential energy "
                                         f"from {e0:.6g} to {e1:.6g} (overdamped motion "
                                         "must lower it)", worst_cells(moved))
        else:
            new = x.copy()
        constrained = not self._impls["constrain_positions"]
        for fn, ctx, name in self._impls["constrain_positions"]:
            with self.evaluated_at(new):
                out = self._call(fn, ctx, name, "constrain_positions")
            if out is not None:
                out = np.asarray(out, dtype=np.float64)
                if out.shape != new.shape:
                    raise PluginError(f"plugin {name!r}: constrain_positions returned shape "
                                      f"{out.shape}, expected {new.shape}")
                new = out
                constrained = True
        if not all_finite(new):
            finite = np.isfinite(new).all(axis=1)
            worst = np.flatnonzero(~finite)[:10].tolist()
            raise self._unstable(f"non-finite positions in {int((~finite).sum())} cells", worst)
        move = None  # (N,) squared moves of the step: for the guard and the settle speed
        if len(x) and (guard or speed is None):
            moved = new - x
            move = np.einsum("ij,ij->i", moved, moved)
        if guard and move is not None:
            bound = MAX_STEP_MOVE * self._r_e_min
            if move.max() > bound * bound:
                raise self._unstable(f"a cell moved {np.sqrt(move.max()):.3g} in one mechanics "
                                     f"step, more than the smallest r_e = {bound:g} (an "
                                     "explosion)", worst_cells(move))
        if guard and constrained and self.graph is not None and self.graph.n_links:
            r = self.graph.measure(new)[1]  # memoised: the next step's forces reuse it
            limit = 0.5 * self._r_c_min
            if r.min() < limit:
                close = self.graph.links[worst_cells(-r, 5)].reshape(-1)
                raise self._unstable(f"linked cells closer than r_c/2 = {limit:g} "
                                     f"(closest {r.min():.3g})",
                                     list(dict.fromkeys(close.tolist())))
        if speed is not None:  # FIRE: the overdamped speed at the step's start
            self.last_speed = speed
        else:
            self.last_speed = float(np.sqrt(np.max(move))) / self.dt if move is not None else 0.0
        self.state.positions = new
        if constrained and self._impls["constrain_positions"]:
            self._energy_memo = None  # the projection moved cells: energy changed

    def _may_divide(self) -> bool:
        """Whether some cell may still divide (else the embryo only settles)."""
        return (self.state.n < self.genome.development.limits.max_cells
                and bool(self.state.column("can_divide").any())
                and self.implemented("plan_divisions"))

    def _settled(self) -> bool:
        limit = self.genome.development.limits.settle_speed
        if limit is None:
            return False
        return not self._may_divide() and self.last_speed < limit

    def _disconnected(self) -> bool:
        """Whether two or more cells have no link at all (they flew apart or never met)."""
        return self.state.n >= 2 and (self.graph is None or self.graph.n_links == 0)

    # --- running --------------------------------------------------------------

    def start(self) -> None:
        """Build the first links and call ``on_start``; a long run that may grow large
        loads the compiled loops first (:func:`morphogen.kernels.worth_loading`)."""
        if kernels.worth_loading(self.genome.development.limits.max_cells, self._max_steps):
            kernels.available()
        self._timed("neighbours", self._update_links)
        self._call_each("on_start")

    def step_once(self) -> str:
        """Run one step, stage by stage in the order of ``hookspecs.STAGES``; returns a
        stop reason or ''."""
        observe = bool(self._impls["on_stage_end"])  # on_stage_end: only when implemented
        self._stop_reason = ""
        for stage, _ in STAGES:
            triggers = STAGE_TRIGGERS[stage]
            if triggers and not any(self._impls[h] for h in triggers):
                continue  # no enabled plugin implements the stage: it costs nothing
            self._stages[stage]()
            if observe:
                self._call_each("on_stage_end", stage=stage)
        reason = self._stop_reason
        self.step += 1
        if not reason and self._settled():
            reason = "settled"
        if not reason and self.step >= self._max_steps:
            reason = "max_steps"
        if reason in ("settled", "max_steps") and self._disconnected():
            reason = "disconnected"
        return reason

    # --- the stages: what each does besides calling its hooks -----------------

    def _stage_neighbours(self) -> None:
        self._timed("neighbours", self._update_links)

    def _stage_signals(self) -> None:
        self._timed("signals", functools.partial(self._call_each, "compute_signals"))

    def _stage_expression(self) -> None:
        self._timed("expression", functools.partial(self._call_each, "express_genes"))

    def _stage_fields(self) -> None:
        self.state.column("can_divide")[:] = True   # the fields clear it afresh
        self._timed("fields", functools.partial(self._call_each, "compute_fields"))

    def _stage_division(self) -> None:
        self._timed("division", self._divide)
        if self.born:  # the daughters are linked before the mechanics moves them
            self._timed("neighbours", self._update_links)

    def _stage_mechanics(self) -> None:
        self._timed("mechanics", self._mechanics)

    def _stage_step_end(self) -> None:
        t0 = time.perf_counter()
        if self._impls["on_step_end"]:
            self._call_each("on_step_end")
        for name, why in self._call_each("should_stop"):
            self._stop_reason = f"{name}: {why}"
            break
        self.timings["step_end"] += time.perf_counter() - t0

    def run(self, steps: int | None = None,
            progress: Callable[[Simulation], None] | None = None,
            checkpoint_every: int = 0,
            checkpoint_path: str | os.PathLike[str] | None = None,
            finish: bool = True) -> Embryo:
        """Develop until a stop condition holds; returns the embryo.

        Args:
            steps: override ``development.limits.max_steps``.
            progress: called after every step.
            checkpoint_every: write the whole state to ``checkpoint_path`` every
                this many steps (0: never); :func:`morphogen.checkpoint.restore`
                continues from it, bit for bit.
            finish: call the ``on_finish`` hooks (False: development goes on
                after this, e.g. after an ablation, and they are called then).
        """
        self._max_steps = (int(steps) if steps is not None
                           else self.genome.development.limits.max_steps)
        if checkpoint_every and checkpoint_path is None:
            raise ValueError("checkpoint_every needs a checkpoint_path")
        saving_to = checkpoint_path if checkpoint_every else None
        if self.step == 0 and self.graph is None:
            self.start()
        reason = self.stop_reason  # set when resumed from a checkpoint of a finished run
        while not reason:
            reason = self.step_once()
            if saving_to is not None and not reason and self.step % checkpoint_every == 0:
                from morphogen import checkpoint

                checkpoint.save(self, saving_to)
            if progress is not None:
                progress(self)
        self.stop_reason = reason
        embryo = self.embryo()
        if finish and self._impls["on_finish"]:
            self._call_each("on_finish", embryo=embryo)
        return embryo

    def remove_cells(self, mask: np.ndarray, reason: str = "ablation") -> int:
        """Cut the cells where ``mask`` (N,) is True out of the embryo (an ablation);
        returns how many. The links are rebuilt from scratch at the next step, the
        integrator and the minimiser forget their motion, a stopped run may go on
        (``run`` again), and the ``on_removed`` hooks hear of it (``reason``).

        Raises:
            GenomeError: the cut would leave no cell.
        """
        mask = np.asarray(mask, bool)
        removed = int(mask.sum())
        if removed == self.state.n:
            raise GenomeError(f"the cut removes all {removed} cells")
        if removed:
            cells = self.state.column("id")[mask].copy()
            last = self.state.positions[mask].copy()
            self.state.remove(mask)
            self.graph = None
            self.born = True
            self._energy_memo = None
            stats = self.integrator.stats
            self.integrator = make_integrator(self.genome.development.numerics)
            self.integrator.stats = stats
            if self.fire is not None:
                self.fire.reset()
            if self._impls["on_removed"]:
                self._call_each("on_removed", cells=cells, positions=last, reason=reason)
        self.stop_reason = ""
        self.last_speed = float("inf")
        return removed

    def embryo(self) -> Embryo:
        """The current state as an :class:`Embryo` (copies)."""
        snap = self.state.snapshot()
        gradients = {c.name: snap[c.name] for c in self.state.columns.values() if c.gradient}
        return Embryo(
            positions=snap.pop("positions"),
            links=self.graph.links.copy() if self.graph is not None
            else np.empty((0, 2), np.int64),
            cell_type=snap["cell_type"].astype(np.int64),
            type_names=tuple(self.type_names),
            module=snap["module"].astype(np.int64),
            module_names=tuple(self.module_names),
            gradients=gradients,
            columns=snap,
            step=self.step,
            seed=self.seed,
            stop_reason=self.stop_reason,
            energy=self.energy() if self._impls["potential_energy"] else float("nan"),
            timings=dict(self.timings),
            genome=self.genome,
            numerics=self.numerics_summary(),
        )

    def numerics_summary(self) -> dict[str, Any]:
        """Method and counters of the integrator (``stability()`` gives the dt bounds)."""
        numerics = self.genome.development.numerics
        return {"method": numerics.method, "dt": numerics.dt,
                **self.integrator.stats.as_dict()}


def develop(genome: Any, *, seed: int | None = 0, plugins: Sequence[Any] = (),
            recorder: Any = None, steps: int | None = None) -> Embryo:
    """Grow an embryo from a genome.

    Args:
        genome: path of a genome file, a mapping, or a loaded genome.
        seed: seed of the single random generator of the run.
        plugins: extra plugin objects enabled for this run.
        recorder: a recorder plugin, or None.
        steps: override ``development.limits.max_steps``.

    Returns:
        The final :class:`Embryo`.

    Raises:
        GenomeError: bad genome. PluginError: bad plugin or plugin return
        value. SimulationError: numerical blow-up (names step, cells, dt).
    """
    return Simulation(genome, seed=seed, plugins=plugins, recorder=recorder).run(steps)
