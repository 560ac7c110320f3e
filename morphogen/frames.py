"""The body's own frame, from the positions of its root module's sources (numpy only)."""

from __future__ import annotations

import numpy as np


def body_axes(s: np.ndarray | None, n: np.ndarray | None, f: np.ndarray | None,
              b: np.ndarray | None) -> np.ndarray | None:
    """(3, 3) rotation whose columns are the body's axes: ahead (B → F, made
    perpendicular to up), side (up × ahead) and up (S → N), from the (3,)
    positions of the root module's S, N, F and B sources; None when a source is
    missing or the axes are degenerate. ``x @ axes`` turns points into the frame."""
    if s is None or n is None or f is None or b is None:
        return None
    up = n - s
    if np.linalg.norm(up) == 0:
        return None
    up = up / np.linalg.norm(up)
    ahead = f - b
    ahead = ahead - (ahead @ up) * up
    if np.linalg.norm(ahead) == 0:
        return None
    ahead = ahead / np.linalg.norm(ahead)
    return np.stack([ahead, np.cross(up, ahead), up], axis=1)
