"""physics.backend: mujoco: the same body, scenes and metrics, stepped by MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen
from morphogen.physics.body import HOOF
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


def _plan_and_world(body_and_settings, settings=None, scene="floor"):
    from morphogen.physics.mujoco_world import MujocoWorld
    from morphogen.physics.plan import make_plan
    from morphogen.physics.scene import load_scene

    body, shipped = body_and_settings
    settings = settings or shipped
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    return plan, MujocoWorld(plan, load_scene(scene), settings)


def test_the_springs_it_applies_are_the_tendons_of_its_mjcf(body_and_settings):
    """One step of the world (springs and forces computed here, explicit contact pairs)
    against MuJoCo stepping the exported MJCF (tendon springs, its broad phase) from the
    same state: the same accelerations. The world is first walked with a stroke of its
    muscles so that links are stretched and cells touch the floor."""
    import mujoco

    from morphogen.physics.mjcf import mjcf_text
    from morphogen.physics.scene import load_scene

    plan, world = _plan_and_world(body_and_settings)
    _, settings = body_and_settings
    rest = plan.rest.copy()
    muscle = plan.spring_group >= 0
    rest[muscle] *= 0.9
    for _ in range(200):
        world.advance(rest)
    model = mujoco.MjModel.from_xml_string(mjcf_text(plan, settings,
                                                     scene=load_scene("floor")))
    model.dof_damping[:] = world.model.dof_damping
    model.tendon_lengthspring[:, 0] = model.tendon_lengthspring[:, 1] = rest
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = world.data.qpos, world.data.qvel
    mujoco.mj_forward(model, data)
    assert data.ncon > 0 and np.abs(data.ten_length - rest).max() > 1e-4
    mujoco.mj_step(model, data)
    world.advance(rest)
    assert world.data.ncon == data.ncon
    scale = np.abs(data.qacc).max()
    assert np.abs(world.data.qacc - data.qacc).max() <= 1e-6 * scale
    assert np.allclose(world.data.qpos, data.qpos, rtol=0, atol=1e-12)


def test_its_cells_move_with_their_bodies(body_and_settings):
    """The cells' velocities are their bodies' rigid motion: the finite difference of
    their positions over a step, to the step's second-order term."""
    plan, world = _plan_and_world(body_and_settings)
    rest = plan.rest.copy()
    for _ in range(100):
        world.advance(rest)
    x0, v0 = world.x.copy(), world.v.copy()
    world.advance(rest)
    moved = (world.x - x0) / world.h
    assert np.abs(v0).max() > 0.01
    assert np.abs(moved - world.v).max() < 0.05 * np.abs(v0).max()


#: MuJoCo's own soft defaults, the base each switch below is measured against.
SOFT = {"contact_timeconst": 0.02, "contact_impedance": (0.9, 0.95, 0.001),
        "hinge_timeconst": 0.02, "rolling_friction": False, "noslip_iterations": 0}


def test_the_default_world_is_the_rigid_one(body_and_settings):
    """Stiff contacts and hinges, no slip, bone's rolling friction (docs/studies.md)."""
    _, world = _plan_and_world(body_and_settings)
    m = world.model
    assert m.opt.noslip_iterations == 10 and np.all(m.pair_solref[:, 0] == 0.0025)
    assert np.all(m.eq_solref[:, 0] == 0.0025) and 6 in set(m.pair_dim.tolist())


@pytest.mark.parametrize("field, value", [
    ("collision_spheres", "pybullet"), ("friction", "per_body"),
    ("rolling_friction", True), ("contact_timeconst", 0.0025), ("hinge_timeconst", 0.0025)])
def test_each_of_pybullets_ways_changes_that_one_thing(body_and_settings, field, value):
    """physics.mujoco switches: from MuJoCo's soft defaults, the compiled world differs
    in what the field names, and only there."""
    from morphogen.physics.compound import MAX_COMPOUND_CHILDREN, collision_cells

    _, settings = body_and_settings
    soft = settings.model_copy(update={"mujoco": settings.mujoco.model_copy(update=SOFT)})
    changed = soft.model_copy(update={"mujoco": soft.mujoco.model_copy(
        update={field: value})})
    plan, base = _plan_and_world(body_and_settings, soft)
    _, world = _plan_and_world(body_and_settings, changed)
    m, b = world.model, base.model
    compounds = [rb for rb in plan.bodies if len(rb.cells) > 1]
    if field == "collision_spheres":
        big = [rb for rb in compounds if len(rb.cells) > MAX_COMPOUND_CHILDREN]
        assert big and m.npair < b.npair
        colliding = {int(g) for g in m.pair_geom2}
        for rb in big:
            names = {f"c{c}" for c in rb.cells[collision_cells(rb.local)].tolist()}
            mine = {m.geom(g).name for g in colliding if m.geom(g).name[1:].isdigit()
                    and int(m.geom(g).name[1:]) in set(rb.cells.tolist())}
            assert mine == names
        return
    assert m.npair == b.npair
    if field == "friction":
        hoofed = [rb for rb in compounds if (plan.tissue[rb.cells] == HOOF).any()]
        geoms = [m.geom(f"c{c}").id for rb in hoofed for c in rb.cells.tolist()]
        assert np.all(m.geom_friction[geoms, 0] == settings.hoof_friction)
        assert (b.geom_friction[geoms, 0] != m.geom_friction[geoms, 0]).any()
        assert np.array_equal(m.pair_friction[:, 0], m.geom_friction[m.pair_geom2, 0])
    elif field == "rolling_friction":
        assert set(m.pair_dim.tolist()) == {3, 6} and set(b.pair_dim.tolist()) == {3}
        bone = m.pair_dim == 6
        assert np.all(m.pair_friction[bone, 3] == settings.bone_rolling_friction)
    elif field == "contact_timeconst":
        assert np.all(m.pair_solref[:, 0] == value) and np.all(b.pair_solref[:, 0] == 0.02)
    else:
        assert m.neq > 0 and np.all(m.eq_solref[:, 0] == value)
        assert np.all(b.eq_solref[:, 0] == 0.02)
    assert np.array_equal(m.geom_size, b.geom_size) and np.array_equal(m.body_mass,
                                                                        b.body_mass)


def test_a_rollout_over_threads_gives_the_loops_states_bit_for_bit(body_and_settings):
    """mujoco.rollout, a frame a call for three runs of the exported MJCF on two
    threads, against the same frames stepped one run after another."""
    from morphogen.physics.mujoco_batch import MuscleModel, loop_frames, rollout_frames
    from morphogen.physics.scene import load_scene

    body, settings = body_and_settings
    plan, _ = _plan_and_world(body_and_settings)
    muscles = MuscleModel(plan, body, settings, load_scene("floor"))
    assert muscles.model.nu > 0
    rng = np.random.default_rng(0)
    groups = len(body.schedules)
    controls = [muscles.controls(rng.random((3, groups))) for _ in range(6)]
    loop = loop_frames(muscles, controls, settings.substeps)
    assert np.array_equal(rollout_frames(muscles, controls, settings.substeps, 2), loop)
    assert not np.array_equal(loop[0], loop[1])  # the runs' controls differ, and so do they
    assert not np.array_equal(loop[0], muscles.start)
