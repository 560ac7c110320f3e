"""A development run as one object: a :class:`Simulation` holds a run's
:class:`~morphogen.model.Model` (``sim.model``) and :class:`~morphogen.data.Data`
(``sim.data``) and advances them with :mod:`morphogen.engine`.

The Model is the compiled genome and its plugins; the Data is the cells, the
links, the generator, the step and the integrator's memory. ``sim.state``,
``sim.graph``, ``sim.step`` and the like read the Data (a tool that sets one
writes ``sim.data``); ``sim.genome``, ``sim.type_names`` and the like read the
Model. :func:`develop` grows an embryo in one call.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from morphogen import engine, mechanics
from morphogen.calls import call_each
from morphogen.data import Data, new_data
from morphogen.embryo import Embryo
from morphogen.integrate import Integrator, System
from morphogen.mechanics import all_finite
from morphogen.model import Model, compile_model
from morphogen.neighbors import LinkGraph
from morphogen.relax import Fire
from morphogen.state import CellState

__all__ = ["Simulation", "all_finite", "develop"]


class Simulation:
    """One development run of a genome: its Model and its Data.

    Args:
        genome: a loaded genome, a path, or a mapping.
        seed: seed of the run's single ``numpy.random.Generator``.
        plugins: extra plugin objects, enabled for this run.
        recorder: a recording plugin (same hooks as any plugin), or None.
        allow_outside_paths: let the genome name output paths outside the run's folder.
    """

    def __init__(self, genome: Any, *, seed: int | None = 0, plugins: Sequence[Any] = (),
                 recorder: Any = None, allow_outside_paths: bool = False) -> None:
        self.model: Model = compile_model(genome, plugins=plugins, recorder=recorder,
                                          allow_outside_paths=allow_outside_paths)
        self.data: Data = new_data(self.model, seed)

    # --- the Model ---------------------------------------------------------------

    @property
    def genome(self) -> Any:
        return self.model.genome

    @property
    def registry(self) -> Any:
        return self.model.registry

    @property
    def dt(self) -> float:
        return self.model.dt

    @property
    def module_names(self) -> tuple[str, ...]:
        return self.model.module_names

    @property
    def type_names(self) -> tuple[str, ...]:
        return self.model.type_names

    @property
    def type_index(self) -> Mapping[str, int]:
        return self.model.type_index

    @property
    def module_type(self) -> np.ndarray:
        return self.model.module_type

    @property
    def sa_table(self) -> Mapping[str, np.ndarray]:
        return self.model.sa_table

    @property
    def observed(self) -> bool:
        return self.model.observed

    @property
    def enabled_plugins(self) -> list[str]:
        return self.model.enabled_plugins

    def implemented(self, hook_name: str) -> bool:
        """Whether any enabled plugin implements ``hook_name``."""
        return self.model.implemented(hook_name)

    # --- the Data ----------------------------------------------------------------

    @property
    def seed(self) -> int:
        return self.data.seed

    @property
    def rng(self) -> np.random.Generator:
        return self.data.rng

    @property
    def state(self) -> CellState:
        return self.data.state

    @property
    def graph(self) -> LinkGraph | None:
        return self.data.graph

    @property
    def step(self) -> int:
        return self.data.step

    @property
    def born(self) -> bool:
        return self.data.born

    @property
    def stop_reason(self) -> str:
        return self.data.stop_reason

    @property
    def last_speed(self) -> float:
        return self.data.last_speed

    @property
    def timings(self) -> dict[str, float]:
        return self.data.timings

    @property
    def integrator(self) -> Integrator:
        return self.data.integrator

    @property
    def fire(self) -> Fire | None:
        return self.data.fire

    @property
    def trial_positions(self) -> np.ndarray | None:
        return self.data.trial_positions

    @property
    def contexts(self) -> dict[str, Any]:
        """Per enabled plugin, the ``ctx`` its hooks get."""
        return self.data.contexts

    # --- what the engine does ----------------------------------------------------

    def update_links(self) -> None:
        """Rebuild (or keep) the neighbour links now (:func:`morphogen.engine.update_links`)."""
        engine.update_links(self.model, self.data)

    @contextlib.contextmanager
    def evaluated_at(self, x: np.ndarray) -> Iterator[None]:
        """Hooks called inside see ``x`` (N, dim) as ``ctx.positions``, not the state's."""
        with mechanics.evaluated_at(self.data, x):
            yield

    def total_force(self, x: np.ndarray) -> np.ndarray:
        """(N, dim) sum of every plugin's ``cell_forces`` at positions ``x``."""
        return mechanics.total_force(self.model, self.data, x)

    def total_jacobian(self, x: np.ndarray) -> Any:
        """(N·dim, N·dim) sparse sum of every plugin's ``force_jacobian`` at ``x``, or None."""
        return mechanics.total_jacobian(self.model, self.data, x)

    def energy(self) -> float:
        """Potential energy of the current configuration (sum of plugins')."""
        return mechanics.energy(self.model, self.data)

    def system(self) -> System:
        """The dynamics of the current step, as the integrators see it."""
        return mechanics.system(self.model, self.data)

    def stability(self) -> dict[str, Any]:
        """Largest stable dt estimates at the current positions (see ``stability_estimate``)."""
        return mechanics.stability(self.model, self.data)

    def forget_caches(self) -> None:
        """Drop what is kept only to save work (see :meth:`Data.forget_caches`)."""
        self.data.forget_caches()

    def start(self) -> None:
        """Build the first links and call ``on_start`` (:func:`morphogen.engine.start`)."""
        engine.start(self.model, self.data)

    def step_once(self) -> str:
        """Run one step (:func:`morphogen.engine.step`); returns a stop reason or ''."""
        return engine.step(self.model, self.data)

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
        model, data = self.model, self.data
        data.max_steps = (int(steps) if steps is not None
                          else model.genome.development.limits.max_steps)
        if checkpoint_every and checkpoint_path is None:
            raise ValueError("checkpoint_every needs a checkpoint_path")
        saving_to = checkpoint_path if checkpoint_every else None
        if data.step == 0 and data.graph is None:
            engine.start(model, data)
        reason = data.stop_reason  # set when resumed from a checkpoint of a finished run
        while not reason:
            reason = engine.step(model, data)
            if saving_to is not None and not reason and data.step % checkpoint_every == 0:
                from morphogen import checkpoint

                checkpoint.save(self, saving_to)
            if progress is not None:
                progress(self)
        data.stop_reason = reason
        grown = engine.embryo(model, data)
        if finish and data.hooks["on_finish"]:
            call_each(model, data, "on_finish", embryo=grown)
        return grown

    def remove_cells(self, mask: np.ndarray, reason: str = "ablation") -> int:
        """Cut the cells where ``mask`` (N,) is True out of the embryo
        (:func:`morphogen.engine.remove_cells`); returns how many.

        Raises:
            GenomeError: the cut would leave no cell.
        """
        return engine.remove_cells(self.model, self.data, mask, reason)

    def embryo(self) -> Embryo:
        """The current state as an :class:`Embryo` (copies)."""
        return engine.embryo(self.model, self.data)

    def numerics_summary(self) -> dict[str, Any]:
        """Method and counters of the integrator (``stability()`` gives the dt bounds)."""
        return engine.numerics_summary(self.model, self.data)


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
