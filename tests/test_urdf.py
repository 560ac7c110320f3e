"""The skeleton as URDF: PyBullet loads it with the plan's bones, hinges and masses."""

from __future__ import annotations

import numpy as np
import pytest

from morphogen.physics.compile import compile_body
from morphogen.physics.mjcf import quaternion
from morphogen.physics.plan import make_plan
from morphogen.physics.quiet import import_pybullet
from morphogen.physics.urdf import rpy, skeleton_tree, urdf_text

REL = 1e-9


@pytest.fixture(scope="module")
def loaded(quadruped0, tmp_path_factory):
    p = import_pybullet()
    body = compile_body(quadruped0)
    settings = quadruped0.genome.physics
    plan = make_plan(body, settings, dissolve_flesh=False, rng=np.random.default_rng(0))
    path = tmp_path_factory.mktemp("urdf") / "quadruped.urdf"
    path.write_text(urdf_text(plan, settings))
    cid = p.connect(p.DIRECT)
    trunk, edges = skeleton_tree(plan)
    rb = plan.bodies[trunk]
    w, x, y, z = quaternion(rb.rotation)
    bid = p.loadURDF(str(path), basePosition=rb.com.tolist(), baseOrientation=[x, y, z, w],
                     flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    yield p, cid, bid, plan, trunk, edges
    p.disconnect(physicsClientId=cid)


def test_the_skeleton_tree_is_the_trunk_and_a_hinged_leg_each(loaded):
    _, _, _, plan, trunk, edges = loaded
    assert len(edges) == len(plan.hinges) == 4
    assert {parent for _, parent, _ in edges} == {trunk}
    assert len({child for _, _, child in edges}) == 4


def test_pybullet_gives_every_link_its_mass_inertia_and_place(loaded):
    p, cid, bid, plan, trunk, edges = loaded
    assert p.getNumJoints(bid, physicsClientId=cid) == len(edges)
    for j, b in [(-1, trunk), *((j, e[2]) for j, e in enumerate(edges))]:
        info = p.getDynamicsInfo(bid, j, physicsClientId=cid)
        rb = plan.bodies[b]
        assert abs(info[0] - rb.mass) <= REL * rb.mass
        assert np.allclose(info[2], rb.inertia, rtol=REL, atol=0)
        where = (p.getBasePositionAndOrientation(bid, physicsClientId=cid)[0] if j < 0 else
                 p.getLinkState(bid, j, computeForwardKinematics=1, physicsClientId=cid)[0])
        assert np.allclose(where, rb.com, rtol=REL, atol=1e-15)


def test_every_hinge_is_a_revolute_joint_about_its_axis(loaded):
    p, cid, bid, plan, _, edges = loaded
    for j, (k, _, child) in enumerate(edges):
        info = p.getJointInfo(bid, j, physicsClientId=cid)
        assert info[2] == p.JOINT_REVOLUTE and info[1].decode() == f"hinge{k}"
        local = np.array(info[13])
        assert np.allclose(plan.bodies[child].rotation @ local, plan.hinges[k].axis,
                           rtol=0, atol=1e-12)


def test_rpy_composes_back_to_the_rotation():
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        r = q * np.sign(np.linalg.det(q))
        roll, pitch, yaw = rpy(r)
        rx = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)],
                       [0, np.sin(roll), np.cos(roll)]])
        ry = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0],
                       [-np.sin(pitch), 0, np.cos(pitch)]])
        rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0],
                       [0, 0, 1]])
        assert np.allclose(rz @ ry @ rx, r, atol=1e-12)
