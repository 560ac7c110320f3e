"""What the controllers' activations do to a body: the rest lengths of its muscle springs.

A muscle group's links shorten with its activation a in [0, 1]: each one's
rest length is L0 (1 − s · A · a), with L0 its length at birth, A the group's
largest shortening (its schedule's ``amplitude``) and s the controllers'
strength (:class:`~morphogen.physics.controller.Actions`). The backend then
steps the springs at these rest lengths.
"""

from __future__ import annotations

import numpy as np

from morphogen.physics.body import PhysicalBody
from morphogen.physics.controller import Actions
from morphogen.physics.plan import Plan


class Muscles:
    """The muscle springs of one run's plan.

    Args:
        body: the body (its muscle groups' amplitudes).
        plan: its plan (the springs, their muscle group, the rest lengths at birth).
    """

    def __init__(self, body: PhysicalBody, plan: Plan) -> None:
        self.muscle = plan.spring_group >= 0
        self.group = plan.spring_group[self.muscle]
        self.amplitude = np.array([s.amplitude for s in body.schedules] or [0.0])
        self.rest0 = plan.rest
        #: whether the plan has a muscle spring
        self.present = bool(self.muscle.any())
        self._springs = np.flatnonzero(self.muscle)  # the muscle springs' indices
        self._rest0 = self.rest0[self._springs]
        self._amplitude = self.amplitude[self.group]  # each muscle spring's group's

    def contract(self, actions: Actions, rest: np.ndarray) -> None:
        """Write the muscle springs' rest lengths for ``actions`` into ``rest`` (S,), m
        (nothing without an activation)."""
        if actions.activation is None or not self.present:
            return
        rest[self._springs] = self._rest0 * (
            1.0 - actions.strength * self._amplitude * actions.activation[self.group])
