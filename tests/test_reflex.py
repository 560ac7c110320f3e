"""The legs (morphogen.physics.legs), their local load feedback (morphogen.physics.reflex)
and the gait's soft start."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from morphogen.physics import behave, reflex
from morphogen.physics.body import MuscleSchedule
from morphogen.physics.controller_settings import ControllerSettings
from morphogen.physics.legs import find_legs
from morphogen.physics.reflex import advance_clocks
from morphogen.physics.settings import PhysicsSettings
from morphogen.physics.testing import materials, quadruped


def test_find_legs_names_each_leg_and_its_rear_group():
    body = quadruped()
    legs = find_legs(body)
    assert legs.count == 4
    # group 2k is leg k's front face, 2k + 1 its back face (the retractor)
    assert sorted(set(legs.group_leg.tolist())) == [0, 1, 2, 3]
    for leg in range(4):
        _front, back = np.flatnonzero(legs.group_leg == leg)
        s = body.schedules[back]
        assert legs.stroke_centre[leg] == pytest.approx((s.phase + s.duty / 2) % 1.0)
    assert np.all(legs.cell_leg[body.module == 0] == -1)
    assert np.all(legs.cell_leg[body.module > 0] >= 0)


def test_a_leg_whose_muscle_lies_in_the_body_still_reads_its_own_clock():
    body = quadruped()
    # leg 0 keeps none of its muscle: its two groups lie wholly in the body's flesh
    # at its hip, as structure.muscle_cells grows them
    group = body.muscle_group.copy()
    group[(body.module == 1) & (group >= 0)] = -1
    hip_only = dataclasses.replace(body, muscle_group=group)
    assert not np.any(hip_only.muscle_group[hip_only.module == 1] >= 0)
    legs = find_legs(hip_only)
    assert legs.count == 4
    np.testing.assert_array_equal(legs.group_leg, find_legs(body).group_leg)
    np.testing.assert_array_equal(legs.cell_leg, find_legs(body).cell_leg)


def test_clocks_run_at_one_without_load_and_stop_in_a_loaded_stroke():
    body = quadruped(schedules=tuple(MuscleSchedule(1.0, 0.25, 0.3, 0.5) for _ in range(8)))
    legs = find_legs(body)
    centre = legs.stroke_centre * legs.period   # the clock at the middle of the stroke, s
    unloaded = advance_clocks(centre, np.zeros(4), legs, gain=1.0, dt=0.01)
    assert unloaded == pytest.approx(centre + 0.01)
    loaded = advance_clocks(centre, np.ones(4), legs, gain=1.0, dt=0.01)
    assert loaded == pytest.approx(centre)             # held in its stroke while loaded
    swing = centre + 0.5 * legs.period                 # half a cycle on: the swing
    assert advance_clocks(swing, np.ones(4), legs, 1.0, 0.01) == pytest.approx(swing + 0.02)
    assert np.all(advance_clocks(centre, np.full(4, 5.0), legs, 1.0, 0.01) >= centre)


def _walk_sensed(body, monkeypatch, gain: float) -> tuple[np.ndarray, np.ndarray, Any]:
    """A 1.5 s walk with load feedback of ``gain``: each frame's (L,) leg clocks (s)
    and normalised loads as the ``LoadFeedback`` controller reads them, and the result."""
    clocks, loads = [], []
    act = reflex.LoadFeedback.act

    def acting(controller, sensors):
        if controller.gain and controller.started:
            clocks.append(controller.clock.copy())
            loads.append(sensors.leg_load / controller.share)
        return act(controller, sensors)

    monkeypatch.setattr(reflex.LoadFeedback, "act", acting)
    result = behave(body, "floor", seconds=1.5, seed=3, settings=materials(),
                    controller=ControllerSettings(legs={"kind": "load_feedback", "gain": gain}))
    return np.array(clocks), np.array(loads), result


def test_load_feedback_makes_each_leg_bear_its_load_in_its_power_stroke(monkeypatch):
    """What the feedback is for (morphogen.physics.reflex): a loaded leg lingers in its
    power stroke and hurries through its swing. So over a walk the load-weighted
    mean of cos 2π(τ/T − c), +1 for load borne mid-stroke and −1 mid-swing, rises
    on every leg from the open-loop gait (a gain of 1e-9: clocks within 1e-9 s of
    t, loads read) to a gain of 1 (on seed 3: −0.19 → −0.04 on the leg that
    fares worst, 0.58 → 0.92 on the best)."""
    body = quadruped()
    legs = find_legs(body)

    def stroke_share(clocks, loads):
        u = clocks / legs.period - legs.stroke_centre
        return (loads * np.cos(2 * np.pi * u)).sum(axis=0) / loads.sum(axis=0)

    clocks, loads, _ = _walk_sensed(body, monkeypatch, 1e-9)
    assert np.allclose(clocks[-1], (len(clocks) - 1) * PhysicsSettings().dt, atol=1e-6)
    assert np.all(loads.sum(axis=0) > 0), "every leg bears weight at some frame"
    open_loop = stroke_share(clocks, loads)
    clocks, loads, a = _walk_sensed(body, monkeypatch, 1.0)
    closed = stroke_share(clocks, loads)
    assert np.all(closed > open_loop), (open_loop, closed)
    _, _, b = _walk_sensed(body, monkeypatch, 1.0)
    np.testing.assert_array_equal(a.com, b.com)  # and stays deterministic
