"""The open-loop gait: every muscle group contracts on its own schedule, read at time t.

No central controller and no sensor: each group's :class:`MuscleSchedule`
(period, phase, amplitude, duty, from the genome's gaits) is read at the
run's time. Its strength rises from 0 to 1 over ``settings.muscle_start``
seconds after the gravity ramp (0: full from the start), so the body settles
on its feet before it steps; :mod:`morphogen.physics.reflex` reads the same
schedules on each leg's own clock instead.
"""

from __future__ import annotations

import numpy as np

from morphogen.physics.controller import Actions, ControllerContext, Sensors
from morphogen.physics.settings import PhysicsSettings


def soft_start(t: float, settings: PhysicsSettings) -> float:
    """The gait's strength at ``t`` s, 0 to 1: a raised cosine over
    ``settings.muscle_start`` s after ``settings.gravity_ramp`` (1 without it)."""
    if settings.muscle_start <= 0:
        return 1.0
    u = min(max((t - settings.gravity_ramp) / settings.muscle_start, 0.0), 1.0)
    return float(0.5 - 0.5 * np.cos(np.pi * u))


class GaitClock:
    """Controller ``gait``: each group's activation is its schedule at the time t.

    Args:
        context: the run's :class:`ControllerContext` (its body's schedules,
            the settings' ``muscle_ramp`` and soft start).
    """

    def __init__(self, context: ControllerContext) -> None:
        self.schedules = context.body.schedules
        self.settings = context.settings
        self.ramp = context.settings.muscle_ramp

    def act(self, sensors: Sensors) -> Actions:
        t = sensors.time
        activation = np.array([s.activation(t, self.ramp) for s in self.schedules])
        return Actions(activation=activation, strength=soft_start(t, self.settings))
