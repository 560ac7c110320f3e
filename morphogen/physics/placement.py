"""How a born body is laid on the floor: on a stable face of its convex hull.

A grown creature's limbs point where development sent them, so the lowest
cell of the upright body is rarely one of several feet: set down that way a
body would start by toppling. Instead it is set down at rest on a *stable
face* of the convex hull of its cells: a face under which the centre of mass
projects inside the face (a rigid body resting on that face does not tip).
Of those, the face whose outward normal is closest to straight down (−z of
the upright frame) is chosen, and the body is turned about the vertical so
that its forward direction (+x) stays as close to +x as it can.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit vector ``a`` to unit vector ``b`` (shortest arc)."""
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


@dataclass(frozen=True)
class RestFace:
    """The hull face a body is set down on.

    Attributes:
        rotation: (3, 3) R; ``x @ R.T`` rests on the face (see :func:`rest_face`).
        vertices: (3,) indices of the face's corners among the points, or (0,)
            when no stable face was found (``rotation`` is then the identity).
        tilt_deg: angle between the face's outward normal and −z of the
            points' own frame, degrees: 0 for a body resting on its own
            underside, 90 for one lying on its side.
    """

    rotation: np.ndarray
    vertices: np.ndarray
    tilt_deg: float

    @property
    def found(self) -> bool:
        """Whether a stable face exists (else the body is set down as it is)."""
        return len(self.vertices) == 3


def stable_rotation(x: np.ndarray, prefer: str = "upright") -> np.ndarray:
    """(3, 3) rotation R that sets the (N, 3) points ``x`` on a stable face.

    The rotation of :func:`rest_face`.
    """
    return rest_face(x, prefer).rotation


def rest_face(x: np.ndarray, prefer: str = "upright") -> RestFace:
    """The stable hull face the (N, 3) points ``x`` rest on, and the turn onto it.

    ``x @ R.T`` rests on the chosen face (outward normal −z), with the old +x
    turned as close to +x as possible. ``prefer``: "upright" takes the stable
    face whose normal is closest to −z, "tall" the one farthest from the
    centre of mass (the tallest stance). No face (identity rotation, tilt 0)
    when there is no hull (fewer than 4 points, or all in a plane) or no
    stable face.
    """
    from scipy.spatial import ConvexHull, QhullError

    none = RestFace(np.eye(3), np.zeros(0, np.int64), 0.0)
    if len(x) < 4:
        return none
    try:
        hull = ConvexHull(x)
    except QhullError:
        return none
    com = x.mean(axis=0)
    best, best_score, corners = None, -np.inf, None
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        n = eq[:3]  # outward unit normal
        tri = x[simplex]
        p = com - ((com - tri[0]) @ n) * n  # COM projected onto the face plane
        # inside the triangle (barycentric, with a small margin)
        v0, v1, v2 = tri[1] - tri[0], tri[2] - tri[0], p - tri[0]
        d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
        d20, d21 = v2 @ v0, v2 @ v1
        den = d00 * d11 - d01 * d01
        if den <= 0:
            continue
        b1 = (d11 * d20 - d01 * d21) / den
        b2 = (d00 * d21 - d01 * d20) / den
        if min(b1, b2, 1 - b1 - b2) < 0.02:
            continue
        score = -n[2] if prefer == "upright" else float((tri[0] - com) @ n)
        if score > best_score:
            best, best_score, corners = n, score, simplex
    if best is None or corners is None:
        return none
    r = _rotation_between(best, np.array([0.0, 0.0, -1.0]))
    ahead = r @ np.array([1.0, 0.0, 0.0])
    yaw = -np.arctan2(ahead[1], ahead[0]) if np.hypot(ahead[0], ahead[1]) > 1e-9 else 0.0
    cz, sz = np.cos(yaw), np.sin(yaw)
    turn = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    tilt = float(np.degrees(np.arccos(np.clip(-best[2], -1.0, 1.0))))
    return RestFace(turn @ r, np.asarray(corners, dtype=np.int64), tilt)
