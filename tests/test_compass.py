"""Legs that hold their heading: each leg weakened while the body has turned toward its side.

Checked from sensor values alone (the factors, the activations, the legs' sides)
and from a still world turned by hand (the sensor ``leg_yaw``); the shipped
quadruped's golden walk (tests/test_golden.py) and its ``expect:`` block run it in
PyBullet.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")

from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from morphogen.physics import PhysicsSettings
from morphogen.physics.compass import Compass, heading_factors
from morphogen.physics.controller import ControllerContext, Sensors, chosen_controllers
from morphogen.physics.controller_settings import ControllerSettings
from morphogen.physics.gait import GaitClock
from morphogen.physics.legs import find_legs
from morphogen.physics.plan import make_plan
from morphogen.physics.sensing import BodySensing, controller_context
from morphogen.physics.testing import quadruped

COMPASS = ControllerSettings(legs={"kind": "compass", "gain": 6.0})


def _context(controller: ControllerSettings = COMPASS) -> ControllerContext:
    settings = PhysicsSettings()
    return ControllerContext(body=quadruped(), settings=settings, controller=controller,
                             dt=settings.dt, weight=10.0)


def test_a_leg_weakens_by_gain_times_the_turn_toward_its_side_and_never_below_zero():
    yaw = np.array([0.1, 0.1, -0.05, 0.5, np.nan, 0.0])
    side = np.array([1.0, -1.0, 1.0, 1.0, 1.0, -1.0])
    assert heading_factors(yaw, side, 6.0) == pytest.approx([0.4, 1.0, 1.0, 0.0, 1.0, 1.0])
    assert heading_factors(yaw, np.zeros(6), 6.0).tolist() == [1.0] * 6   # on the mid-plane
    assert heading_factors(yaw, side, 1.0) == pytest.approx([0.9, 1.0, 1.0, 0.5, 1.0, 1.0])


def test_the_synthetic_quadruped_has_two_legs_on_each_side():
    legs = find_legs(quadruped())
    assert sorted(legs.side.tolist()) == [-1.0, -1.0, 1.0, 1.0]
    body = quadruped()
    for leg, side in enumerate(legs.side):
        y = body.positions[legs.cell_leg == leg, 1].mean() - body.positions[:, 1].mean()
        assert np.sign(y) == side


def test_the_compass_scales_the_clock_s_groups_of_the_legs_on_the_turned_side():
    context = _context()
    compass, clock = Compass(context), GaitClock(context)
    legs = context.legs
    for t in (0.0, 0.06, 0.13, 0.4):
        plain = clock.act(Sensors.given(t)).activation
        straight = compass.act(Sensors.given(t, leg_yaw=np.zeros(4))).activation
        assert straight.tolist() == plain.tolist()   # no turn: the open-loop gait
        turned = compass.act(Sensors.given(t, leg_yaw=np.full(4, 0.1))).activation
        factor = np.where(legs.side[legs.group_leg] > 0, 0.4, 1.0)
        assert turned == pytest.approx(plain * factor)


def test_the_genome_chooses_the_compass_and_refuses_a_gain_out_of_range():
    assert chosen_controllers(COMPASS) == ("compass",)
    ratchet = ControllerSettings(legs={"kind": "compass"},
                                 hooves={"kind": "ratchet", "grip": 1.5})
    assert chosen_controllers(ratchet) == ("compass", "ratchet")
    assert ratchet.legs.gain == 6.0
    for gain in (0.0, -1.0, 1000.0):
        with pytest.raises(ValidationError, match="gain"):
            ControllerSettings(legs={"kind": "compass", "gain": gain})


def test_leg_yaw_is_each_leg_s_turn_about_the_vertical_since_birth():
    body, upright = quadruped(), PhysicsSettings(placement="upright", horseshoe=1.0)
    plan = make_plan(body, upright, dissolve_flesh=False, rng=np.random.default_rng(0))
    context = controller_context(body, plan, upright, ControllerSettings(), 9.81)
    turn = {"about": np.eye(3)}

    class StillWorld:
        x, v = plan.x0, np.zeros_like(plan.x0)

        def ground_forces(self):
            return np.zeros(len(plan.bodies))

        def body_rotations(self, bodies):
            return np.array([turn["about"] @ plan.bodies[b].rotation for b in bodies])

    sensing = BodySensing(context, plan, StillWorld())
    assert sensing.frame(0.0).reading("leg_yaw") == pytest.approx(np.zeros(4))
    up = np.cross(plan.forward, plan.lateral)
    for angle in (0.3, -1.2, 3.0):
        turn["about"] = Rotation.from_rotvec(angle * up).as_matrix()
        assert sensing.frame(0.1).reading("leg_yaw") == pytest.approx(np.full(4, angle))
    turn["about"] = Rotation.from_rotvec(3.5 * up).as_matrix()      # past half a turn
    assert sensing.frame(0.2).reading("leg_yaw") == pytest.approx(np.full(4, 3.5 - 2 * np.pi))
    # a leg swinging fore and aft about the lateral axis does not turn
    turn["about"] = Rotation.from_rotvec(0.4 * plan.lateral).as_matrix()
    assert sensing.frame(0.3).reading("leg_yaw") == pytest.approx(np.zeros(4), abs=1e-12)


def test_a_group_in_no_leg_keeps_its_stroke_however_the_body_turned():
    import dataclasses

    context = _context()
    legs = context.legs
    group_leg = legs.group_leg.copy()
    root = int(np.flatnonzero(legs.side[group_leg] > 0)[-1])
    group_leg[root] = -1   # the root's own muscle, where a leg of the +y side had it
    context.legs = dataclasses.replace(legs, group_leg=group_leg)
    compass, clock = Compass(context), GaitClock(context)
    resting = np.zeros(len(group_leg), bool)
    resting[group_leg >= 0] = legs.side[group_leg[group_leg >= 0]] > 0
    worked = 0.0
    for t in (0.0, 0.06, 0.13, 0.4):
        plain = clock.act(Sensors.given(t)).activation
        turned = compass.act(Sensors.given(t, leg_yaw=np.full(4, 1.0))).activation
        # a turn of 1 rad at gain 6: the +y side's legs rest, the root's group does not
        assert turned.tolist() == np.where(resting, 0.0, plain).tolist()
        worked += plain[root] * plain[resting].sum()
    assert worked > 0   # both were contracting at some time
