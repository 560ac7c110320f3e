"""The step protocol: stages in a fixed order, each calling one hook.

See :mod:`morphogen.hookspecs` for the protocol itself. The scheduler calls
each plugin's implementation with that plugin's own context (so ``ctx.params``
is its own), times every stage, checks what plugins return, and skips every
hook that no enabled plugin implements.
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pluggy

from morphogen.behaviour import DivisionPlan
from morphogen.context import StageContext
from morphogen.embryo import Embryo
from morphogen.errors import PluginError, SimulationError
from morphogen.genome import load_genome
from morphogen.hookspecs import STAGES
from morphogen.integrate import METHODS
from morphogen.neighbors import LinkGraph
from morphogen.registry import PluginRegistry, new_manager
from morphogen.state import CellState

SA_FIELDS = ("d", "r_c", "r_e", "r_0", "p", "delta", "k", "gamma")


class Simulation:
    """One development run of a genome.

    Args:
        genome: a loaded genome, a path, or a mapping.
        seed: seed of the run's single ``numpy.random.Generator``.
        plugins: extra plugin objects, enabled for this run.
        recorder: a recording plugin (same hooks as any plugin), or None.
    """

    def __init__(self, genome: Any, *, seed: int | None = 0, plugins: Sequence[Any] = (),
                 recorder: Any = None) -> None:
        extra = [*plugins, *([recorder] if recorder is not None else [])]
        self.registry = PluginRegistry(extra)
        self.genome = load_genome(genome, registry=self.registry)
        if seed is None:
            warnings.warn("no seed given: using seed 0", stacklevel=2)
            seed = 0
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.dt = float(self.genome.numerics.dt)
        self.step = 0
        self.born = True
        self.graph: LinkGraph | None = None
        self.trial_positions: np.ndarray | None = None
        self.type_names: list[str] = ["cell"]
        self.stop_reason = ""
        self.timings: dict[str, float] = {name: 0.0 for name, _ in STAGES}
        self.last_speed = float("inf")
        self._max_steps = self.genome.run.max_steps
        self.module_names = self.genome.module_names
        self.sa_table = {f: np.array([getattr(m.sa, f) for m in self.genome.modules.values()],
                                     dtype=np.float64) for f in SA_FIELDS}
        self._mobility_table = 1.0 / self.sa_table["gamma"]
        self._integrate = METHODS[self.genome.numerics.method]
        self._enable_plugins()
        columns = [c for e in self._enabled for c in e.behaviour.columns]
        self.state = CellState(self.genome.dimensions, columns, capacity=64)
        self._place_initial_cells()

    # --- set-up ------------------------------------------------------------

    def _enable_plugins(self) -> None:
        genome, self._enabled = self.genome, []
        self.pm: pluggy.PluginManager = new_manager()
        self._contexts: dict[str, StageContext] = {}
        modules = list(genome.modules.values())
        for entry in self.registry:
            b = entry.behaviour
            if b.scope == "module":
                per_module = tuple(getattr(m.behaviours, b.name) for m in modules)
                on = any(p is not None for p in per_module)
                params = next((p for p in per_module if p is not None), None)
            else:
                params = getattr(genome.plugins, b.name, None)
                per_module = tuple(params for _ in modules)
                on = params is not None or b.name in self.registry.extra_names
                if params is None and b.params is not None and on:
                    params = b.params()
            if not on:
                continue
            self.pm.register(entry.plugin, name=b.name)
            self._enabled.append(entry)
            self._contexts[b.name] = StageContext(self, b.name, params, per_module)
        try:
            self.pm.check_pending()
        except pluggy.PluginValidationError as exc:
            raise PluginError(str(exc)) from None
        self._impls: dict[str, list[tuple[Callable, StageContext, str]]] = {}
        for hook_name in ("on_start", "update_links", "compute_signals", "express_genes",
                          "compute_fields", "plan_divisions", "on_divided", "cell_forces",
                          "constrain_positions", "potential_energy", "on_step_end",
                          "should_stop", "on_finish"):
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
        positions = genome.initial_cells.positions or [[0.0] * genome.dimensions]
        module = self.module_names.index(genome.start_module)
        self.state.add_cells(np.array(positions, dtype=np.float64), step=0, module=module)

    # --- hook calls ----------------------------------------------------------

    def _call_each(self, hook_name: str, **kwargs: Any) -> list[tuple[str, Any]]:
        out = []
        for fn, ctx, name in self._impls[hook_name]:
            result = fn(ctx=ctx, **kwargs) if kwargs else fn(ctx)
            if result is not None:
                out.append((name, result))
        return out

    def _timed(self, stage: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            return fn()
        finally:
            self.timings[stage] += time.perf_counter() - t0

    # --- stages -------------------------------------------------------------

    def _update_links(self) -> None:
        for fn, ctx, _ in self._impls["update_links"]:
            graph = fn(ctx)
            if graph is not None:
                if not isinstance(graph, LinkGraph) or graph.n_cells != self.state.n:
                    raise PluginError(f"plugin {ctx.name!r}: update_links must return a "
                                      f"LinkGraph for {self.state.n} cells or None")
                self.graph = graph
                self.born = False
                break
        if self.graph is None or self.graph.n_cells != self.state.n:
            raise PluginError("no plugin built the neighbour links for the current cells "
                              "(update_links)")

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
        left = max(self.genome.run.max_cells - n, 0)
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

    def total_force(self, x: np.ndarray) -> np.ndarray:
        """(N, dim) sum of every plugin's ``cell_forces`` at positions ``x``."""
        self.trial_positions = x
        try:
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
                total += f
            return total
        finally:
            self.trial_positions = None

    def energy(self) -> float:
        """Potential energy of the current configuration (sum of plugins')."""
        return float(sum(e for _, e in self._call_each("potential_energy")))

    def _mechanics(self) -> None:
        x = self.state.positions
        if not (self._impls["cell_forces"] or self._impls["constrain_positions"]):
            return
        mobility = self._mobility_table[self.state.column("module")]
        new = self._integrate(x, self.total_force, self.dt, mobility) \
            if self._impls["cell_forces"] else x.copy()
        for fn, ctx, name in self._impls["constrain_positions"]:
            self.trial_positions = new
            try:
                out = fn(ctx)
            finally:
                self.trial_positions = None
            if out is not None:
                out = np.asarray(out, dtype=np.float64)
                if out.shape != new.shape:
                    raise PluginError(f"plugin {name!r}: constrain_positions returned shape "
                                      f"{out.shape}, expected {new.shape}")
                new = out
        finite = np.isfinite(new).all(axis=1)
        if not finite.all():
            worst = np.flatnonzero(~finite)[:10].tolist()
            raise SimulationError(
                f"step {self.step}: non-finite positions in {int((~finite).sum())} cells "
                f"(first: {worst}); try a smaller dt, e.g. {self.dt / 4:g}",
                step=self.step, cells=worst, suggested_dt=self.dt / 4,
                last_good=self.state.snapshot())
        self.last_speed = float(np.sqrt(np.max(np.einsum("ij,ij->i", new - x, new - x)))
                                ) / self.dt if len(x) else 0.0
        self.state.positions = new

    def _settled(self) -> bool:
        limit = self.genome.run.settle_speed
        if limit is None:
            return False
        may_divide = (self.state.n < self.genome.run.max_cells
                      and bool(self.state.column("can_divide").any())
                      and self.implemented("plan_divisions"))
        return not may_divide and self.last_speed < limit

    # --- running --------------------------------------------------------------

    def start(self) -> None:
        """Build the first links and call ``on_start``."""
        self._timed("neighbours", self._update_links)
        self._call_each("on_start")

    def step_once(self) -> str:
        """Run one step; returns a stop reason or ''."""
        self._timed("neighbours", self._update_links)
        for stage, hook in (("signals", "compute_signals"), ("expression", "express_genes"),
                            ("fields", "compute_fields")):
            if self._impls[hook]:
                self._timed(stage, functools.partial(self._call_each, hook))
        if self._impls["plan_divisions"]:
            self._timed("division", self._divide)
            if self.born:
                self._timed("neighbours", self._update_links)
        self._timed("mechanics", self._mechanics)
        reason = ""
        t0 = time.perf_counter()
        if self._impls["on_step_end"]:
            self._call_each("on_step_end")
        for name, why in self._call_each("should_stop"):
            reason = f"{name}: {why}"
            break
        self.timings["step_end"] += time.perf_counter() - t0
        self.step += 1
        if not reason and self._settled():
            reason = "settled"
        if not reason and self.step >= self._max_steps:
            reason = "max_steps"
        return reason

    def run(self, steps: int | None = None,
            progress: Callable[[Simulation], None] | None = None) -> Embryo:
        """Develop until a stop condition holds; returns the embryo."""
        self._max_steps = int(steps) if steps is not None else self.genome.run.max_steps
        if self.step == 0 and self.graph is None:
            self.start()
        reason = ""
        while not reason:
            reason = self.step_once()
            if progress is not None:
                progress(self)
        self.stop_reason = reason
        embryo = self.embryo()
        if self._impls["on_finish"]:
            self._call_each("on_finish", embryo=embryo)
        return embryo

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
        )


def develop(genome: Any, *, seed: int | None = 0, plugins: Sequence[Any] = (),
            recorder: Any = None, steps: int | None = None) -> Embryo:
    """Grow an embryo from a genome.

    Args:
        genome: path of a genome file, a mapping, or a loaded genome.
        seed: seed of the single random generator of the run.
        plugins: extra plugin objects enabled for this run.
        recorder: a recorder plugin, or None.
        steps: override ``run.max_steps``.

    Returns:
        The final :class:`Embryo`.

    Raises:
        GenomeError: bad genome. PluginError: bad plugin or plugin return
        value. SimulationError: numerical blow-up (names step, cells, dt).
    """
    return Simulation(genome, seed=seed, plugins=plugins, recorder=recorder).run(steps)
