"""The Data of a development run: everything that changes from step to step.

Beside its :class:`~morphogen.model.Model` (what never changes), a run is one
:class:`Data`: the cells (:class:`~morphogen.state.CellState`), the link graph,
the random generator, the step, the integrator and the FIRE minimiser with
their memory, and the stop reason. :mod:`morphogen.checkpoint` writes a Data to
disk and reads it back; what it leaves out is only kept to save work (the
energy of the last state, the plugins' memos in their contexts), and is
recomputed to the same values.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from morphogen.context import StageContext
from morphogen.errors import PluginError
from morphogen.hookspecs import STAGES
from morphogen.integrate import Integrator, make_integrator
from morphogen.model import Model
from morphogen.neighbors import LinkGraph
from morphogen.relax import Fire
from morphogen.state import CellState

#: One implementation of a run hook bound to this run: the function, its plugin's
#: context and the plugin's name.
BoundHook = tuple[Callable[..., Any], StageContext, str]


@dataclass
class Data:
    """The changing state of one run of a Model.

    Attributes:
        seed: the seed of ``rng``.
        rng: the run's one random generator.
        state: positions (N, dim) and per-cell columns.
        integrator: the numerical method with its counters and step-size memory.
        fire: the FIRE minimiser's state while settling (None unless ``numerics.settle: fire``).
        max_steps: the step at which development stops.
        graph: the neighbour links of the current cells, or None before the first build.
        step: steps done.
        born: cells were born (or removed) since the links were last built.
        stop_reason: why development stopped ('' while it goes on).
        last_speed: the largest cell speed of the last mechanics step (length / time).
        timings: seconds spent per stage of ``hookspecs.STAGES``.
        trial_positions: (N, dim) positions forces are evaluated at, when not the cells'.
        contexts: per enabled plugin, the ``ctx`` its hooks get (with its memo).
        hooks: per run hook, the Model's implementations bound to their contexts.
        energy_memo: (graph, energy, positions) of the last mechanics step's end, a cache.
    """

    seed: int
    rng: np.random.Generator
    state: CellState
    integrator: Integrator
    fire: Fire | None
    max_steps: int
    graph: LinkGraph | None = None
    step: int = 0
    born: bool = True
    stop_reason: str = ""
    last_speed: float = float("inf")
    timings: dict[str, float] = field(default_factory=lambda: {n: 0.0 for n, _ in STAGES})
    trial_positions: np.ndarray | None = None
    contexts: dict[str, StageContext] = field(default_factory=dict)
    hooks: dict[str, tuple[BoundHook, ...]] = field(default_factory=dict)
    energy_memo: tuple[Any, float, np.ndarray] | None = None

    def forget_caches(self) -> None:
        """Drop what is kept only to save work (the energy of the last state): after the
        state was replaced from outside, e.g. by :func:`morphogen.checkpoint.apply`."""
        self.energy_memo = None


def new_data(model: Model, seed: int | None = 0) -> Data:
    """A run's Data at step 0: the genome's first cells, no links yet.

    Raises:
        PluginError: two plugins declare a column of one name.
    """
    if seed is None:
        warnings.warn("no seed given: using seed 0", stacklevel=3)
        seed = 0
    genome = model.genome
    numerics = genome.development.numerics
    try:
        state = CellState(genome.dimensions, model.columns, capacity=64)
    except ValueError as exc:
        raise PluginError(str(exc)) from None
    dt = model.dt
    data = Data(seed=int(seed), rng=np.random.default_rng(int(seed)), state=state,
                integrator=make_integrator(numerics),
                fire=Fire(dt, numerics.fire_dt_max * dt) if numerics.settle == "fire" else None,
                max_steps=genome.development.limits.max_steps)
    data.contexts = {name: StageContext(model, data, name, p.params, p.per_module)
                     for name, p in model.params.items()}
    data.hooks = {hook: tuple((fn, data.contexts[name], name) for fn, name in impls)
                  for hook, impls in model.hooks.items()}
    positions = genome.development.start.positions or [[0.0] * genome.dimensions]
    module = model.module_names.index(genome.start_module)
    new = state.add_cells(np.array(positions, dtype=np.float64), step=0, module=module)
    state.column("cell_type")[new] = model.module_type[module]
    return data
