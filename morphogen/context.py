"""What a plugin's hook sees: ``ctx``, one per plugin per run."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from morphogen.rows import all_true

if TYPE_CHECKING:
    from morphogen.behaviour import Column
    from morphogen.data import Data
    from morphogen.model import Model
    from morphogen.neighbors import LinkGraph


class StageContext:
    """The live view of a run handed to every stage hook.

    Attributes read from the run (views, not copies):
        positions: (N, dim) float64; trial positions during a force evaluation.
        links: (E, 2) int64 neighbour pairs ``i < j``.
        graph: the :class:`~morphogen.neighbors.LinkGraph` (incidence matrices).
        genome: the validated genome.
        step: current step index (0-based). time: step · dt.
        dt: time step. rng: the run's ``numpy.random.Generator``.
        params: this plugin's genome parameters (genome scope, or the first
            module enabling it), None when it has none.
        module_params: tuple, per module index, of this plugin's parameters
            (None where that module does not enable it).
        module: (N,) int16 module index per cell.
        sa: dict of (M,) float64 arrays of the self-assembly parameters per
            module index (``sa["r_e"][m]``).
        born: whether cells were born since the links were last built.
        capacity_left: how many cells may still be born this step.
        seed, columns, timings, energy(): read-only facts for observers
            (recorders): the run's seed, column declarations, seconds per
            stage so far, the current potential energy.
    """

    def __init__(self, model: Model, data: Data, name: str, params: Any,
                 module_params: tuple[Any, ...]) -> None:
        self._model = model
        self._data = data
        self.name = name
        self.params = params
        self.module_params = module_params
        #: per-run scratch space of the plugin (e.g. memoised results between steps)
        self.memo: dict[Any, Any] = {}
        self._enabled_modules: np.ndarray | None = None  # (M,) bool, for enabled_cells

    @property
    def positions(self) -> np.ndarray:
        data = self._data
        return data.trial_positions if data.trial_positions is not None else data.state.positions

    @property
    def links(self) -> np.ndarray:
        g = self._data.graph
        return g.links if g is not None else np.empty((0, 2), dtype=np.int64)

    @property
    def graph(self) -> LinkGraph | None:
        return self._data.graph

    @property
    def genome(self) -> Any:
        return self._model.genome

    @property
    def step(self) -> int:
        return self._data.step

    @property
    def time(self) -> float:
        return self._data.step * self._model.dt

    @property
    def dt(self) -> float:
        return self._model.dt

    @property
    def rng(self) -> np.random.Generator:
        return self._data.rng

    @property
    def n_cells(self) -> int:
        return self._data.state.n

    @property
    def dim(self) -> int:
        return self._data.state.dim

    @property
    def module(self) -> np.ndarray:
        return self._data.state.column("module")

    @property
    def sa(self) -> Mapping[str, np.ndarray]:
        return self._model.sa_table

    @property
    def born(self) -> bool:
        return self._data.born

    @property
    def capacity_left(self) -> int:
        return max(self._model.genome.development.limits.max_cells - self._data.state.n, 0)

    @property
    def type_names(self) -> tuple[str, ...]:
        """Names of cell types, indexed by the ``cell_type`` column."""
        return self._model.type_names

    @property
    def type_index(self) -> Mapping[str, int]:
        """Cell type name -> ``cell_type`` value (see ``genome_cell_types``)."""
        return self._model.type_index

    @property
    def module_type(self) -> np.ndarray:
        """(M,) the ``cell_type`` of a module's cells that have no identity yet."""
        return self._model.module_type

    def invalidate_links(self) -> None:
        """Ask for the links to be rebuilt at the next neighbour update.

        Call it after changing what the links depend on (e.g. cells' modules).
        """
        self._data.born = True

    @property
    def recording(self) -> bool:
        """Whether a plugin that reads every column (a recorder) is enabled in this run."""
        return self._model.observed

    def has_column(self, name: str) -> bool:
        """Whether the run has a per-cell column of that name."""
        return name in self._data.state.columns

    def column(self, name: str) -> np.ndarray:
        """(N, ...) view of a per-cell column."""
        return self._data.state.column(name)

    # --- for observers (recorders): read-only facts about the run ----------

    @property
    def seed(self) -> int:
        """The run's seed (for naming outputs; draw numbers from ``rng`` only)."""
        return self._data.seed

    @property
    def columns(self) -> dict[str, Column]:
        """Declarations of every per-cell column, core and plugin ones, by name."""
        return self._data.state.columns

    @property
    def timings(self) -> dict[str, float]:
        """Seconds spent so far per stage (cumulative copy of ``Simulation.timings``)."""
        return dict(self._data.timings)

    def energy(self) -> float:
        """Potential energy of the current configuration (k · length²); NaN if no
        plugin implements ``potential_energy``. Costs about one force evaluation."""
        from morphogen.mechanics import energy

        model = self._model
        return energy(model, self._data) if model.implemented("potential_energy") else float("nan")

    def enabled_cells(self) -> np.ndarray:
        """(N,) bool: cells whose module enables this plugin."""
        on = self._enabled_modules
        if on is None:
            on = self._enabled_modules = np.array([p is not None for p in self.module_params],
                                                  dtype=bool)
        if not len(on) or all_true(on):
            return np.ones(self.n_cells, dtype=bool)
        return on[self.module]
