"""Scalar summaries of a behaviour run (numpy and scipy only)."""

from __future__ import annotations

import numpy as np


def hull_area(points: np.ndarray) -> float:
    """Area (m²) of the 2D convex hull of (K, 2) points; 0 if fewer than 3 or collinear."""
    pts = np.unique(np.asarray(points, float).reshape(-1, 2), axis=0)
    if len(pts) < 3:
        return 0.0
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(pts).volume)
    except QhullError:
        return 0.0


def horizontal_extent(x: np.ndarray) -> float:
    """Largest horizontal distance (m) between two of the (N, 3) points."""
    pts = np.unique(x[:, :2], axis=0)
    if len(pts) < 2:
        return 0.0
    if len(pts) >= 3:
        from scipy.spatial import ConvexHull, QhullError

        try:
            pts = pts[ConvexHull(pts).vertices]
        except QhullError:
            pass
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt((d * d).sum(-1)).max())


def summarize(*, com: np.ndarray, footprints: np.ndarray, x_start: np.ndarray,
              ball: np.ndarray | None) -> dict[str, float | list[float] | None]:
    """Trajectory metrics.

    Args:
        com: (T, 3) centre of mass, m.
        footprints: (K, 3) floor contacts, m.
        x_start: (N, 3) cell centres at the start, m.
        ball: (T, 3) ball centre, m, or None.
    """
    steps = np.linalg.norm(np.diff(com[:, :2], axis=0), axis=1)
    path = float(steps.sum())
    distance = float(np.linalg.norm(com[-1, :2] - com[0, :2]))
    return {
        "body_length": horizontal_extent(x_start),
        "com_start": com[0].tolist(),
        "com_end": com[-1].tolist(),
        "distance": distance,
        "path_length": path,
        "straightness": distance / path if path > 0 else 0.0,
        "com_min_height": float(com[:, 2].min()),
        "com_final_height": float(com[-1, 2]),
        "footprint_area": hull_area(footprints[:, :2]),
        "ball_displacement": (None if ball is None
                              else float(np.linalg.norm(ball[-1, :2] - ball[0, :2]))),
    }
