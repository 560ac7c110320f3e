"""The cells of free rigid bodies from a reduced-coordinate state, and the forces back.

The MuJoCo world (:mod:`morphogen.physics.mujoco_world`) holds every rigid body on a
free joint: three translational degrees of freedom (the body's origin, its centre of
mass, in the world frame) and three rotational ones (its angular velocity in its own
frame). Each step it asks for the cells' positions and velocities, and gives each
body the net force and the torque of its cells' spring forces. These are those two
loops, compiled with numba when it is importable (as :mod:`morphogen.physics.springs`),
else numpy expressions; a process takes one path for all its runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from morphogen import kernels


def _motion_loop(qvel: np.ndarray, com: np.ndarray, turn: np.ndarray, x: np.ndarray,
                 owner: np.ndarray, dof: np.ndarray,
                 v_out: np.ndarray) -> None:  # pragma: no cover - compiled
    for c in range(x.shape[0]):
        b = owner[c]
        a = dof[b]
        wx, wy, wz = qvel[a + 3], qvel[a + 4], qvel[a + 5]
        sx = turn[b, 0] * wx + turn[b, 1] * wy + turn[b, 2] * wz
        sy = turn[b, 3] * wx + turn[b, 4] * wy + turn[b, 5] * wz
        sz = turn[b, 6] * wx + turn[b, 7] * wy + turn[b, 8] * wz
        rx = x[c, 0] - com[b, 0]
        ry = x[c, 1] - com[b, 1]
        rz = x[c, 2] - com[b, 2]
        v_out[c, 0] = qvel[a] + sy * rz - sz * ry
        v_out[c, 1] = qvel[a + 1] + sz * rx - sx * rz
        v_out[c, 2] = qvel[a + 2] + sx * ry - sy * rx


def _motion_numpy(qvel: np.ndarray, com: np.ndarray, turn: np.ndarray, x: np.ndarray,
                  owner: np.ndarray, dof: np.ndarray, v_out: np.ndarray) -> None:
    lin = qvel[dof[:, None] + np.arange(3)]
    spin = np.einsum("bij,bj->bi", turn.reshape(-1, 3, 3), qvel[dof[:, None] + np.arange(3, 6)])
    v_out[:] = lin[owner] + np.cross(spin[owner], x - com[owner])


def _wrench_loop(x: np.ndarray, force: np.ndarray, owner: np.ndarray, com: np.ndarray,
                 turn: np.ndarray, dof: np.ndarray,
                 qfrc: np.ndarray) -> None:  # pragma: no cover - compiled
    nb = com.shape[0]
    f = np.zeros((nb, 3))
    t = np.zeros((nb, 3))
    for c in range(x.shape[0]):
        b = owner[c]
        rx = x[c, 0] - com[b, 0]
        ry = x[c, 1] - com[b, 1]
        rz = x[c, 2] - com[b, 2]
        fx, fy, fz = force[c, 0], force[c, 1], force[c, 2]
        f[b, 0] += fx
        f[b, 1] += fy
        f[b, 2] += fz
        t[b, 0] += ry * fz - rz * fy
        t[b, 1] += rz * fx - rx * fz
        t[b, 2] += rx * fy - ry * fx
    for b in range(nb):
        a = dof[b]
        qfrc[a] = f[b, 0]
        qfrc[a + 1] = f[b, 1]
        qfrc[a + 2] = f[b, 2]
        for k in range(3):  # the torque in the body's frame: turnᵀ · t
            qfrc[a + 3 + k] = (turn[b, k] * t[b, 0] + turn[b, 3 + k] * t[b, 1]
                               + turn[b, 6 + k] * t[b, 2])


def _wrench_numpy(x: np.ndarray, force: np.ndarray, owner: np.ndarray, com: np.ndarray,
                  turn: np.ndarray, dof: np.ndarray, qfrc: np.ndarray) -> None:
    nb = len(com)
    torque = np.cross(x - com[owner], force)
    f = np.stack([np.bincount(owner, force[:, k], nb) for k in range(3)], axis=1)
    t = np.stack([np.bincount(owner, torque[:, k], nb) for k in range(3)], axis=1)
    qfrc[dof[:, None] + np.arange(3)] = f
    qfrc[dof[:, None] + np.arange(3, 6)] = np.einsum("bji,bj->bi", turn.reshape(-1, 3, 3), t)


_chosen: tuple[Callable[..., None], ...] | None = None


def _kernels() -> tuple[Callable[..., None], ...]:
    global _chosen
    if _chosen is None:
        chosen: Any = (_motion_numpy, _wrench_numpy)
        if not kernels.disabled_by_env():
            try:
                from numba import njit
            except Exception:  # not installed, or an installation numba refuses
                pass
            else:
                chosen = tuple(njit(cache=True, nogil=True)(fn)
                               for fn in (_motion_loop, _wrench_loop))
        _chosen = chosen
    return _chosen


def cell_velocities(qvel: np.ndarray, com: np.ndarray, turn: np.ndarray, x: np.ndarray,
                    owner: np.ndarray, dof: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Velocities of the cells (m/s), written into ``out`` (M, 3) and returned.

    Args:
        qvel: (nv,) MuJoCo's generalized velocities.
        com: (B, 3) each rigid body's centre of mass (its free joint's origin), m.
        turn: (B, 9) its rotation matrix, row-major (its frame to the world's).
        x: (M, 3) the cells' positions, m.
        owner: (M,) int64 rigid body of each cell.
        dof: (B,) int64 first degree of freedom of each body's free joint.
    """
    _kernels()[0](qvel, com, turn, x, owner, dof, out)
    return out


def apply_forces(x: np.ndarray, force: np.ndarray, owner: np.ndarray, com: np.ndarray,
                 turn: np.ndarray, dof: np.ndarray, qfrc: np.ndarray) -> None:
    """Set ``qfrc`` (nv,) at each body's free joint to the net force (N, world frame)
    and torque about its centre of mass (N·m, the body's frame) of the cell forces
    ``force`` (M, 3) at ``x`` (M, 3); the arguments as in :func:`cell_velocities`."""
    _kernels()[1](x, force, owner, com, turn, dof, qfrc)
