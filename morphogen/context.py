"""What a plugin's hook sees: ``ctx``, one per plugin per run."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from morphogen.behaviour import Column
    from morphogen.neighbors import LinkGraph
    from morphogen.scheduler import Simulation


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

    def __init__(self, sim: Simulation, name: str, params: Any,
                 module_params: tuple[Any, ...]) -> None:
        self._sim = sim
        self.name = name
        self.params = params
        self.module_params = module_params
        #: per-run scratch space of the plugin (e.g. memoised results between steps)
        self.memo: dict[Any, Any] = {}
        self._enabled_modules: np.ndarray | None = None  # (M,) bool, for enabled_cells

    @property
    def positions(self) -> np.ndarray:
        sim = self._sim
        return sim.trial_positions if sim.trial_positions is not None else sim.state.positions

    @property
    def links(self) -> np.ndarray:
        g = self._sim.graph
        return g.links if g is not None else np.empty((0, 2), dtype=np.int64)

    @property
    def graph(self) -> LinkGraph | None:
        return self._sim.graph

    @property
    def genome(self) -> Any:
        return self._sim.genome

    @property
    def step(self) -> int:
        return self._sim.step

    @property
    def time(self) -> float:
        return self._sim.step * self._sim.dt

    @property
    def dt(self) -> float:
        return self._sim.dt

    @property
    def rng(self) -> np.random.Generator:
        return self._sim.rng

    @property
    def n_cells(self) -> int:
        return self._sim.state.n

    @property
    def dim(self) -> int:
        return self._sim.state.dim

    @property
    def module(self) -> np.ndarray:
        return self._sim.state.column("module")

    @property
    def sa(self) -> dict[str, np.ndarray]:
        return self._sim.sa_table

    @property
    def born(self) -> bool:
        return self._sim.born

    @property
    def capacity_left(self) -> int:
        return max(self._sim.genome.development.limits.max_cells - self._sim.state.n, 0)

    @property
    def type_names(self) -> list[str]:
        """Names of cell types, indexed by the ``cell_type`` column."""
        return self._sim.type_names

    @property
    def type_index(self) -> dict[str, int]:
        """Cell type name -> ``cell_type`` value (see ``genome_cell_types``)."""
        return self._sim.type_index

    @property
    def module_type(self) -> np.ndarray:
        """(M,) the ``cell_type`` of a module's cells that have no identity yet."""
        return self._sim.module_type

    def invalidate_links(self) -> None:
        """Ask for the links to be rebuilt at the next neighbour update.

        Call it after changing what the links depend on (e.g. cells' modules).
        """
        self._sim.born = True

    @property
    def recording(self) -> bool:
        """Whether a plugin that reads every column (a recorder) is enabled in this run."""
        return self._sim.observed

    def has_column(self, name: str) -> bool:
        """Whether the run has a per-cell column of that name."""
        return name in self._sim.state.columns

    def column(self, name: str) -> np.ndarray:
        """(N, ...) view of a per-cell column."""
        return self._sim.state.column(name)

    # --- for observers (recorders): read-only facts about the run ----------

    @property
    def seed(self) -> int:
        """The run's seed (for naming outputs; draw numbers from ``rng`` only)."""
        return self._sim.seed

    @property
    def columns(self) -> dict[str, Column]:
        """Declarations of every per-cell column, core and plugin ones, by name."""
        return self._sim.state.columns

    @property
    def timings(self) -> dict[str, float]:
        """Seconds spent so far per stage (cumulative copy of ``Simulation.timings``)."""
        return dict(self._sim.timings)

    def energy(self) -> float:
        """Potential energy of the current configuration (k · length²); NaN if no
        plugin implements ``potential_energy``. Costs about one force evaluation."""
        sim = self._sim
        return sim.energy() if sim.implemented("potential_energy") else float("nan")

    def enabled_cells(self) -> np.ndarray:
        """(N,) bool: cells whose module enables this plugin."""
        on = self._enabled_modules
        if on is None:
            on = self._enabled_modules = np.array([p is not None for p in self.module_params],
                                                  dtype=bool)
        if not len(on) or on.all():
            return np.ones(self.n_cells, dtype=bool)
        return on[self.module]
