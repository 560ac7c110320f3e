"""Juvenile adaptation: before it walks, each leg tunes its own phase from its own push.

For a bounded number of trial periods at the start of the walk, every leg
tries phase offsets of its muscle groups' schedules and keeps the one under
which it pushed best, judged by a signal of its own: the push

    P_l = −∫ n_l(t) · dθ_l/dt dt,

its normalised load n_l (the ground's normal force on the leg over an equal
share of the body's weight) times the rate its bone turns backwards (the
sensor ``joint_angle``: > 0 is the foot swung forward). A leg that swings back
while it bears weight pushes the body ahead; one that swings forward while
loaded brakes it. No leg reads another's sensors.

The search is a fixed schedule, the same for every leg: ``rounds`` rounds,
each trying the offsets 0, −δ and +δ (fractions of the period) around the
leg's current one, each for ``trial_periods`` periods, scoring the last of
them (the first lets the gait settle); after a round each leg moves to its
best offset. Then the gait runs on with the offsets found. Deterministic:
the same body and seed adapt the same way. The trial periods are part of the
walk (its seconds and its distance). A leg without a rigid bone (θ not
measured) keeps offset 0.

:class:`JuvenileAdaptation` is the controller ``adaptive``
(``controller.legs: {kind: adaptive}``).
"""

from __future__ import annotations

import numpy as np

from morphogen.physics.controller import Actions, ControllerContext, Sensors
from morphogen.physics.reflex import leg_activations

#: The offsets of one round around a leg's current offset, in units of δ, in the order
#: tried (a tie keeps the current offset).
STEPS = (0.0, -1.0, 1.0)


class JuvenileAdaptation:
    """Controller ``adaptive``: each leg's schedules read at t + its offset · its period.

    Args:
        context: the run's :class:`ControllerContext` (``controller.legs`` holds
            ``step`` δ, ``trial_periods`` and ``rounds``).
    """

    def __init__(self, context: ControllerContext) -> None:
        params = context.controller.legs
        self.schedules = context.body.schedules
        self.ramp = context.controller.gait.ramp
        self.dt = context.dt
        self.legs = context.legs
        count = self.legs.count
        self.offset = np.zeros(count)  # fractions of each leg's period
        self.step = float(getattr(params, "step", 0.0))
        period = float(np.max(self.legs.period)) if count else 0.0
        per_trial = max(1, round(period / self.dt)) if count else 0
        self.trial_frames = per_trial * int(getattr(params, "trial_periods", 0))
        self.scored_from = self.trial_frames - per_trial  # the trial's last period
        self.trials = len(STEPS) * int(getattr(params, "rounds", 0)) if count else 0
        self.share = context.weight / count if count else 1.0
        self.push = np.zeros((len(STEPS), count))
        self.frame = 0
        self.angle: np.ndarray | None = None

    @property
    def adapting(self) -> bool:
        """Whether the trial periods are still running."""
        return self.frame < self.trials * self.trial_frames

    def _trying(self) -> np.ndarray:
        """(L,) the offsets the legs try in the current frame."""
        if not self.adapting:
            return self.offset
        trial = self.frame // self.trial_frames
        return self.offset + STEPS[trial % len(STEPS)] * self.step

    def _score(self, sensors: Sensors) -> None:
        """Add this frame's push to the current trial's, per leg; end a round."""
        angle = sensors.joint_angle
        trial, within = divmod(self.frame, self.trial_frames)
        if self.angle is not None and within >= self.scored_from:
            turned = np.nan_to_num(angle - self.angle, nan=0.0)
            self.push[trial % len(STEPS)] -= sensors.leg_load / self.share * turned
        self.angle = angle
        if within == self.trial_frames - 1 and trial % len(STEPS) == len(STEPS) - 1:
            best = np.argmax(self.push, axis=0)  # ties: the first, the current offset
            measured = ~np.isnan(angle)
            self.offset = np.where(measured, self.offset + np.take(STEPS, best) * self.step,
                                   self.offset)
            self.push[:] = 0.0

    def act(self, sensors: Sensors) -> Actions:
        t = sensors.time
        if self.legs.count == 0:
            return Actions(activation=np.array([s.activation(t, self.ramp)
                                                for s in self.schedules]))
        trying = self._trying()
        if self.adapting:
            self._score(sensors)
        self.frame += 1
        clock = t + trying * self.legs.period
        return Actions(activation=leg_activations(self.schedules, self.ramp, self.legs,
                                                  clock, t))
