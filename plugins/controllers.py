"""The built-in controllers of the physical phase (see morphogen.physics.controller).

An ordinary physics plugin (the ``controller_kinds`` hook of
:mod:`morphogen.physics.hookspecs`):

- ``gait``: the open-loop gait, each muscle group on its schedule at the
  time t (:mod:`morphogen.physics.gait`);
- ``load_feedback``: each leg's schedules on its own clock, slowed while the
  leg bears weight (``controller.legs``, :mod:`morphogen.physics.reflex`);
- ``compass``: the open-loop gait, each leg weakened while the body has turned
  toward its side (``controller.legs``, :mod:`morphogen.physics.compass`);
- ``ratchet``: hooves that grip sliding backwards and glide ahead
  (``controller.hooves``, :mod:`morphogen.physics.hooves`).

A genome's controller section chooses among them
(:func:`morphogen.physics.controller.chosen_controllers`).
"""

from __future__ import annotations

from morphogen.hookspecs import hookimpl
from morphogen.physics.compass import Compass
from morphogen.physics.controller import ControllerKind
from morphogen.physics.gait import GaitClock
from morphogen.physics.hooves import Ratchet
from morphogen.physics.reflex import LoadFeedback


@hookimpl
def controller_kinds() -> list[ControllerKind]:
    return [ControllerKind("gait", GaitClock, "every muscle group on its schedule at the "
                           "time t (the open-loop gait)"),
            ControllerKind("load_feedback", LoadFeedback, "each leg's schedules on its own "
                           "clock, slowed while the leg bears weight"),
            ControllerKind("compass", Compass, "the open-loop gait, each leg weakened "
                           "while the body has turned toward its side"),
            ControllerKind("ratchet", Ratchet, "hooves grip sliding backwards and glide "
                           "ahead")]
