"""Which cells of a compound rigid body carry its collision spheres (no backend here).

PyBullet builds a compound body's shape from at most :data:`MAX_COMPOUND_CHILDREN`
spheres; the MuJoCo world can keep the same ones (``physics.mujoco.collision_spheres:
pybullet``) to compare the two simulators on the same contacts.
"""

from __future__ import annotations

import numpy as np

#: PyBullet (3.2.x) keeps at most this many children of a compound collision shape made
#: by ``createCollisionShapeArray`` and silently drops the rest (a leg of 26 bone cells
#: kept only 16 spheres and its foot sank through the floor).
MAX_COMPOUND_CHILDREN = 16


def collision_cells(local: np.ndarray, limit: int = MAX_COMPOUND_CHILDREN) -> np.ndarray:
    """Indices of at most ``limit`` of the (n, 3) cell centres ``local`` that carry the
    collision spheres of a compound body: all of them when they fit, else a farthest-
    point sample (deterministic, from the first cell farthest from the centre), so the
    ends of a rod and the rim of a plate always collide. All cells keep their mass."""
    n = len(local)
    if n <= limit:
        return np.arange(n)
    centre = local.mean(axis=0)
    first = int(np.argmax(np.einsum("ij,ij->i", local - centre, local - centre)))
    chosen = [first]
    dist = np.linalg.norm(local - local[first], axis=1)
    for _ in range(limit - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(local - local[nxt], axis=1))
    return np.sort(np.array(chosen))

