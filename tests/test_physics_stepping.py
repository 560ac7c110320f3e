"""The physics step: free cells integrated as PyBullet does, parked out of it.

A cell that cannot touch a world body moves by gravity and its springs only;
``morphogen.physics.springs.free_flight`` advances it with PyBullet's own
update and the cell is parked outside PyBullet until it comes near the world
again (``World.advance``). These tests check the update bit for bit against
PyBullet, that no cell near the floor is ever parked, and that the compiled
and the numpy loops agree.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from morphogen.errors import GenomeError
from morphogen.genome import load_genome

pybullet = pytest.importorskip("pybullet")

from morphogen.physics import behave, load_scene  # noqa: E402
from morphogen.physics import springs as sp  # noqa: E402
from morphogen.physics.body import HOOF  # noqa: E402
from morphogen.physics.bullet import World  # noqa: E402
from morphogen.physics.controller_settings import ControllerSettings  # noqa: E402
from morphogen.physics.hooves import Ratchet  # noqa: E402
from morphogen.physics.plan import make_plan  # noqa: E402
from morphogen.physics.sensing import BodySensing, controller_context  # noqa: E402
from morphogen.physics.testing import materials, quadruped  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_free_flight_is_pybullets_own_step():
    """200 steps of a damped sphere under gravity and a changing force: the
    prediction equals PyBullet's state to the last bit."""
    rng = np.random.default_rng(5)
    h, mass, damping = 1 / 960, 0.03, 0.1
    cid = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setPhysicsEngineParameter(fixedTimeStep=h, numSubSteps=1, physicsClientId=cid)
        pybullet.setGravity(0, 0, -9.81, physicsClientId=cid)
        shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.025,
                                              physicsClientId=cid)
        bid = pybullet.createMultiBody(mass, shape, basePosition=[0, 0, 5],
                                       useMaximalCoordinates=1, physicsClientId=cid)
        pybullet.changeDynamics(bid, -1, linearDamping=damping, physicsClientId=cid)
        x, v = np.array([[0.0, 0.0, 5.0]]), np.zeros((1, 3))
        new, vel, near = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1, bool)
        cells, inv_mass = np.zeros(1, np.int64), np.array([1 / mass])
        box = np.zeros((0, 3))
        for _ in range(200):
            force = rng.normal(0.0, 0.3, (1, 3))
            pybullet.applyExternalForce(bid, -1, force[0].tolist(), x[0].tolist(),
                                        pybullet.WORLD_FRAME, physicsClientId=cid)
            pybullet.stepSimulation(physicsClientId=cid)
            sp.free_flight(x, v, force, cells, inv_mass, (1 - damping) ** h,
                           np.array([0.0, 0.0, -9.81]), h, 0.0375, box, box, new, vel, near)
            x, v = new.copy(), vel.copy()
            pos = np.array(pybullet.getBasePositionAndOrientation(bid, cid)[0])
            lin = np.array(pybullet.getBaseVelocity(bid, cid)[0])
            assert np.array_equal(pos, x[0]), (pos - x[0], lin - v[0])
            assert np.array_equal(lin, v[0]), (lin - v[0], lin)
            assert not near[0]
    finally:
        pybullet.disconnect(cid)


def test_no_cell_near_the_world_is_parked():
    """The synthetic quadruped walking on the ball scene: at every step every
    cell within two radii of the floor or of the ball's box is in PyBullet, and
    most cells of the body (those up in the air) are out of it (removed from
    PyBullet, or parked there)."""
    body = quadruped()
    settings = materials()
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    scene = load_scene("ball")
    parked_share = []
    with World(plan, scene, settings) as world:
        rest = plan.rest.copy()
        sc = world._sphere_cell
        made = world._sphere_ids.copy()  # each sphere's body at the start
        for step in range(400):
            world.advance(rest)
            lo, hi = world._world_boxes()
            xs = world.x[sc]
            close = xs[:, 2] < 2 * plan.radius
            for a, b in zip(lo, hi, strict=True):
                close |= np.all((xs > a - 2 * plan.radius) & (xs < b + 2 * plan.radius), axis=1)
            assert not np.any(close & ~world._in_world), f"step {step}"
            assert np.all(world._sphere_ids[world._in_world] >= 0)  # a cell there has a body
            parked_share.append(1.0 - world._in_world.mean())
            if step == 399:  # a cell out of PyBullet has no body there, or one asleep
                out = np.flatnonzero(~world._in_world)  # where it was parked
                removed = world._removed[out]
                assert removed.any() and not removed.all()  # both: cells came back too
                assert np.all(world._sphere_ids[out[removed]] == -1)
                for i in out[removed][:5].tolist():
                    if int(made[i]) in world._body_index:
                        continue  # PyBullet gave its id to a cell made again since
                    with pytest.raises(pybullet.error):
                        pybullet.getBasePositionAndOrientation(int(made[i]),
                                                               physicsClientId=world.cid)
                for i in out[~removed][:5].tolist():
                    bid = int(world._sphere_ids[i])
                    where = pybullet.getBasePositionAndOrientation(
                        bid, physicsClientId=world.cid)[0]
                    assert np.allclose(where, world._parking[i])
    assert np.mean(parked_share) > 0.5


def test_parking_matches_the_all_in_pybullet_reference():
    """The default stepping against ``exact_reads`` (every cell in PyBullet all the
    time): 1 s of the synthetic quadruped's gait ends in the same place, within
    what a perturbation of the start at the 1e-9 level changes (contacts make the
    motion sensitive: both differences are of the order of a millimetre)."""
    body = quadruped()
    base = materials()
    ref = behave(body, "floor", seconds=1.0, settings=base.model_copy(update={"exact_reads": True}))
    fast = behave(body, "floor", seconds=1.0, settings=base)
    nudged = behave(body, "floor", seconds=1.0, settings=base.model_copy(
        update={"exact_reads": True, "jitter": base.jitter * (1 + 1e-9)}))
    moved = np.abs(ref.com - fast.com).max()
    chaos = np.abs(ref.com - nudged.com).max()
    assert moved < 5e-3 and moved < 10 * max(chaos, 1e-6)
    assert abs(ref.metrics["distance"] - fast.metrics["distance"]) < 0.01
    # how much faster parking is belongs to tools/bench_physics.py, not to a timed test


def test_compiled_and_numpy_loops_agree():
    rng = np.random.default_rng(2)
    m, s = 50, 200
    x, v = rng.normal(size=(m, 3)), rng.normal(size=(m, 3))
    springs = rng.integers(0, m, (s, 2)).astype(np.int64)
    springs = springs[springs[:, 0] != springs[:, 1]]
    rest = rng.uniform(0.5, 1.5, len(springs))
    k, c = rng.uniform(1, 10, len(springs)), rng.uniform(0, 1, len(springs))
    a, b = np.zeros((m, 3)), np.zeros((m, 3))
    sp._forces_numpy(x, v, springs, rest, k, c, a)
    sp.spring_forces(x, v, springs, rest, k, c, b)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
    cells = np.arange(20, dtype=np.int64)
    owner = (cells % 3).astype(np.int64)
    com = rng.normal(size=(3, 3))
    f1, t1, f2, t2 = (np.zeros((3, 3)) for _ in range(4))
    sp._wrench_numpy(x, a, cells, owner, com, f1, t1)
    sp.body_wrench(x, a, cells, owner, com, f2, t2)
    assert np.allclose(f1, f2, atol=1e-12) and np.allclose(t1, t2, atol=1e-12)
    lo, hi = np.array([[-0.5, -0.5, -0.5]]), np.array([[0.5, 0.5, 0.5]])
    outs = [(np.zeros((m, 3)), np.zeros((m, 3)), np.zeros(m, bool)) for _ in range(2)]
    every = np.arange(m, dtype=np.int64)
    sp._predict_numpy(x, v, a, every, np.full(m, 2.0), 0.99, np.array([0, 0, -9.81]), 1e-3,
                      0.1, lo, hi, *outs[0])
    sp.free_flight(x, v, a, every, np.full(m, 2.0), 0.99, np.array([0, 0, -9.81]), 1e-3,
                   0.1, lo, hi, *outs[1])
    assert np.allclose(outs[0][0], outs[1][0], atol=1e-14)
    assert np.array_equal(outs[0][2], outs[1][2]) and outs[0][2].any() and not outs[0][2].all()
    q = rng.normal(size=(3, 4))
    states = [np.concatenate([com, q / np.linalg.norm(q, axis=1, keepdims=True),
                              np.zeros((3, 9))], axis=1) for _ in range(2)]
    poses = [(np.zeros((m, 3)), np.zeros((m, 3))) for _ in range(2)]
    sp._poses_numpy(states[0], x, cells, owner, v, 1e-3, *poses[0])
    sp.rigid_poses(states[1], x, cells, owner, v, 1e-3, *poses[1])
    assert np.allclose(states[0], states[1], rtol=0, atol=1e-15)
    rot = states[0][:, 7:].reshape(3, 3, 3)
    assert np.allclose(rot @ rot.transpose(0, 2, 1), np.eye(3), atol=1e-12)
    # the compiled loop adds a rotation's terms in numpy's einsum order: the same bits
    # where numpy's einsum takes that order (tools/bench_physics.py's machines)
    np.testing.assert_array_max_ulp(poses[0][0][cells], poses[1][0][cells], maxulp=2)
    np.testing.assert_array_max_ulp(poses[0][1][cells], poses[1][1][cells], maxulp=2**20)


def test_rotations_are_pybullets_matrices_bit_for_bit():
    """Both paths of ``rotations`` give what ``getMatrixFromQuaternion`` gives for the
    same quaternions, unit or not quite, in the rows asked for."""
    from morphogen.physics.bullet import p

    rng = np.random.default_rng(3)
    q = rng.normal(size=(2000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[::2] *= 1.0 + 1e-9 * rng.normal(size=(1000, 1))
    states = np.concatenate([rng.normal(size=(2000, 3)), q, np.zeros((2000, 9))], axis=1)
    rows = rng.permutation(2000)[:1500].astype(np.int64)
    expected = np.array([p.getMatrixFromQuaternion(r) for r in q[rows].tolist()])
    for turn in (sp.rotations, sp._turns_numpy):
        out = np.zeros((len(rows), 3, 3))
        turn(states, rows, out)
        assert np.array_equal(out.reshape(-1, 9).view(np.int64), expected.view(np.int64))


def test_bone_strain_is_the_largest_relative_change_bit_for_bit():
    """Both paths of ``bone_strain`` give max |‖x_j − x_i‖ / rest − 1| as numpy's norm
    of the rows computes it, and a NaN length gives NaN."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=(300, 3)) * rng.uniform(1e-3, 1e3, size=(300, 1))
    pairs = rng.integers(0, 300, (2000, 2)).astype(np.int64)
    rest = rng.uniform(0.1, 10.0, 2000)
    expected = float(np.max(np.abs(
        np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1) / rest - 1.0)))
    for strain in (sp.bone_strain, lambda *a: float(sp._strain_numpy(*a))):
        assert strain(x, pairs, rest) == expected
        bad = x.copy()
        bad[pairs[7, 0]] = np.nan
        assert np.isnan(strain(bad, pairs, rest))


def test_a_worlds_rotations_are_its_bodies_orientations():
    """``World.body_rotations`` gives each rigid body's matrix as PyBullet reads its
    orientation now, before the first step (asked of PyBullet) and after steps (from
    the poses the step read), for several bodies at once and for a sphere."""
    from morphogen.physics.bullet import p

    body = quadruped()
    settings = materials()
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    compound = [b for b, rb in enumerate(plan.bodies) if len(rb.cells) > 1]
    sphere = next(b for b, rb in enumerate(plan.bodies) if len(rb.cells) == 1)
    with World(plan, load_scene("floor"), settings) as world:
        rest = plan.rest.copy()
        for steps in (0, 30, 30):
            for _ in range(steps):
                world.advance(rest)
            for bodies in (compound, compound[::-1][:2], [compound[0], sphere]):
                seen = np.array([p.getMatrixFromQuaternion(p.getBasePositionAndOrientation(
                    world.ids[b], world.cid)[1]) for b in bodies]).reshape(-1, 3, 3)
                assert np.array_equal(world.body_rotations(bodies), seen)
        assert not np.allclose(seen[0], plan.bodies[compound[0]].rotation)  # it turned


@pytest.mark.parametrize("joints", ["hinge", "spring_hinge"])
def test_hinge_joints_hold_their_pivots(joints):
    """``joints: hinge`` and ``spring_hinge``: each leg of the synthetic quadruped hangs
    on two ball joints on the body's W-E axis; after 1 s of the gait both pivots of
    every hinge still coincide on the two bodies (within a millimetre), and the legs
    swing. ``spring_hinge`` keeps the joint links as springs beside the ball joints,
    ``hinge`` drops them."""
    body = quadruped()
    settings = materials(joints=joints)
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    springs = make_plan(body, materials(), dissolve_flesh=False,
                        rng=np.random.default_rng(0))
    assert not springs.hinges
    joint_springs = int((springs.stiffness == settings.joint_stiffness).sum())
    assert joint_springs > 0
    dropped = 0 if joints == "spring_hinge" else joint_springs
    assert len(plan.springs) == len(springs.springs) - dropped
    assert len(plan.hinges) >= 4  # every leg at least one (a leg may meet two body pieces)
    assert all(np.allclose(np.abs(h.axis), [0, 1, 0]) for h in plan.hinges)
    swing = []
    with World(plan, load_scene("floor"), settings) as world:
        rest = plan.rest.copy()
        muscle = plan.spring_group >= 0
        for frame in range(240):
            t = frame * settings.dt
            act = np.array([s.activation(t) for s in body.schedules])
            rest[muscle] = plan.rest[muscle] * (1 - 0.4 * act[plan.spring_group[muscle]])
            for _ in range(settings.substeps):
                world.advance(rest)
            swing.append(world.x[plan.bodies[plan.hinges[0].bodies[1]].cells].mean(axis=0))
        for hinge in plan.hinges:
            ends = []
            for b, pivots in zip(hinge.bodies, (hinge.pivots_a, hinge.pivots_b), strict=True):
                pos, quat = pybullet.getBasePositionAndOrientation(world.ids[b], world.cid)
                rot = np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
                ends.append(np.asarray(pos) + pivots @ rot.T)
            assert np.abs(ends[0] - ends[1]).max() < 1e-3
    assert np.ptp(np.array(swing)[:, 0]) > 1e-3


def test_ratchet_hooves_grip_backwards_and_glide_ahead():
    """Ratchet hooves of grip 2 and glide 0.25: a hoof sliding against the body's forward
    direction (+x, the body set down upright) gets twice ``hoof_friction``, one sliding
    ahead a quarter of it; the direction turns with the leg that carries the hoof, so
    after a quarter turn about the vertical, ahead is +y. From the world's sensors
    (``hoof_forward_speed``) through the ``ratchet`` controller to the friction
    PyBullet is given."""
    body = quadruped()
    settings = materials(horseshoe=2.0, placement="upright")
    ratchet_hooves = ControllerSettings(hooves={"kind": "ratchet", "grip": 2.0, "glide": 0.25})
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    context = controller_context(body, plan, settings, ratchet_hooves, 9.81)
    ratchet = Ratchet(context)
    mu = settings.hoof_friction
    with World(plan, load_scene("floor"), settings) as world:
        sensing = BodySensing(context, plan, world)
        shod = sensing.hooves
        held = np.concatenate([plan.bodies[b].cells for b in shod])
        assert set(np.flatnonzero(plan.tissue == HOOF)) <= set(held)  # every hoof shod
        assert [len(c) for c in context.hoof_cells] == [
            int((plan.tissue[plan.bodies[b].cells] == HOOF).sum()) for b in shod]

        def friction(b: int) -> float:
            return pybullet.getDynamicsInfo(world.ids[b], -1, physicsClientId=world.cid)[1]

        def slide(b: int, velocity: list[float]) -> None:
            world.v[plan.bodies[b].cells] = velocity
            world.set_friction(shod, ratchet.act(sensing.frame(0.0)).hoof_friction)

        for b in shod:
            slide(b, [-0.1, 0.02, 0.0])
            assert friction(b) == pytest.approx(2.0 * mu)
            slide(b, [0.1, 0.3, 0.0])
            assert friction(b) == pytest.approx(0.25 * mu)
        b = shod[0]
        pos, quat = pybullet.getBasePositionAndOrientation(world.ids[b], world.cid)
        turned = pybullet.getQuaternionFromEuler([0.0, 0.0, np.pi / 2])
        _, both = pybullet.multiplyTransforms([0, 0, 0], turned, [0, 0, 0], quat)
        pybullet.resetBasePositionAndOrientation(world.ids[b], pos, both, world.cid)
        slide(b, [0.3, -0.1, 0.0])  # ahead along x, backwards along the turned leg's y
        assert friction(b) == pytest.approx(2.0 * mu)
        slide(b, [-0.3, 0.1, 0.0])
        assert friction(b) == pytest.approx(0.25 * mu)


def test_a_ratchet_hoof_needs_a_leg_to_carry_it():
    """Ratchet hooves read their direction ahead from the leg that carries them: the
    genome's controller section may ask for them only with hooves rigid with their legs."""
    data = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    data["controller"]["hooves"] = {"kind": "ratchet", "grip": 2.0}
    assert load_genome(data).controller.ratchet.grip == 2.0
    for physics in ({"horseshoe": 1.0}, {"backend": "softbody"}):
        with pytest.raises(GenomeError, match="ratchet hooves need a hoof rigid with its leg"):
            load_genome({**data, "physics": physics})


def test_a_retry_at_more_substeps_integrates_the_same_springs():
    """The springs of a light body are softened for the step they are integrated with;
    a retry (``settings.refine``) passes its first attempt's substeps, so its body is
    the first attempt's, not a stiffer one."""
    body = quadruped()
    light = materials(cell_mass=0.002)  # light cells: some springs are softened at 4 substeps
    first = make_plan(body, light, dissolve_flesh=False, rng=np.random.default_rng(0))
    finer = light.model_copy(update={"substeps": 4 * light.substeps})
    stiffer = make_plan(body, finer, dissolve_flesh=False, rng=np.random.default_rng(0))
    retry = make_plan(body, finer, dissolve_flesh=False, rng=np.random.default_rng(0),
                      body_substeps=light.substeps)
    assert (stiffer.stiffness > first.stiffness).any()  # the scaling is in play
    np.testing.assert_array_equal(retry.stiffness, first.stiffness)


def test_behave_retries_with_the_first_attempts_body(monkeypatch):
    """``behave`` runs a blown-up attempt again at twice the substeps, with the body
    made stable for the first attempt's."""
    from types import SimpleNamespace

    from morphogen.physics import simulate

    calls = []

    def attempt(body, scene, *, settings, body_substeps, **kwargs):
        calls.append((settings.substeps, body_substeps))
        blew_up = len(calls) == 1
        return SimpleNamespace(metrics={"nan_or_explosion": blew_up, "wall_seconds": 0.0,
                                        "sim_seconds": 0.1, "exploded_cells": []})

    monkeypatch.setattr(simulate, "_attempt", attempt)
    result = simulate.behave(quadruped(), "floor", seconds=0.1, settings=materials(refine=1))
    assert calls == [(2, 2), (4, 2)]
    assert result.metrics["substeps"] == 4 and len(result.metrics["refined"]) == 1
