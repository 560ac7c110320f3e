"""The laid-out body as MJCF: MuJoCo loads it with the plan's bodies, masses, links,
hinges and muscles, to the last bit of the numbers written."""

from __future__ import annotations

import numpy as np
import pytest

from morphogen.physics.body import HOOF
from morphogen.physics.compile import compile_body
from morphogen.physics.mjcf import body_name, mjcf_text, quaternion
from morphogen.physics.plan import make_plan

mujoco = pytest.importorskip("mujoco", reason="needs mujoco (pip install 'morphogen[mujoco]')")

REL = 1e-9


@pytest.fixture(scope="module")
def laid_out(quadruped0):
    body = compile_body(quadruped0)
    settings = quadruped0.genome.physics
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    names = body.group_names
    text = mjcf_text(plan, settings, schedules=body.schedules, group_names=names)
    return plan, settings, body, names, mujoco.MjModel.from_xml_string(text)


def _close(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= REL * np.maximum(np.abs(b), 1e-300)))


def test_every_rigid_body_is_a_free_body_with_its_mass_inertia_and_pose(laid_out):
    plan, _, _, _, m = laid_out
    assert m.nbody == len(plan.bodies) + 1  # and the world
    assert _close(m.body_mass[1:], [rb.mass for rb in plan.bodies])
    assert _close(m.body_inertia[1:], [rb.inertia for rb in plan.bodies])
    assert _close(m.body_pos[1:], [rb.com for rb in plan.bodies])
    assert _close(m.body_quat[1:], [quaternion(rb.rotation) for rb in plan.bodies])
    assert m.njnt == len(plan.bodies)
    assert {int(t) for t in m.jnt_type} == {int(mujoco.mjtJoint.mjJNT_FREE)}
    for b in (0, len(plan.bodies) - 1):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b + 1) == body_name(plan, b)


def test_every_cell_is_a_sphere_of_its_radius_and_a_hoof_has_its_friction(laid_out):
    plan, settings, _, _, m = laid_out
    cells = m.geom_bodyid > 0
    assert cells.sum() == len(plan.x0)
    order = [int(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)[1:])
             for g in np.flatnonzero(cells)]
    assert _close(m.geom_size[cells, 0], plan.radii[order])
    hoof = plan.tissue[order] == HOOF
    assert hoof.any() and _close(m.geom_friction[cells][hoof, 0],
                                 np.full(hoof.sum(), settings.hoof_friction))
    assert _close(m.geom_friction[cells][~hoof, 0], np.full((~hoof).sum(),
                                                            settings.cell_friction))


def test_every_elastic_link_is_a_tendon_with_its_stiffness_damping_and_rest(laid_out):
    plan, _, _, _, m = laid_out
    assert m.ntendon == len(plan.springs) > 0
    assert _close(m.tendon_stiffness, plan.stiffness)
    assert _close(m.tendon_damping, plan.damping)
    assert _close(m.tendon_lengthspring[:, 0], plan.rest)


def test_every_hinge_is_two_connects_and_every_muscle_link_an_actuator(laid_out):
    plan, _, body, names, m = laid_out
    assert len(plan.hinges) == 4 and m.neq == 2 * len(plan.hinges)
    assert _close(m.eq_data[:, :3], [p for h in plan.hinges for p in h.pivots_a])
    muscles = np.flatnonzero(plan.spring_group >= 0)
    assert m.nu == len(muscles) > 0
    amp = np.array([body.schedules[g].amplitude for g in plan.spring_group[muscles]])
    assert _close(m.actuator_gainprm[:, 0], -plan.stiffness[muscles] * plan.rest[muscles] * amp)
    assert m.nnumeric == len(names)


def test_a_contracted_muscle_is_its_spring_at_the_shortened_rest_length(laid_out):
    """At one state, the tendon's spring plus the actuator at control a equals the spring
    force about L0 (1 - amplitude a), which is how the PyBullet world contracts a muscle."""
    plan, _, body, _, m = laid_out
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    i = int(np.flatnonzero(plan.spring_group >= 0)[0])
    k, rest = plan.stiffness[i], plan.rest[i]
    amp = body.schedules[plan.spring_group[i]].amplitude
    d.ctrl[:] = 0.6
    mujoco.mj_forward(m, d)
    length = d.ten_length[i]
    spring = -k * (length - rest)
    muscle = d.actuator_force[0]
    assert np.isclose(spring + muscle, -k * (length - rest * (1 - amp * 0.6)), rtol=1e-12)


def test_quaternion_of_a_rotation_turns_like_it():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        r = q_ * np.sign(np.linalg.det(q_))
        q = quaternion(r)
        back = np.zeros(9)
        mujoco.mju_quat2Mat(back, q)
        assert np.allclose(back.reshape(3, 3), r, atol=1e-12) and q[0] >= 0


def test_mujoco_steps_the_loaded_body_without_a_warning(laid_out):
    _, _, _, _, m = laid_out
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=200)
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.all(np.isfinite(d.qpos))
