"""physics.backend: mujoco: the same body, scenes and metrics, stepped by MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen
from morphogen.physics.compile import compile_body

pytest.importorskip("mujoco", reason="needs mujoco (pip install 'morphogen[mujoco]')")


@pytest.fixture(scope="module")
def body_and_settings(quadruped0):
    settings = quadruped0.genome.physics.model_copy(update={"backend": "mujoco"})
    return compile_body(quadruped0), settings


def _behave(body_and_settings, scene="floor", seconds=2.0, **kw):
    body, settings = body_and_settings
    return morphogen.behave(body, scene, seconds=seconds, seed=0, settings=settings, **kw)


def test_the_same_seed_walks_the_same_bit_for_bit(body_and_settings):
    a, b = _behave(body_and_settings), _behave(body_and_settings)
    assert np.array_equal(a.com, b.com) and np.array_equal(a.final_positions, b.final_positions)
    keep = {k: v for k, v in a.metrics.items() if k != "wall_seconds"}
    assert keep == {k: v for k, v in b.metrics.items() if k != "wall_seconds"}
    assert a.metrics["backend"] == "mujoco" and not a.metrics["nan_or_explosion"]


def test_it_stands_on_its_hooves_and_its_muscles_move_it(body_and_settings):
    relaxed = _behave(body_and_settings, muscles=False)
    m = relaxed.metrics
    assert m["com_final_height"] >= 0.8 * m["com_start"][2]
    walked = _behave(body_and_settings)
    assert walked.metrics["com_final_height"] >= 0.8 * m["com_start"][2]
    moved = np.linalg.norm(walked.final_positions - relaxed.final_positions, axis=1)
    assert np.median(moved) > 0.01  # the gait's strokes move the legs and body (m)


def test_the_metrics_are_those_of_the_pybullet_world(quadruped0, body_and_settings):
    body, _ = body_and_settings
    bullet = morphogen.behave(body, "floor", seconds=0.5, seed=0,
                              settings=quadruped0.genome.physics)
    mujoco_run = _behave(body_and_settings, seconds=0.5)
    assert set(mujoco_run.metrics) == set(bullet.metrics)
    assert mujoco_run.com.shape == bullet.com.shape
    assert len(mujoco_run.footprints) > 0


@pytest.mark.parametrize("scene", ["stairs", "ball"])
def test_the_scenes_are_in_the_mujoco_world(body_and_settings, scene):
    result = _behave(body_and_settings, scene=scene, seconds=0.3)
    assert not result.metrics["nan_or_explosion"]
    if scene == "ball":
        assert result.ball_track is not None and len(result.ball_track) == len(result.times)
    else:
        assert result.metrics["steps_reached"] is not None
