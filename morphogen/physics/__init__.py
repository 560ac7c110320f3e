"""The physical phase: a born body in a PyBullet world (floor, stairs, ball, boxes).

``import morphogen.physics`` does not import pybullet: the backend
(``morphogen.physics.bullet``) is imported only when :func:`behave` runs, and
``import morphogen`` does not import this package at all. Public names, each
imported on first use (so that the genome schema can use
:class:`PhysicsSettings` without a cycle)::

    behave, BehaviourResult, PhysicalBody, MuscleSchedule, Scene, load_scene,
    PhysicsSettings, compile_body, compile_tissues, Tissues, Sensors, Actions,
    Controller, ControllerKind, ControllerContext

:func:`compile_body` is the one step from a born embryo to its
:class:`PhysicalBody` (see :mod:`morphogen.physics.compile`); every frame a
:class:`Controller` turns :class:`Sensors` into :class:`Actions` (see
:mod:`morphogen.physics.controller`).
"""

from __future__ import annotations

from morphogen.lazy import lazy_exports

_HOMES = {
    "behave": "morphogen.physics.embryo_run",
    "BehaviourResult": "morphogen.physics.simulate",
    "MuscleSchedule": "morphogen.physics.body",
    "PhysicalBody": "morphogen.physics.body",
    "Scene": "morphogen.physics.scene",
    "load_scene": "morphogen.physics.scene",
    "PhysicsSettings": "morphogen.physics.settings",
    "compile_body": "morphogen.physics.compile",
    "compile_tissues": "morphogen.physics.compile",
    "Tissues": "morphogen.physics.compile",
    "Sensors": "morphogen.physics.controller",
    "Actions": "morphogen.physics.controller",
    "Controller": "morphogen.physics.controller",
    "ControllerKind": "morphogen.physics.controller",
    "ControllerContext": "morphogen.physics.controller",
}

__all__ = sorted(_HOMES)


__getattr__ = lazy_exports(__name__, _HOMES)
