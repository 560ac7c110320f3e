"""What a plugin's hook sees: ``ctx``, one per plugin per run."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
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
    """

    def __init__(self, sim: Simulation, name: str, params: Any,
                 module_params: tuple[Any, ...]) -> None:
        self._sim = sim
        self.name = name
        self.params = params
        self.module_params = module_params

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
        return max(self._sim.genome.run.max_cells - self._sim.state.n, 0)

    @property
    def type_names(self) -> list[str]:
        """Names of cell types, indexed by the ``cell_type`` column (settable list)."""
        return self._sim.type_names

    def column(self, name: str) -> np.ndarray:
        """(N, ...) view of a per-cell column."""
        return self._sim.state.column(name)

    def enabled_cells(self) -> np.ndarray:
        """(N,) bool: cells whose module enables this plugin."""
        on = np.array([p is not None for p in self.module_params], dtype=bool)
        if not len(on):
            return np.ones(self.n_cells, dtype=bool)
        return on[self.module]
