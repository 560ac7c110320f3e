"""The stairs task: where the steps are, and the metrics and fitness that measure the climb.

Pure functions on synthetic COM tracks (no physics run), except the last test,
which builds the PyBullet world of the ``stairs`` preset around a small body.
"""

from __future__ import annotations

import numpy as np
import pytest
from morphogen.plugins import tasks

from morphogen.errors import GenomeError
from morphogen.physics.metrics import (
    MOVED_MIN,
    climb_metrics,
    moved,
    settled_index,
    steps_reached,
    summarize,
)
from morphogen.physics.scene import STAIRS_GAP, Stairs, load_scene, stairs_start, step_edges
from morphogen.search.evaluation import METRICS, row_value

CUBE = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.05, 0.05) for z in (0.0, 0.1)])


def track(x: np.ndarray, y: np.ndarray | float = 0.0, z: np.ndarray | float = 0.1) -> np.ndarray:
    """(T, 3) COM track from its coordinates, m."""
    x = np.asarray(x, float)
    return np.stack(np.broadcast_arrays(x, y, z), axis=1).astype(float)


def metrics_of(com: np.ndarray, stairs: Stairs | None = None, **kw) -> dict:
    return summarize(com=com, footprints=np.zeros((0, 3)), x_start=CUBE, ball=None,
                     stairs=stairs, radius=0.025, **kw)


# --- the scene ----------------------------------------------------------------

def test_the_preset_starts_the_stairs_just_ahead_of_the_front():
    st = load_scene("stairs").stairs
    assert st is not None and st.relative_to == "front" and st.start == STAIRS_GAP == 0.05
    assert (st.count, st.rise, st.run) == (3, 0.05, 0.3)
    front = 0.1 + 0.025  # front-most cell centre plus the cell radius
    assert stairs_start(st, front) == pytest.approx(0.175)
    assert step_edges(st, front) == pytest.approx([0.175, 0.475, 0.775])


def test_origin_relative_stairs_ignore_the_front():
    st = Stairs(start=0.6)
    assert st.relative_to == "origin"
    assert stairs_start(st, 0.4) == 0.6 and step_edges(st, 0.4) == pytest.approx([0.6, 0.9, 1.2])
    assert stairs_start(Stairs(start=-0.2), 1.0) == -0.2  # behind the origin: allowed


def test_an_old_scene_file_without_relative_to_loads_unchanged(tmp_path):
    path = tmp_path / "old.yaml"
    path.write_text("stairs:\n  count: 4\n  rise: 0.04\n  start: 0.8\n")
    scene = load_scene(path)
    assert scene.stairs is not None and scene.stairs.relative_to == "origin"
    assert scene.stairs.model_dump() == {"count": 4, "rise": 0.04, "run": 0.3, "start": 0.8,
                                         "relative_to": "origin", "width": 2.0}
    assert stairs_start(scene.stairs, 0.3) == 0.8
    assert load_scene({"stairs": {}}).stairs == Stairs(start=0.6, relative_to="origin")


def test_bad_stairs_values_are_refused_with_their_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("stairs:\n  relative_to: back\n")
    with pytest.raises(GenomeError, match=r"bad\.yaml:2: stairs\.relative_to: .*'front'"):
        load_scene(path)
    with pytest.raises(GenomeError, match="inside the creature"):
        load_scene({"stairs": {"relative_to": "front", "start": -0.01}})
    with pytest.raises(GenomeError, match=r"stairs\.run"):
        load_scene({"stairs": {"run": 0}})


def test_the_scene_round_trips_as_plain_data():
    """A sweep sends the scene to its workers as ``model_dump(mode="json")``."""
    scene = load_scene("stairs")
    assert load_scene(scene.model_dump(mode="json")) == scene


# --- the metrics --------------------------------------------------------------

def test_a_body_that_does_not_move_is_not_straight():
    """A jiggle of 5 mm straight ahead has straightness 1, and is no walk."""
    com = track(np.linspace(0.0, 0.005, 50))
    m = metrics_of(com)
    assert m["straightness"] == pytest.approx(1.0) and isinstance(m["straightness"], float)
    assert m["moved"] is False and m["straightness_valid"] is False
    assert tasks.straightness(m, None) == 0.0
    still = metrics_of(track(np.zeros(10)))
    assert still["straightness"] == 0.0 and still["moved"] is False


def test_a_walk_of_a_body_length_is_straight():
    com = track(np.linspace(0.0, 0.3, 50), y=0.02 * np.sin(np.linspace(0, 20, 50)))
    m = metrics_of(com)
    assert m["body_length"] == pytest.approx(np.hypot(0.2, 0.1))
    assert m["moved"] is True and m["straightness_valid"] is True
    assert 0 < tasks.straightness(m, None) == m["straightness"] < 1


def test_moved_is_a_quarter_of_the_body_length_and_a_centimetre():
    assert moved(0.25, 1.0) and not moved(0.249, 1.0)
    assert moved(MOVED_MIN, 0.0) and not moved(0.009, 0.0)  # a single cell


def test_climb_is_the_rise_of_the_com():
    z = np.concatenate([np.full(10, 0.1), np.linspace(0.1, 0.25, 10), np.full(5, 0.2)])
    m = climb_metrics(track(np.zeros(len(z)), z=z))
    assert m["climb"] == pytest.approx(0.1) and m["climb_max"] == pytest.approx(0.15)
    fell = climb_metrics(track(np.zeros(3), z=[0.1, 0.12, 0.05]))
    assert fell["climb"] == pytest.approx(-0.05) and fell["climb_max"] == pytest.approx(0.02)
    m = metrics_of(track(np.linspace(0, 1, 5), z=np.linspace(0.1, 0.2, 5)))
    assert m["climb"] == pytest.approx(0.1) == tasks.climb(m, None)
    assert tasks.climb_max(m, None) == pytest.approx(0.1)


def test_the_climb_is_measured_from_the_settled_height():
    """A body set down sinks on its legs first: the rise counts from its stance."""
    times = np.arange(0, 3.0, 0.25)  # 0, 0.25, ..., 2.75 s
    z = np.array([0.3, 0.27, 0.25, 0.25, 0.25, 0.25, 0.27, 0.30, 0.35, 0.35, 0.3, 0.3])
    assert settled_index(times, 0.5) == 4 and settled_index(None, 0.5) == 0
    assert settled_index(times, 10.0) == len(times) - 1  # a run too short to settle
    m = metrics_of(track(np.zeros(len(z)), z=z), times=times, gravity_ramp=0.5)
    assert m["com_settled_height"] == 0.25
    assert m["climb"] == pytest.approx(0.05) and m["climb_max"] == pytest.approx(0.1)
    assert metrics_of(track(np.zeros(len(z)), z=z))["climb_max"] == pytest.approx(0.05)


def test_steps_reached_counts_the_treads_the_com_got_over():
    st = Stairs(start=0.05, relative_to="front")  # front 0.125: edges 0.175, 0.475, 0.775
    front = 0.125
    for x_max, want in [(0.0, 0), (0.324, 0), (0.325, 1), (0.7, 2), (0.926, 3), (5.0, 3)]:
        com = track(np.linspace(0.0, x_max, 20))
        assert steps_reached(com, st, front) == want, x_max
    # the farthest point counts, not the end: up two steps, then back down
    com = track(np.concatenate([np.linspace(0, 0.7, 10), np.linspace(0.7, 0.1, 10)]))
    assert steps_reached(com, st, front) == 2
    # beside the flight (|y| > width / 2) is not on it
    assert steps_reached(track(np.linspace(0, 2, 5), y=1.2), st, front) == 0

def test_a_step_counts_only_when_the_body_stands_on_it():
    """Up two steps, upright (COM 0.1 m above the tread it is over); then a walk that
    ends over the first step with its COM no higher than on the floor, 0.05 m above
    the tread (under 0.75 of its 0.1 m stance): fallen onto it."""
    st = Stairs(start=0.05, relative_to="front")
    x = np.linspace(0.0, 0.7, 29)
    under = np.searchsorted(np.array(step_edges(st, 0.125)), x, side="right")  # step number
    com = track(x, z=0.1 + st.rise * under)
    m = metrics_of(com, st)
    assert m["com_settled_height"] == pytest.approx(0.1) and m["climb"] == pytest.approx(0.1)
    assert m["steps_reached"] == 2 and tasks.steps_reached(m, None) == 2.0
    fell = track(np.linspace(0.0, 0.4, 20), z=np.r_[np.full(19, 0.1), 0.09])
    assert steps_reached(fell, st, 0.125) == 1  # no height test
    assert steps_reached(fell, st, 0.125, stance=0.1) == 0
    assert metrics_of(fell, st)["steps_reached"] == 0


def test_without_stairs_there_are_no_steps():
    m = metrics_of(track(np.linspace(0.0, 2.0, 20)))
    assert m["steps_reached"] is None and tasks.steps_reached(m, None) == 0.0


# --- results tables and the fitness registry ----------------------------------

def test_the_new_metrics_go_into_result_rows():
    assert {"moved", "climb", "climb_max", "steps_reached"} <= set(METRICS)
    m = metrics_of(track(np.linspace(0.0, 0.7, 20)), Stairs())  # short of the 1st step
    row = {k: row_value(k, m.get(k)) for k in METRICS}
    assert row["moved"] is True and row["steps_reached"] == 0
    assert type(row["steps_reached"]) is int and type(row["climb"]) is float
    assert row_value("steps_reached", None) is None and row_value("moved", None) is False


def test_the_stairs_fitness_functions_are_registered():
    from morphogen.search.tasks import SearchRegistry

    reg = SearchRegistry()
    assert {"straightness", "climb", "climb_max", "steps_reached"} <= set(reg.fitness)
    assert "did not move" in reg.fitness["straightness"].description
    assert reg.resolve("stairs")[1]["stairs"]["relative_to"] == "front"


# --- the world ----------------------------------------------------------------

def test_the_world_puts_the_first_step_where_stairs_start_says():
    """The first step's box begins STAIRS_GAP ahead of the body's front-most cell surface."""
    pybullet = pytest.importorskip("pybullet")
    from morphogen.physics import PhysicalBody, PhysicsSettings
    from morphogen.physics.body import FLESH
    from morphogen.physics.bullet import World
    from morphogen.physics.plan import make_plan

    cells = np.array([[x, y, z] for x in range(3) for y in range(2) for z in range(2)], float)
    near = np.linalg.norm(cells[:, None] - cells[None], axis=-1) == 1
    links = np.argwhere(np.triu(near))
    body = PhysicalBody(positions=cells, links=links, tissue=np.full(len(cells), FLESH, np.int8))
    settings = PhysicsSettings()
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    scene = load_scene("stairs")
    st = scene.stairs
    front = float(plan.x0[:, 0].max()) + plan.radius
    with World(plan, scene, settings) as world:
        first = world.world_bodies[1]  # after the floor, the steps from the lowest up
        (cx, _, cz), _ = pybullet.getBasePositionAndOrientation(first, world.cid)
    assert cz == pytest.approx(st.rise / 2)
    assert cx - st.count * st.run / 2 == pytest.approx(front + STAIRS_GAP), \
        "World._build places the stairs with stairs_start"
