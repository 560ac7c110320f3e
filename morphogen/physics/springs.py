"""Spring forces of the elastic links, the net force and torque on a bone body, and
the bone bodies' poses and rotations.

The hot loops of a physics step. They are compiled with numba when it is
importable (a few seconds once, then cached in ``__pycache__``), else they run
as numpy expressions; a process takes one path for all its runs, so results
are bit-reproducible. With the environment variable ``MORPHOGEN_NUMBA=0`` the
numpy path is used.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from morphogen import kernels, ordered


def _forces_loop(x: np.ndarray, v: np.ndarray, springs: np.ndarray, rest: np.ndarray,
                 stiffness: np.ndarray, damping: np.ndarray,
                 out: np.ndarray) -> None:  # pragma: no cover - compiled
    # three passes: the ends' differences gathered into columns, the arithmetic on
    # the columns (which the compiler vectorises: the same operations, the same
    # bits), then each spring's force added to its ends in spring order
    n = springs.shape[0]
    work = np.empty((6, n))
    dx, dy, dz, wx, wy, wz = work[0], work[1], work[2], work[3], work[4], work[5]
    for e in range(n):
        a = springs[e, 0]
        b = springs[e, 1]
        dx[e] = x[b, 0] - x[a, 0]
        dy[e] = x[b, 1] - x[a, 1]
        dz[e] = x[b, 2] - x[a, 2]
        wx[e] = v[b, 0] - v[a, 0]
        wy[e] = v[b, 1] - v[a, 1]
        wz[e] = v[b, 2] - v[a, 2]
    for e in range(n):
        length = np.sqrt(dx[e] * dx[e] + dy[e] * dy[e] + dz[e] * dz[e])
        inv = 1.0 / max(length, 1e-12)
        ux = dx[e] * inv
        uy = dy[e] * inv
        uz = dz[e] * inv
        vrel = wx[e] * ux + wy[e] * uy + wz[e] * uz
        f = stiffness[e] * (length - rest[e]) + damping[e] * vrel
        dx[e] = f * ux
        dy[e] = f * uy
        dz[e] = f * uz
    out[:] = 0.0
    for e in range(n):
        a = springs[e, 0]
        b = springs[e, 1]
        out[a, 0] += dx[e]
        out[a, 1] += dy[e]
        out[a, 2] += dz[e]
        out[b, 0] -= dx[e]
        out[b, 1] -= dy[e]
        out[b, 2] -= dz[e]


def _wrench_loop(x: np.ndarray, force: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                 com: np.ndarray, f_out: np.ndarray,
                 t_out: np.ndarray) -> None:  # pragma: no cover - compiled
    f_out[:] = 0.0
    t_out[:] = 0.0
    for i in range(cells.shape[0]):
        c = cells[i]
        o = owner[i]
        rx = x[c, 0] - com[o, 0]
        ry = x[c, 1] - com[o, 1]
        rz = x[c, 2] - com[o, 2]
        fx, fy, fz = force[c, 0], force[c, 1], force[c, 2]
        f_out[o, 0] += fx
        f_out[o, 1] += fy
        f_out[o, 2] += fz
        t_out[o, 0] += ry * fz - rz * fy
        t_out[o, 1] += rz * fx - rx * fz
        t_out[o, 2] += rx * fy - ry * fx


def _predict_loop(x: np.ndarray, v: np.ndarray, force: np.ndarray, cells: np.ndarray,
                  inv_mass: np.ndarray, damp: float, gravity: np.ndarray, h: float,
                  margin: float, lo: np.ndarray, hi: np.ndarray, new: np.ndarray,
                  vel: np.ndarray, near: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(cells.shape[0]):
        c = cells[i]
        speed2 = 0.0
        for k in range(3):
            vk = v[c, k] * damp + (force[c, k] + gravity[k] * (1.0 / inv_mass[i])) * inv_mass[i] * h
            vel[c, k] = vk
            new[c, k] = x[c, k] + h * vk
            speed2 += vk * vk
        reach = margin + 2.0 * h * np.sqrt(speed2)
        hit = new[c, 2] < reach
        for b in range(lo.shape[0]):
            if hit:
                break
            inside = True
            for k in range(3):
                if not (lo[b, k] - reach < new[c, k] < hi[b, k] + reach):
                    inside = False
            hit = inside
        near[i] = hit


def _poses_loop(states: np.ndarray, local: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                x: np.ndarray, h: float, new: np.ndarray,
                vel: np.ndarray) -> None:  # pragma: no cover - compiled
    for o in range(states.shape[0]):
        qx, qy, qz, qw = states[o, 3], states[o, 4], states[o, 5], states[o, 6]
        states[o, 7] = 1 - 2 * (qy * qy + qz * qz)
        states[o, 8] = 2 * (qx * qy - qz * qw)
        states[o, 9] = 2 * (qx * qz + qy * qw)
        states[o, 10] = 2 * (qx * qy + qz * qw)
        states[o, 11] = 1 - 2 * (qx * qx + qz * qz)
        states[o, 12] = 2 * (qy * qz - qx * qw)
        states[o, 13] = 2 * (qx * qz - qy * qw)
        states[o, 14] = 2 * (qy * qz + qx * qw)
        states[o, 15] = 1 - 2 * (qx * qx + qy * qy)
    for i in range(cells.shape[0]):
        c = cells[i]
        o = owner[i]
        lx, ly, lz = local[c, 0], local[c, 1], local[c, 2]
        for k in range(3):
            r = 7 + 3 * k
            # the terms added in the order of numpy's einsum for a 3-term contraction
            turned = (states[o, r] * lx + states[o, r + 2] * lz) + states[o, r + 1] * ly
            new[c, k] = states[o, k] + turned
            vel[c, k] = (new[c, k] - x[c, k]) / h


def _needs_loop(near: np.ndarray, near_before: np.ndarray, always: np.ndarray,
                in_world: np.ndarray, need: np.ndarray) -> bool:  # pragma: no cover - compiled
    changed = False
    for i in range(need.shape[0]):
        need[i] = near[i] or near_before[i] or always[i]
        if need[i] != in_world[i]:
            changed = True
    return changed


def _needs_numpy(near: np.ndarray, near_before: np.ndarray, always: np.ndarray,
                 in_world: np.ndarray, need: np.ndarray) -> bool:
    np.logical_or(near, near_before, out=need)
    np.logical_or(need, always, out=need)
    return bool((need ^ in_world).any())


def _turns_loop(states: np.ndarray, rows: np.ndarray,
                out: np.ndarray) -> None:  # pragma: no cover - compiled
    for k in range(rows.shape[0]):
        o = rows[k]
        x, y, z, w = states[o, 3], states[o, 4], states[o, 5], states[o, 6]
        s = 2.0 / (x * x + y * y + z * z + w * w)
        xs, ys, zs = x * s, y * s, z * s
        wx, wy, wz = w * xs, w * ys, w * zs
        xx, xy, xz = x * xs, x * ys, x * zs
        yy, yz, zz = y * ys, y * zs, z * zs
        out[k, 0, 0] = 1.0 - (yy + zz)
        out[k, 0, 1] = xy - wz
        out[k, 0, 2] = xz + wy
        out[k, 1, 0] = xy + wz
        out[k, 1, 1] = 1.0 - (xx + zz)
        out[k, 1, 2] = yz - wx
        out[k, 2, 0] = xz - wy
        out[k, 2, 1] = yz + wx
        out[k, 2, 2] = 1.0 - (xx + yy)


def _turns_numpy(states: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    q = states[rows, 3:7]
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    s = 2.0 / (x * x + y * y + z * z + w * w)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    out[:] = np.stack([1.0 - (yy + zz), xy - wz, xz + wy,
                       xy + wz, 1.0 - (xx + zz), yz - wx,
                       xz - wy, yz + wx, 1.0 - (xx + yy)], axis=1).reshape(-1, 3, 3)


def _strain_loop(x: np.ndarray, pairs: np.ndarray,
                 rest: np.ndarray) -> float:  # pragma: no cover - compiled
    worst = -np.inf
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        dx, dy, dz = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
        strain = abs(np.sqrt((dx * dx + dy * dy) + dz * dz) / rest[k] - 1.0)
        if strain != strain:
            return strain
        if strain > worst:
            worst = strain
    return worst


def _strain_numpy(x: np.ndarray, pairs: np.ndarray, rest: np.ndarray) -> float:
    length = np.sqrt(ordered.squared_norms(x[pairs[:, 1]] - x[pairs[:, 0]]))
    return float(np.max(np.abs(length / rest - 1.0)))


def _poses_numpy(states: np.ndarray, local: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                 x: np.ndarray, h: float, new: np.ndarray, vel: np.ndarray) -> None:
    q = states[:, 3:7]
    qx, qy, qz, qw = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    rot = np.empty((len(q), 3, 3))
    rot[:, 0, 0] = 1 - 2 * (qy * qy + qz * qz)
    rot[:, 0, 1] = 2 * (qx * qy - qz * qw)
    rot[:, 0, 2] = 2 * (qx * qz + qy * qw)
    rot[:, 1, 0] = 2 * (qx * qy + qz * qw)
    rot[:, 1, 1] = 1 - 2 * (qx * qx + qz * qz)
    rot[:, 1, 2] = 2 * (qy * qz - qx * qw)
    rot[:, 2, 0] = 2 * (qx * qz - qy * qw)
    rot[:, 2, 1] = 2 * (qy * qz + qx * qw)
    rot[:, 2, 2] = 1 - 2 * (qx * qx + qy * qy)
    states[:, 7:16] = rot.reshape(-1, 9)
    new[cells] = states[owner, :3] + np.einsum("nij,nj->ni", rot[owner], local[cells])
    vel[cells] = (new[cells] - x[cells]) / h


def _predict_numpy(x: np.ndarray, v: np.ndarray, force: np.ndarray, cells: np.ndarray,
                   inv_mass: np.ndarray, damp: float, gravity: np.ndarray, h: float,
                   margin: float, lo: np.ndarray, hi: np.ndarray, new: np.ndarray,
                   vel: np.ndarray, near: np.ndarray) -> None:
    im = inv_mass[:, None]
    vs = v[cells] * damp + (force[cells] + gravity * (1.0 / im)) * im * h
    xs = x[cells] + h * vs
    vel[cells] = vs
    new[cells] = xs
    reach = margin + 2.0 * h * np.sqrt(np.einsum("ij,ij->i", vs, vs))
    hit = xs[:, 2] < reach
    for b in range(len(lo)):
        hit |= np.all((xs > lo[b] - reach[:, None]) & (xs < hi[b] + reach[:, None]), axis=1)
    near[:] = hit


def _forces_numpy(x: np.ndarray, v: np.ndarray, springs: np.ndarray, rest: np.ndarray,
                  stiffness: np.ndarray, damping: np.ndarray, out: np.ndarray) -> None:
    a, b = springs[:, 0], springs[:, 1]
    d = x[b] - x[a]
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    u = d / np.maximum(length, 1e-12)[:, None]
    vrel = np.einsum("ij,ij->i", v[b] - v[a], u)
    fu = (stiffness * (length - rest) + damping * vrel)[:, None] * u
    m = len(x)
    for k in range(3):
        out[:, k] = np.bincount(a, fu[:, k], m) - np.bincount(b, fu[:, k], m)


def _wrench_numpy(x: np.ndarray, force: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                  com: np.ndarray, f_out: np.ndarray, t_out: np.ndarray) -> None:
    f = force[cells]
    torque = np.cross(x[cells] - com[owner], f)
    n = len(com)
    for k in range(3):
        f_out[:, k] = np.bincount(owner, f[:, k], n)
        t_out[:, k] = np.bincount(owner, torque[:, k], n)


_chosen: tuple[Callable[..., Any], ...] | None = None


def _kernels() -> tuple[Callable[..., Any], ...]:
    global _chosen
    if _chosen is None:
        chosen: Any = (_forces_numpy, _wrench_numpy, _predict_numpy, _poses_numpy,
                       _needs_numpy, _turns_numpy, _strain_numpy)
        if not kernels.disabled_by_env():
            try:
                from numba import njit
            except Exception:  # not installed, or an installation numba refuses
                pass
            else:
                chosen = tuple(njit(cache=True, nogil=True)(fn)
                               for fn in (_forces_loop, _wrench_loop, _predict_loop,
                                          _poses_loop, _needs_loop, _turns_loop,
                                          _strain_loop))
        _chosen = chosen
    return _chosen


def load() -> None:
    """Choose the loops and compile them (or load them from numba's cache) now."""
    kernels = _kernels()
    if kernels[0] is not _forces_numpy:
        x = np.zeros((2, 3))
        pair = np.array([[0, 1]], np.int64)
        one = np.ones(1)
        kernels[0](x, x, pair, one, one, one, np.zeros((2, 3)))
        kernels[1](x, x, np.zeros(1, np.int64), np.zeros(1, np.int64), np.zeros((1, 3)),
                   np.zeros((1, 3)), np.zeros((1, 3)))
        kernels[2](x, x, x, np.zeros(1, np.int64), one, 1.0, np.zeros(3), 1.0, 1.0,
                   np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((2, 3)), np.zeros((2, 3)),
                   np.zeros(1, bool))
        kernels[3](np.zeros((1, 16)), x, np.zeros(1, np.int64), np.zeros(1, np.int64), x,
                   1.0, np.zeros((2, 3)), np.zeros((2, 3)))
        flags = np.zeros(1, bool)
        kernels[4](flags, flags, flags, flags, np.zeros(1, bool))
        kernels[5](np.eye(1, 16, 6), np.zeros(1, np.int64), np.zeros((1, 3, 3)))
        kernels[6](x, pair, one)


def spring_forces(x: np.ndarray, v: np.ndarray, springs: np.ndarray, rest: np.ndarray,
                  stiffness: np.ndarray, damping: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Net spring force on every cell, N, written into ``out`` (M, 3) and returned.

    Args:
        x, v: (M, 3) positions (m) and velocities (m/s).
        springs: (S, 2) int64 cell pairs.
        rest, stiffness, damping: (S,) rest lengths (m), N/m, N·s/m; a spring
            pulls with stiffness·(length − rest) + damping·(relative velocity
            along it).
    """
    _kernels()[0](x, v, springs, rest, stiffness, damping, out)
    return out


def body_wrench(x: np.ndarray, force: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                com: np.ndarray, f_out: np.ndarray, t_out: np.ndarray) -> None:
    """Net force (N) and torque about the centre of mass (N·m) on each rigid body.

    Args:
        x, force: (M, 3) cell positions (m) and forces on them (N).
        cells: (K,) int64 cells of the bodies; ``owner`` (K,) their body index.
        com: (B, 3) centres of mass, m.
        f_out, t_out: (B, 3) outputs.
    """
    _kernels()[1](x, force, cells, owner, com, f_out, t_out)


def free_flight(x: np.ndarray, v: np.ndarray, force: np.ndarray, cells: np.ndarray,
                inv_mass: np.ndarray, damp: float, gravity: np.ndarray, h: float,
                margin: float, lo: np.ndarray, hi: np.ndarray, new: np.ndarray,
                vel: np.ndarray, near: np.ndarray) -> None:
    """One PyBullet step of free spheres, as PyBullet takes it (bit for bit): the
    velocity is damped, then the impulse of the forces added (v' = damp·v + (F + m·g)·h/m,
    in PyBullet's order of operations),
    then x' = x + h·v'. Also flags the spheres that could touch a world body.

    Args:
        x, v, force: (M, 3) positions (m), velocities (m/s), spring forces (N).
        cells: (n,) int64 sphere cells; ``inv_mass`` (n,) their 1/kg.
        damp: velocity factor per step; gravity: (3,) m/s²; h: step, s.
        margin: contact reach, m: a sphere whose centre comes closer than
            margin + 2·h·speed to the floor (z = 0) or to a box ``lo``/``hi``
            ((B, 3) corners, m) is flagged.
        new, vel: (M, 3) outputs, written at ``cells`` only; near: (n,) bool out.
    """
    _kernels()[2](x, v, force, cells, inv_mass, damp, gravity, h, margin, lo, hi, new,
                  vel, near)


def rigid_poses(states: np.ndarray, local: np.ndarray, cells: np.ndarray, owner: np.ndarray,
                x: np.ndarray, h: float, new: np.ndarray, vel: np.ndarray) -> None:
    """Where the cells of the rigid bodies are after a step, and their velocities.

    Args:
        states: (B, 16) each body's centre of mass (m, columns 0-2) and
            orientation quaternion (x, y, z, w; columns 3-6) as PyBullet gives
            them; columns 7-15 receive its rotation matrix, row by row.
        local: (M, 3) every cell's offset in its body's frame, m.
        cells: (K,) int64 cells of the bodies; ``owner`` (K,) their body index.
        x: (M, 3) positions before the step, m; h: the step, s.
        new, vel: (M, 3) outputs, written at ``cells`` only: the positions
            (centre + rotation · offset, m) and the finite-difference
            velocities (new − x)/h, m/s.
    """
    _kernels()[3](states, local, cells, owner, x, h, new, vel)


def sphere_needs(near: np.ndarray, near_before: np.ndarray, always: np.ndarray,
                 in_world: np.ndarray, need: np.ndarray) -> bool:
    """Which spheres PyBullet must step now, and whether that changed.

    Args:
        near, near_before: (n,) bool, the spheres that could touch a world body
            in this step and in the last one (:func:`free_flight`'s ``near``).
        always: (n,) bool, the spheres PyBullet always steps.
        in_world: (n,) bool, those in PyBullet now.
        need: (n,) bool output: ``near | near_before | always``.

    Returns:
        Whether ``need`` differs from ``in_world`` anywhere.
    """
    return bool(_kernels()[4](near, near_before, always, in_world, need))


def rotations(states: np.ndarray, rows: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The rotation matrices of some rigid bodies, bit for bit as PyBullet's
    ``getMatrixFromQuaternion`` gives them (Bullet's ``btMatrix3x3::setRotation``:
    the quaternion scaled by 2/|q|², its products, then the matrix's sums).

    Args:
        states: (B, ≥7) each body's orientation quaternion (x, y, z, w) in columns
            3-6, as :func:`rigid_poses` takes them.
        rows: (K,) int64 the bodies wanted.
        out: (K, 3, 3) output: each body's frame turned to the world's, row by row.

    Returns:
        ``out``.
    """
    _kernels()[5](states, rows, out)
    return out


def bone_strain(x: np.ndarray, pairs: np.ndarray, rest: np.ndarray) -> float:
    """The largest relative change of a link's length, max |length / rest − 1| (NaN if
    one is NaN), each length the square root of its squares added in column order.

    Args:
        x: (M, 3) positions, m. pairs: (K,) ≥ 1 int64 cell pairs; rest: (K,) their
            lengths at rest, m.
    """
    return float(_kernels()[6](x, pairs, rest))
