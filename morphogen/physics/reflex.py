"""Local load feedback of the legs: each leg's own clock slows while its foot bears weight.

No central controller: every leg keeps its own clock τ (seconds) on which its
muscle groups' schedules are read (:meth:`MuscleSchedule.activation` at τ
instead of t). Without feedback τ = t for every leg (the open-loop gait).
With ``gain`` σ > 0 a leg's clock runs at

    dτ/dt = max(0, 1 − σ · n · cos(2π (τ/T − c)))

where n is the leg's normalised load (the floor's normal force on the leg,
divided by the body's weight shared equally among the legs), T the period
and c the centre of the leg's power stroke (the on-window of its rear muscle
group, the retractor), as a fraction of the period. A loaded leg lingers in
its power stroke and hurries through its swing, so that it is not lifted
while the body leans on it: the phase-resetting rule of load-sensitive
walking (Owaki et al., "Tegotae" control, 2013), read from local contact only.

:class:`LoadFeedback` is the controller ``load_feedback`` (see
:mod:`morphogen.physics.controller`): it reads each leg's load (the sensor
``leg_load``) at the start of every frame, the load the last frame's step
left, and with ``gain`` 0 or a body without legs it is the open-loop gait.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from morphogen.physics.body import MuscleSchedule
from morphogen.physics.controller import Actions, ControllerContext, Sensors
from morphogen.physics.legs import Legs


def advance_clocks(clock: np.ndarray, load: np.ndarray, legs: Legs, gain: float,
                   dt: float) -> np.ndarray:
    """The legs' clocks after ``dt`` s (explicit Euler, one frame).

    Args:
        clock: (L,) each leg's clock τ, s.
        load: (L,) normalised loads n (1: an equal share of the body's weight).
        legs: from :func:`morphogen.physics.legs.find_legs`.
        gain: σ, dimensionless (0: every clock runs at 1).
        dt: s.

    Returns:
        (L,) new clocks, s (never running backwards).
    """
    u = clock / legs.period - legs.stroke_centre
    rate = np.maximum(0.0, 1.0 - gain * load * np.cos(2.0 * np.pi * u))
    return clock + rate * dt


def leg_activations(schedules: Sequence[MuscleSchedule], ramp: float, legs: Legs,
                    clock: np.ndarray, t: float) -> np.ndarray:
    """(G,) each muscle group's activation, its schedule read on its leg's clock
    (``clock``, (L,) s), or at the time ``t`` (s) for a group in no leg."""
    clocks = np.where(legs.group_leg >= 0, clock[legs.group_leg], t).tolist()
    return np.array([s.activation(c, ramp) for s, c in zip(schedules, clocks, strict=True)])


class LoadFeedback:
    """Controller ``load_feedback``: each group's schedule read on its leg's own clock.

    A group in no leg (the root's own muscle) reads the time t. The clocks
    start at 0 and advance once a frame, from the second frame on, by
    :func:`advance_clocks` with the legs' loads (``leg_load``, divided by the
    body's weight shared equally among the legs) and gain σ =
    ``controller.legs.gain``.

    Args:
        context: the run's :class:`ControllerContext`.
    """

    def __init__(self, context: ControllerContext) -> None:
        legs = context.controller.legs
        self.schedules = context.body.schedules
        self.ramp = context.controller.gait.ramp
        self.dt = context.dt
        self.gain = float(getattr(legs, "gain", 0.0))
        self.legs = context.legs if self.gain else None
        if self.legs is None or self.legs.count == 0:
            self.gain = 0.0
            return
        self.clock = np.zeros(self.legs.count)
        self.share = context.weight / self.legs.count
        self.started = False

    def act(self, sensors: Sensors) -> Actions:
        t = sensors.time
        if self.gain:
            legs = self.legs
            assert legs is not None  # found whenever gain > 0
            if self.started:
                load = sensors.leg_load / self.share
                self.clock = advance_clocks(self.clock, load, legs, self.gain, self.dt)
            self.started = True
            activation = leg_activations(self.schedules, self.ramp, legs, self.clock, t)
        else:
            activation = np.array([s.activation(t, self.ramp) for s in self.schedules])
        return Actions(activation=activation)
