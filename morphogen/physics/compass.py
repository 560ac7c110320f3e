"""Legs that hold the heading they were born with, each from its own sense of turning.

An open-loop trot leaves each body to turn as its legs' small differences
send it: most bodies walk in wide circles. With the compass every leg reads
its own yaw, the turn of its bone about the vertical since birth (the
sensor ``leg_yaw``: a gyroscope of the leg integrated, as a vestibular organ
would), and knows the side of the body it grew on (``Legs.side``, fixed at
birth). While the body has turned toward a leg's side, that leg weakens:
its groups' activations on the shared clock are scaled by

    f = clip(1 − gain · side · yaw, 0, 1)

and the other side keeps its full stroke. No leg reads another's state and
no centre steers: each leg turns itself down by what it senses. On the
quadruped's ratchet hooves (which let a hoof slide only ahead) a leg's
stroke turns the body toward the leg's own side, so weakening it turns the
body back (docs/studies.md, "Legs that hold their heading").

:class:`Compass` is the controller ``compass`` (see
:mod:`morphogen.physics.controller`), chosen by ``controller.legs: {kind:
compass, gain: ...}``.
"""

from __future__ import annotations

import math

import numpy as np

from morphogen.physics.controller import Actions, ControllerContext, Sensors
from morphogen.physics.gait import GaitClock


def heading_factors(yaw: np.ndarray, side: np.ndarray, gain: float) -> np.ndarray:
    """(L,) each leg's factor on its activations: 1 − gain · side · yaw, within [0, 1].

    Args:
        yaw: (L,) each leg's turn about the vertical since birth, rad (> 0:
            counter-clockwise seen from above, toward the body's +y side); NaN
            for a leg without a rigid bone, which then keeps its stroke.
        side: (L,) +1, −1 or 0 (:attr:`Legs.side`).
        gain: per radian (0: every factor is 1).
    """
    # a few legs: float by float (the same operations in the same order as numpy's)
    return np.array([min(1.0, max(0.0, 1.0 - gain * s * (y if math.isfinite(y) else 0.0)))
                     for y, s in zip(yaw.tolist(), side.tolist(), strict=True)])


class Compass:
    """Controller ``compass``: the open-loop gait, each leg weakened while the body has
    turned toward its side (the module docstring).

    Args:
        context: the run's :class:`ControllerContext` (its body's schedules and
            legs, the gait's ``ramp``, ``controller.legs.gain``); the clock's
            activations are :class:`~morphogen.physics.gait.GaitClock`'s.
    """

    def __init__(self, context: ControllerContext) -> None:
        self.clock = GaitClock(context)
        self.gain = float(getattr(context.controller.legs, "gain", 0.0))
        self.legs = context.legs if self.gain and context.groups else None
        if self.legs is not None and self.legs.count == 0:
            self.legs = None
        if self.legs is not None:
            # each group's place in the legs' factors followed by a 1 for the root's groups
            count = self.legs.count
            self._place = np.where(self.legs.group_leg >= 0, self.legs.group_leg, count)
            self._factors = np.ones(count + 1)

    def act(self, sensors: Sensors) -> Actions:
        activation = self.clock.act(sensors).activation
        if self.legs is None:
            return Actions(activation=activation)
        assert activation is not None  # the clock always gives one
        self._factors[:-1] = heading_factors(sensors.reading("leg_yaw"), self.legs.side,
                                             self.gain)
        return Actions(activation=activation * self._factors[self._place])
