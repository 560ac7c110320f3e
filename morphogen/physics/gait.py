"""The open-loop gait: every muscle group contracts on its own schedule, read at time t.

No central controller and no sensor: each group's :class:`MuscleSchedule`
(period, phase, amplitude, duty, from the controller section's gait) is read
at the run's time; :mod:`morphogen.physics.reflex` reads the same schedules on
each leg's own clock instead.
"""

from __future__ import annotations

import numpy as np

from morphogen.physics.controller import Actions, ControllerContext, Sensors


class GaitClock:
    """Controller ``gait``: each group's activation is its schedule at the time t.

    Args:
        context: the run's :class:`ControllerContext` (its body's schedules,
            the gait's on/off ``ramp``).
    """

    def __init__(self, context: ControllerContext) -> None:
        self.schedules = context.body.schedules
        self.ramp = context.controller.gait.ramp

    def act(self, sensors: Sensors) -> Actions:
        t = sensors.time
        activation = np.array([s.activation(t, self.ramp) for s in self.schedules])
        return Actions(activation=activation)
