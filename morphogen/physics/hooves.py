"""Ratchet hooves: a hoof grips while it slides backwards and glides while it moves ahead.

Like a ski's skin or an earthworm's setae: each hoof's friction for the next
frame is ``glide`` × ``hoof_friction`` while the hoof moves ahead at
``glide_above`` m/s or faster (its velocity along the forward direction its own
leg carries now, on the floor's plane: the sensor ``hoof_forward_speed``) and
``grip`` × it otherwise: sliding backwards and, with ``glide_above`` > 0, at
rest or creeping ahead, so that a standing hoof holds. Local: each hoof reads
only its own motion and its own leg's pose.
The controller ``ratchet`` (see :mod:`morphogen.physics.controller`); the
genome asks for it with ``controller.hooves: {kind: ratchet}``, which needs
hooves rigid with their legs (``physics.horseshoe`` > 1).
"""

from __future__ import annotations

import numpy as np

from morphogen.physics.controller import Actions, ControllerContext, Sensors


class Ratchet:
    """Controller ``ratchet``: each hoof's friction from its forward speed.

    Args:
        context: the run's :class:`ControllerContext` (the physics settings'
            ``hoof_friction``, the controller's ratchet ``grip``, ``glide`` and
            ``glide_above``).
    """

    def __init__(self, context: ControllerContext) -> None:
        friction = context.settings.hoof_friction
        ratchet = context.controller.ratchet
        self.grip = friction * (ratchet.grip if ratchet is not None else 1.0)
        self.glide = friction * (ratchet.glide if ratchet is not None else 1.0)
        self.glide_above = ratchet.glide_above if ratchet is not None else 0.0

    def act(self, sensors: Sensors) -> Actions:
        gliding = sensors.hoof_forward_speed >= self.glide_above
        return Actions(hoof_friction=np.where(gliding, self.glide, self.grip))
