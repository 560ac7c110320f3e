"""Tasks and fitness functions by name, from plugins (see :mod:`morphogen.search.hookspecs`).

A task is a scene plus a default fitness. ``--task`` accepts a task's name
(``walk``, ``stairs``, ``kick`` built in), a scene preset as ``run --physics``
does (``floor`` -> ``walk``, ``stairs`` -> ``stairs``, ``ball`` -> ``kick``)
or a scene YAML file (its fitness: ``straightness``, the paper's, unless
``--fitness`` says otherwise).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pluggy

from morphogen.errors import PluginError, UsageError
from morphogen.hookspecs import PROJECT
from morphogen.registry import load_entry_points


@dataclass(frozen=True)
class Fitness:
    """A fitness function: larger is better.

    Attributes:
        name: how ``--fitness`` names it.
        function: ``function(metrics, result) -> float``; ``metrics`` is the
            :class:`~morphogen.physics.BehaviourResult`'s ``metrics`` dict
            (distances in m), ``result`` the whole result (COM track, ...).
        description: one line, with the unit.
    """

    name: str
    function: Callable[[Mapping[str, Any], Any], float]
    description: str = ""


@dataclass(frozen=True)
class Task:
    """A task: where the creature behaves and what counts as success.

    Attributes:
        name: how ``--task`` names it.
        scene: a scene preset name, a scene file path or a scene mapping
            (see :func:`morphogen.physics.load_scene`).
        fitness: name of the default fitness function.
        description: one line.
    """

    name: str
    scene: str | Mapping[str, Any]
    fitness: str
    description: str = ""


#: Scene presets of ``run --physics`` -> the built-in task using that scene.
SCENE_TASKS = {"floor": "walk", "stairs": "stairs", "ball": "kick"}


class SearchRegistry:
    """Every task and fitness function: built-ins and installed plugins."""

    def __init__(self, extra: tuple[Any, ...] = ()) -> None:
        from morphogen.plugins import tasks as builtin
        from morphogen.search import hookspecs

        self.pm = pluggy.PluginManager(PROJECT)
        self.pm.add_hookspecs(hookspecs)
        sources: list[tuple[Any, str]] = [(builtin, "builtin")]
        sources += load_entry_points(hookspecs.ENTRY_POINT_GROUP)
        sources += [(p, "passed in") for p in extra]
        for plugin, origin in sources:
            try:
                self.pm.register(plugin, name=f"{origin}:{id(plugin)}")
            except ValueError:
                continue  # the same object twice
        try:
            self.pm.check_pending()
        except pluggy.PluginValidationError as exc:
            raise PluginError(f"search plugin: {exc}") from exc
        self.tasks: dict[str, Task] = {}
        self.fitness: dict[str, Fitness] = {}
        for found in self.pm.hook.search_tasks():
            for task in found or []:
                self._add(self.tasks, task, Task, "task")
        for found in self.pm.hook.search_fitness():
            for fit in found or []:
                self._add(self.fitness, fit, Fitness, "fitness function")
        for task in self.tasks.values():
            if task.fitness not in self.fitness:
                raise PluginError(f"task {task.name!r}: its fitness {task.fitness!r} is not a "
                                  f"fitness function (known: {', '.join(self.fitness)})")

    @staticmethod
    def _add(table: dict[str, Any], item: Any, kind: type[Any], what: str) -> None:
        if not isinstance(item, kind):
            raise PluginError(f"a search plugin returned {type(item).__name__} as a {what}, "
                              f"expected morphogen.search.{kind.__name__}")
        if item.name in table:
            raise PluginError(f"two search plugins declare the {what} {item.name!r}")
        table[item.name] = item

    def get_fitness(self, name: str) -> Fitness:
        """The fitness function ``name``.

        Raises:
            UsageError: naming ``--fitness`` and the known ones.
        """
        try:
            return self.fitness[name]
        except KeyError:
            raise UsageError(f"--fitness {name!r}: not a fitness function (known: "
                              f"{', '.join(sorted(self.fitness))})") from None

    def resolve(self, text: str, fitness: str | None = None) -> tuple[str, dict[str, Any], str]:
        """``--task`` text -> (task label, scene as plain data, fitness name).

        Raises:
            UsageError: an unknown task or fitness (naming ``--task`` or
            ``--fitness``).
            GenomeError: a bad scene file.
        """
        from morphogen.physics.scene import load_scene

        name = SCENE_TASKS.get(text, text)
        if name in self.tasks:
            task = self.tasks[name]
            scene = load_scene(task.scene)
            label, default = task.name, task.fitness
        elif Path(text).suffix in (".yaml", ".yml") or Path(text).exists():
            scene = load_scene(text)
            label, default = f"scene {text}", "straightness"
        else:
            raise UsageError(f"--task {text!r}: not a task ({', '.join(sorted(self.tasks))}), "
                              f"a scene preset ({', '.join(SCENE_TASKS)}) or a scene file")
        chosen = fitness or default
        self.get_fitness(chosen)
        return label, scene.model_dump(mode="json"), chosen


@functools.lru_cache(maxsize=1)
def registry() -> SearchRegistry:
    """The search registry of this process (built once; workers build their own)."""
    return SearchRegistry()
