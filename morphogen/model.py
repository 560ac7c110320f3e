"""The Model of a development run: the compiled genome and its plugins, never changed.

A run is a :class:`Model` and a :class:`~morphogen.data.Data`, advanced by
:func:`morphogen.engine.step`, as in MuJoCo's ``mjModel``/``mjData``: the Model
is what the genome and the enabled plugins decide once (which hooks run, the
per-module self-assembly table, the cell types, the columns); the Data is
everything that changes from step to step. Two runs of one Model with the same
seed give the same bits; a checkpoint is a Data on disk.

    model = compile_model("genomes/quadruped.yaml")
    data = new_data(model, seed=0)      # morphogen.data
    while not engine.step(model, data): ...
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
import pluggy

from morphogen.behaviour import Column
from morphogen.errors import PluginError
from morphogen.genome import SelfAssembly, load_genome
from morphogen.hookspecs import ALL_HOOKS
from morphogen.integrate import integrator_class
from morphogen.registry import PluginEntry, PluginRegistry, new_manager

#: Hooks called with a run's ``ctx`` (the others take the genome, at set-up).
RUN_HOOKS = tuple(h for h in ALL_HOOKS if h not in (
    "declare_behaviour", "genome_columns", "genome_cell_types", "check_genome",
    "expectation_kinds", "division_kinds"))

SA_FIELDS = tuple(SelfAssembly.model_fields)

#: One implementation of a run hook: the function and the name of its plugin.
HookImpl = tuple[Callable[..., Any], str]


@dataclass(frozen=True)
class PluginParams:
    """A plugin's genome parameters in one run.

    Attributes:
        params: its parameters (genome scope, or the first module enabling it), or None.
        per_module: per module index, its parameters there (None where off).
    """

    params: Any
    per_module: tuple[Any, ...]


@dataclass(frozen=True)
class Model:
    """What a genome and its plugins fix for a whole run (see the module).

    Attributes:
        genome: the validated genome.
        registry: every available plugin.
        manager: the plugin manager of the enabled plugins.
        enabled: the enabled plugins, in registration order.
        params: per enabled plugin name, its :class:`PluginParams`.
        hooks: per run hook (:data:`RUN_HOOKS`), its implementations in call order.
        columns: the plugins' per-cell columns (beside the core ones).
        module_names: (M,) module names; a cell's ``module`` column indexes them.
        type_names: cell type names, indexed by the ``cell_type`` column.
        type_index: cell type name -> index.
        module_type: (M,) int32, the ``cell_type`` of a module's cells with no identity yet.
        sa_table: per self-assembly field, (M,) float64 values per module.
        mobility: (M,) float64, 1/γ per module.
        k_max: the largest spring constant of the table.
        r_e_min, r_c_min: the smallest equilibrium and contact distances (length units).
        dt: the development step (time units).
        plugin_time_limit: seconds a hook call may take (``development.limits``), or None.
        observed: whether a plugin reads every column (a recorder).
        has_jacobian: every force plugin provides its Jacobian.
        conservative: every force plugin provides its potential energy.
    """

    genome: Any
    registry: PluginRegistry
    manager: pluggy.PluginManager
    enabled: tuple[PluginEntry, ...]
    params: Mapping[str, PluginParams]
    hooks: Mapping[str, tuple[HookImpl, ...]]
    columns: tuple[Column, ...]
    module_names: tuple[str, ...]
    type_names: tuple[str, ...]
    type_index: Mapping[str, int]
    module_type: np.ndarray
    sa_table: Mapping[str, np.ndarray]
    mobility: np.ndarray
    k_max: float
    r_e_min: float
    r_c_min: float
    dt: float
    plugin_time_limit: float | None
    observed: bool
    has_jacobian: bool
    conservative: bool

    def implemented(self, hook_name: str) -> bool:
        """Whether any enabled plugin implements ``hook_name``."""
        return bool(self.hooks.get(hook_name))

    @property
    def enabled_plugins(self) -> list[str]:
        """Names of the enabled plugins."""
        return [e.behaviour.name for e in self.enabled]


def compile_model(genome: Any, *, plugins: Sequence[Any] = (), recorder: Any = None,
                  allow_outside_paths: bool = False) -> Model:
    """The Model of a genome (a loaded genome, a path or a mapping) with extra plugins.

    Raises:
        GenomeError: a bad genome. PluginError: a plugin's declaration, hooks or
        columns are bad, or the numerical method needs a Jacobian a force plugin lacks.
    """
    extra = [*plugins, *([recorder] if recorder is not None else [])]
    registry = PluginRegistry(extra)
    genome = load_genome(genome, registry=registry, allow_outside_paths=allow_outside_paths)
    manager, enabled, params = _enable_plugins(genome, registry)
    hooks = _run_hooks(manager)
    has_jacobian, conservative = _check_jacobians(genome, hooks)
    columns = [c for e in enabled for c in e.behaviour.columns]
    for _, found in _call_setup(manager, genome, "genome_columns"):
        columns.extend(found)
    module_names = tuple(genome.module_names)
    type_names, module_type = _cell_types(manager, genome, module_names)
    sa_table = {f: np.array([getattr(m.sa, f) for m in genome.modules.values()],
                            dtype=np.float64) for f in SA_FIELDS}
    return Model(
        genome=genome, registry=registry, manager=manager, enabled=tuple(enabled),
        params=MappingProxyType(params), hooks=MappingProxyType(hooks),
        columns=tuple(columns), module_names=module_names, type_names=type_names,
        type_index=MappingProxyType({t: i for i, t in enumerate(type_names)}),
        module_type=module_type, sa_table=MappingProxyType(sa_table),
        mobility=1.0 / sa_table["gamma"], k_max=float(np.max(sa_table["k"])),
        r_e_min=float(np.min(sa_table["r_e"])), r_c_min=float(np.min(sa_table["r_c"])),
        dt=float(genome.development.numerics.dt),
        plugin_time_limit=genome.development.limits.plugin_time_limit,
        observed=any(e.behaviour.observes_all for e in enabled),
        has_jacobian=has_jacobian, conservative=conservative)


def _enable_plugins(genome: Any, registry: PluginRegistry
                    ) -> tuple[pluggy.PluginManager, list[PluginEntry], dict[str, PluginParams]]:
    """The plugins the genome enables, registered with a manager of their own."""
    manager, enabled, params = new_manager(), [], {}
    modules = list(genome.modules.values())
    for entry in registry:
        b = entry.behaviour
        if b.scope == "section":
            continue  # a genome section read by another phase: no part in development
        if b.scope == "module":
            per_module = tuple(getattr(m.behaviours, b.name) for m in modules)
            on = any(p is not None for p in per_module)
            own = next((p for p in per_module if p is not None), None)
        else:
            own = getattr(genome.development.behaviours, b.name, None)
            per_module = tuple(own for _ in modules)
            on = own is not None or b.name in registry.extra_names
            if own is None and b.params is not None and on:
                own = b.params()
        if not on or (b.default and b.needed is not None and not b.needed(genome)):
            continue
        manager.register(entry.plugin, name=b.name)
        enabled.append(entry)
        params[b.name] = PluginParams(own, per_module)
    try:
        manager.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(str(exc)) from None
    return manager, enabled, params


def _run_hooks(manager: pluggy.PluginManager) -> dict[str, tuple[HookImpl, ...]]:
    """Per run hook, its implementations in call order (pluggy's, last registered last)."""
    hooks: dict[str, tuple[HookImpl, ...]] = {}
    for hook_name in RUN_HOOKS:
        impls = []
        for impl in reversed(getattr(manager.hook, hook_name).get_hookimpls()):
            if impl.hookwrapper or impl.wrapper:
                raise PluginError(f"plugin {impl.plugin_name!r}: hook wrappers are not "
                                  f"supported ({hook_name})")
            impls.append((impl.function, impl.plugin_name))
        hooks[hook_name] = tuple(impls)
    return hooks


def _call_setup(manager: pluggy.PluginManager, genome: Any, hook_name: str
                ) -> list[tuple[str, Any]]:
    """Call a set-up hook (argument ``genome``) of every enabled plugin."""
    out = []
    for impl in reversed(getattr(manager.hook, hook_name).get_hookimpls()):
        result = impl.function(genome=genome)
        if result is not None:
            out.append((impl.plugin_name, result))
    return out


def _cell_types(manager: pluggy.PluginManager, genome: Any, module_names: tuple[str, ...]
                ) -> tuple[tuple[str, ...], np.ndarray]:
    """The cell type names (each module, then its plugins' types) and (M,) each module's."""
    per_module: dict[str, list[str]] = {m: [] for m in module_names}
    for name, found in _call_setup(manager, genome, "genome_cell_types"):
        for module, types in dict(found).items():
            if module not in per_module:
                raise PluginError(f"plugin {name!r}: genome_cell_types names module "
                                  f"{module!r}, which the genome does not have")
            per_module[module].extend(types)
    type_names: list[str] = []
    module_type = np.zeros(len(module_names), dtype=np.int32)
    for m, module in enumerate(module_names):
        module_type[m] = len(type_names)
        type_names.append(module)
        type_names.extend(f"{module}.{t}" for t in per_module[module])
    return tuple(type_names), module_type


def _check_jacobians(genome: Any, hooks: Mapping[str, tuple[HookImpl, ...]]
                     ) -> tuple[bool, bool]:
    """(has_jacobian, conservative); refuses a method that needs Jacobians when a
    force plugin provides none."""
    forces = {name for _, name in hooks["cell_forces"]}
    with_jac = {name for _, name in hooks["force_jacobian"]}
    conservative = forces <= {name for _, name in hooks["potential_energy"]}
    missing = sorted(forces - with_jac)
    method = integrator_class(genome.development.numerics)
    if method.needs_jacobian and missing:
        raise PluginError(
            f"development.numerics.method {method.name!r} needs the force Jacobian, but "
            f"plugin(s) {', '.join(map(repr, missing))} implement cell_forces without "
            "force_jacobian; add a force_jacobian hook (return None if the forces do not "
            "depend on positions) or use method euler, rk23 or rkc")
    return bool(forces) and forces <= with_jac, conservative
