"""Extension points of the physical phase: the body an embryo compiles to, and its controllers.

These hooks live in their own plugin manager (:mod:`morphogen.physics.registry`),
not in the development one of :mod:`morphogen.hookspecs`: development never
calls them. A physics plugin holds only these hooks (as a search plugin holds
only search hooks) and marks them with the same ``morphogen.hookimpl``. The
built-in ones are ``plugins/body.py`` (the structure plugin's tissues) and
``plugins/controllers.py`` (the gait, the load feedback and the ratchet
hooves); installed ones are found under the entry-point group
``morphogen.physics``::

    [project.entry-points."morphogen.physics"]
    my_controllers = "my_package.controllers"
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pluggy

from morphogen.hookspecs import PROJECT

if TYPE_CHECKING:
    from morphogen.embryo import Embryo
    from morphogen.physics.compile import Tissues
    from morphogen.physics.controller import ControllerKind

hookspec = pluggy.HookspecMarker(PROJECT)

#: Entry-point group of installed physics plugins.
ENTRY_POINT_GROUP = "morphogen.physics"


@hookspec(firstresult=True)
def body_tissues(embryo: Embryo, genome: Any) -> Tissues | None:
    """The tissue of every cell of a born embryo, its muscle groups and their schedules.

    When: by :func:`morphogen.physics.compile_body` (and
    :func:`morphogen.physics.compile_tissues`), every time an embryo is compiled
    to a body: before a behaviour run, when a run's files are written, for a
    digest. It is the one step from development to the body, so nothing needs
    to store tissues on the embryo.
    Gets: ``embryo`` the born :class:`morphogen.embryo.Embryo` (never changed:
    read it, do not write it); ``genome`` the validated genome whose fields
    decide (usually ``embryo.genome``; a search may pass one that differs in
    what only the body reads, e.g. the gaits).
    Returns: a :class:`morphogen.physics.compile.Tissues`, or None when the
    genome gives this plugin nothing to do. The first non-None result wins;
    plugins passed in are asked first, then installed ones, then the built-ins.
    """


@hookspec
def controller_kinds() -> list[ControllerKind]:  # type: ignore[empty-body]
    """Controllers this plugin offers.

    When: once, when a :class:`morphogen.physics.registry.PhysicsRegistry` is
    built. ``behave(..., controllers=[names])`` runs the named ones; without
    names the genome's physics section chooses among the built-ins
    (:func:`morphogen.physics.controller.chosen_controllers`).
    Returns: a list of :class:`morphogen.physics.controller.ControllerKind`: a
    name (unique over every plugin) and ``build(context) -> Controller``,
    called once per behaviour run (a run refined at more substeps builds it
    again), whose ``act(sensors) -> Actions`` is called at every frame.
    """


#: Every physics hook, in the order of this file.
ALL_HOOKS = ("body_tissues", "controller_kinds")
