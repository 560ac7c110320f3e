"""The cells of free rigid bodies from their state, and their forces back (no mujoco)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphogen.physics import rigid_state


def _bodies(rng: np.random.Generator, nbody: int = 5, ncell: int = 23):
    """A MuJoCo-like state: the world body 0, then ``nbody`` free bodies; sites at
    cells rigid with their bodies."""
    turn = Rotation.random(nbody, random_state=1).as_matrix()
    com = rng.normal(size=(nbody, 3))
    owner = np.sort(rng.integers(0, nbody, ncell)).astype(np.int64)
    local = rng.normal(size=(ncell, 3)) * 0.1
    site_xpos = com[owner] + np.einsum("cij,cj->ci", turn[owner], local)
    xpos = np.vstack([np.zeros(3), com])
    xmat = np.vstack([np.eye(3).ravel(), turn.reshape(nbody, 9)])
    bodies = np.arange(1, nbody + 1, dtype=np.int64)
    dof = (6 * np.arange(nbody)).astype(np.int64)
    qvel = rng.normal(size=6 * nbody)
    site = rng.permutation(ncell).astype(np.int64)
    site_xpos = site_xpos[np.argsort(site)]  # cell c's site is site[c]
    return site_xpos, xpos, xmat, qvel, site, bodies, owner, dof, turn, com


def _read(kernel, args, ncell, nbody):
    out = (np.zeros((ncell, 3)), np.zeros((ncell, 3)), np.zeros((nbody, 3)),
           np.zeros((nbody, 9)))
    kernel(*args[:8], *out)
    return out


def test_a_cell_moves_with_the_rigid_motion_of_its_body():
    rng = np.random.default_rng(0)
    args = _bodies(rng)
    site_xpos, _, _, qvel, site, _, owner, _, turn, com = args
    x, v, com_out, turn_out = _read(rigid_state.read_cells, args, len(site), len(com))
    assert np.array_equal(x, site_xpos[site]) and np.array_equal(com_out, com)
    assert np.array_equal(turn_out, turn.reshape(-1, 9))
    spin_world = np.einsum("bij,bj->bi", turn, qvel.reshape(-1, 6)[:, 3:])
    h = 1e-7  # the positions a short time on, moved rigidly
    step = Rotation.from_rotvec(spin_world[owner] * h)
    later = com[owner] + qvel.reshape(-1, 6)[owner, :3] * h + step.apply(x - com[owner])
    assert np.allclose((later - x) / h, v, atol=1e-6)


def test_the_compiled_and_the_numpy_loops_agree():
    pytest.importorskip("numba")
    from numba import njit

    rng = np.random.default_rng(3)
    args = _bodies(rng)
    ncell, nbody = len(args[4]), len(args[9])
    compiled = _read(njit(rigid_state._motion_loop), args, ncell, nbody)
    plain = _read(rigid_state._motion_numpy, args, ncell, nbody)
    for a, b in zip(compiled, plain, strict=True):
        assert np.allclose(a, b, rtol=0, atol=1e-13)
    turn, dof = plain[3], args[7]
    net, torque = rng.normal(size=(nbody, 3)), rng.normal(size=(nbody, 3))
    got = [np.full(6 * nbody, np.nan), np.full(6 * nbody, np.nan)]
    njit(rigid_state._free_joint_loop)(net, torque, turn, dof, got[0])
    rigid_state._free_joint_numpy(net, torque, turn, dof, got[1])
    assert np.array_equal(got[0], got[1])


def test_the_forces_on_a_body_are_its_cells_net_force_and_torque_in_its_frame():
    rng = np.random.default_rng(1)
    args = _bodies(rng)
    ncell, nbody = len(args[4]), len(args[9])
    x, _, com, turn = _read(rigid_state.read_cells, args, ncell, nbody)
    owner, dof = args[6], args[7]
    force = rng.normal(size=(ncell, 3))
    qfrc = np.full(6 * nbody, np.nan)
    rigid_state.apply_forces(x, force, np.arange(ncell), owner, com, turn, dof, qfrc)
    for b in range(nbody):
        mine = owner == b
        net = force[mine].sum(axis=0)
        torque = np.cross(x[mine] - com[b], force[mine]).sum(axis=0)
        assert np.allclose(qfrc[6 * b:6 * b + 3], net, atol=1e-12)
        assert np.allclose(qfrc[6 * b + 3:6 * b + 6], turn[b].reshape(3, 3).T @ torque,
                           atol=1e-12)
