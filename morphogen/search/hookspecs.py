"""Extension points of sweeps and searches: tasks and fitness functions.

These hooks live in their own plugin manager (not the development one of
:mod:`morphogen.hookspecs`): a task is not a behaviour of a genome, it is
what an evaluation asks of a grown creature. Plugins mark implementations
with the same ``morphogen.hookimpl``; built-ins are in ``plugins/tasks.py``,
installed ones are found under the entry-point group ``morphogen.search``::

    [project.entry-points."morphogen.search"]
    my_tasks = "my_package.tasks"

Both hooks take no argument and return a list; names must be unique over
every plugin.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

from morphogen.hookspecs import PROJECT

if TYPE_CHECKING:
    from morphogen.search.tasks import Fitness, Task

hookspec = pluggy.HookspecMarker(PROJECT)

#: Entry-point group of installed search plugins.
ENTRY_POINT_GROUP = "morphogen.search"


@hookspec
def search_tasks() -> list[Task]:  # type: ignore[empty-body]
    """Tasks this plugin offers.

    When: once, when a :class:`morphogen.search.tasks.SearchRegistry` is
    built (in the client resolving ``--task``, and in each worker).

    Returns: a list of :class:`morphogen.search.tasks.Task`: a name, a scene
    (preset name, scene file or mapping) and the name of its default fitness
    function.
    """


@hookspec
def search_fitness() -> list[Fitness]:  # type: ignore[empty-body]
    """Fitness functions this plugin offers.

    When: once, when a :class:`morphogen.search.tasks.SearchRegistry` is
    built; each function is then called on the Dask worker that ran the
    evaluation, after the physical phase.

    Returns: a list of :class:`morphogen.search.tasks.Fitness`: a name and
    ``function(metrics, result) -> float`` mapping a behaviour run (its
    metrics dict, distances in m, and the whole
    :class:`morphogen.physics.BehaviourResult`) to one float, larger is better.
    """


#: Every search hook, in the order of this file.
ALL_HOOKS = ("search_tasks", "search_fitness")
