"""The cells of free rigid bodies from a reduced-coordinate state, and the forces back.

The MuJoCo world (:mod:`morphogen.physics.mujoco_world`) holds every rigid body on a
free joint: three translational degrees of freedom (the body's origin, its centre of
mass, in the world frame) and three rotational ones (its angular velocity in its own
frame). Each step it asks for the cells' positions and velocities, and gives each
body the net force and the torque of its cells' spring forces (the sums of
:func:`~morphogen.physics.springs.body_wrench`), the torque turned into the body's
frame. The loops are compiled with numba when it is importable (as
:mod:`morphogen.physics.springs`), else numpy expressions; a process takes one path
for all its runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from morphogen import kernels
from morphogen.physics.springs import body_wrench


def _motion_loop(site_xpos: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
                 qvel: np.ndarray, site: np.ndarray, bodies: np.ndarray, owner: np.ndarray,
                 dof: np.ndarray, x_out: np.ndarray, v_out: np.ndarray, com_out: np.ndarray,
                 turn_out: np.ndarray) -> None:  # pragma: no cover - compiled
    for b in range(bodies.shape[0]):
        i = bodies[b]
        for k in range(3):
            com_out[b, k] = xpos[i, k]
        for k in range(9):
            turn_out[b, k] = xmat[i, k]
    for c in range(site.shape[0]):
        b = owner[c]
        a = dof[b]
        for k in range(3):
            x_out[c, k] = site_xpos[site[c], k]
        wx, wy, wz = qvel[a + 3], qvel[a + 4], qvel[a + 5]
        sx = turn_out[b, 0] * wx + turn_out[b, 1] * wy + turn_out[b, 2] * wz
        sy = turn_out[b, 3] * wx + turn_out[b, 4] * wy + turn_out[b, 5] * wz
        sz = turn_out[b, 6] * wx + turn_out[b, 7] * wy + turn_out[b, 8] * wz
        rx = x_out[c, 0] - com_out[b, 0]
        ry = x_out[c, 1] - com_out[b, 1]
        rz = x_out[c, 2] - com_out[b, 2]
        v_out[c, 0] = qvel[a] + sy * rz - sz * ry
        v_out[c, 1] = qvel[a + 1] + sz * rx - sx * rz
        v_out[c, 2] = qvel[a + 2] + sx * ry - sy * rx


def _motion_numpy(site_xpos: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
                  qvel: np.ndarray, site: np.ndarray, bodies: np.ndarray, owner: np.ndarray,
                  dof: np.ndarray, x_out: np.ndarray, v_out: np.ndarray, com_out: np.ndarray,
                  turn_out: np.ndarray) -> None:
    com_out[:] = xpos[bodies]
    turn_out[:] = xmat[bodies]
    x_out[:] = site_xpos[site]
    lin = qvel[dof[:, None] + np.arange(3)]
    spin = np.einsum("bij,bj->bi", turn_out.reshape(-1, 3, 3),
                     qvel[dof[:, None] + np.arange(3, 6)])
    v_out[:] = lin[owner] + np.cross(spin[owner], x_out - com_out[owner])


def _free_joint_loop(net: np.ndarray, torque: np.ndarray, turn: np.ndarray, dof: np.ndarray,
                     qfrc: np.ndarray) -> None:  # pragma: no cover - compiled
    for b in range(net.shape[0]):
        a = dof[b]
        for k in range(3):
            qfrc[a + k] = net[b, k]
        for k in range(3):  # the torque in the body's frame: turnᵀ · torque
            qfrc[a + 3 + k] = ((turn[b, k] * torque[b, 0] + turn[b, 3 + k] * torque[b, 1])
                               + turn[b, 6 + k] * torque[b, 2])


def _free_joint_numpy(net: np.ndarray, torque: np.ndarray, turn: np.ndarray, dof: np.ndarray,
                      qfrc: np.ndarray) -> None:
    qfrc[dof[:, None] + np.arange(3)] = net
    rows = turn.reshape(-1, 3, 3)
    qfrc[dof[:, None] + np.arange(3, 6)] = ((rows[:, 0] * torque[:, :1]
                                             + rows[:, 1] * torque[:, 1:2])
                                            + rows[:, 2] * torque[:, 2:])


_chosen: tuple[Callable[..., None], ...] | None = None


def _kernels() -> tuple[Callable[..., None], ...]:
    global _chosen
    if _chosen is None:
        chosen: Any = (_motion_numpy, _free_joint_numpy)
        if not kernels.disabled_by_env():
            try:
                from numba import njit
            except Exception:  # not installed, or an installation numba refuses
                pass
            else:
                chosen = tuple(njit(cache=True, nogil=True)(fn)
                               for fn in (_motion_loop, _free_joint_loop))
        _chosen = chosen
    return _chosen


def read_cells(site_xpos: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
               qvel: np.ndarray, site: np.ndarray, bodies: np.ndarray, owner: np.ndarray,
               dof: np.ndarray, x_out: np.ndarray, v_out: np.ndarray, com_out: np.ndarray,
               turn_out: np.ndarray) -> None:
    """The cells' positions (m) and velocities (m/s) and their bodies' poses, from
    MuJoCo's kinematics and velocities.

    Args:
        site_xpos, xpos, xmat, qvel: MjData's arrays ((nsite, 3), (nbody, 3),
            (nbody, 9), (nv,)).
        site: (M,) int64 the site of each cell; ``bodies``: (B,) int64 MuJoCo's body
            of each rigid body; ``owner``: (M,) int64 the rigid body of each cell;
            ``dof``: (B,) int64 the first degree of freedom of each body's free joint
            (its linear velocity is the world's, its angular one the body's own).
        x_out, v_out: (M, 3) outputs; ``com_out``: (B, 3) each body's centre of mass
            (its free joint's origin); ``turn_out``: (B, 9) its rotation, row-major.
    """
    _kernels()[0](site_xpos, xpos, xmat, qvel, site, bodies, owner, dof, x_out, v_out,
                  com_out, turn_out)


def apply_forces(x: np.ndarray, force: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                 com: np.ndarray, turn: np.ndarray, dof: np.ndarray, qfrc: np.ndarray) -> None:
    """Set ``qfrc`` (nv,) at each body's free joint to the net force (N, world frame)
    and torque about its centre of mass (N·m, the body's frame) of the cell forces
    ``force`` (M, 3) at ``x`` (M, 3); ``cells`` (M,) int64 is ``arange(M)``; ``com``
    (B, 3), ``turn`` (B, 9), ``owner`` and ``dof`` as :func:`read_cells` gives and
    takes them. The sums are :func:`morphogen.physics.springs.body_wrench`'s."""
    net = np.empty_like(com)
    torque = np.empty_like(com)
    body_wrench(x, force, cells, owner, com, net, torque)
    _kernels()[1](net, torque, turn, dof, qfrc)
