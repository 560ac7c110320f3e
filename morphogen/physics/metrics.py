"""Scalar summaries of a behaviour run (numpy and scipy only; the scene for its geometry)."""

from __future__ import annotations

import numpy as np

from morphogen.physics.scene import Stairs, step_edges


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


#: A body "moved" when its COM's net horizontal displacement is at least this
#: fraction of its body length ...
MOVED_FRACTION = 0.25
#: ... and at least this much, m (a body of one cell has length 0).
MOVED_MIN = 0.01


def moved(distance: float, body_length: float) -> bool:
    """Whether a net horizontal COM displacement (m) is a move, not a jiggle.

    True when ``distance >= max(MOVED_FRACTION * body_length, MOVED_MIN)``:
    a quarter of the body length (m, :func:`horizontal_extent` of the start
    cell centres), and 1 cm at least.
    """
    return bool(distance >= max(MOVED_FRACTION * body_length, MOVED_MIN))


#: The body has settled under gravity this long after the gravity ramp ends, s: the
#: quadruped (seed 0) sinks 5.5 cm on its legs from where it is set down (0.534 m),
#: as much as a step's rise, and stands at 0.479 m 0.5 s after the 0.5 s ramp
#: (0.478 m 0.5 s later).
SETTLE_S = 0.5


def settled_index(times: np.ndarray | None, gravity_ramp: float) -> int:
    """Index of the first sample at or after ``gravity_ramp + SETTLE_S``, s.

    Args:
        times: (T,) sample times, s, or None (then 0: the start sample).
        gravity_ramp: how long gravity takes to reach its full strength, s.

    Returns:
        0 to T - 1 (the last sample of a run shorter than that).
    """
    if times is None:
        return 0
    t = np.asarray(times, float)
    return min(int(np.searchsorted(t, gravity_ramp + SETTLE_S - 1e-9)), len(t) - 1)


def climb_metrics(com: np.ndarray, settled: int = 0) -> dict[str, float]:
    """Rise of the centre of mass over a run, from its settled height.

    Args:
        com: (T, 3) centre of mass, m (z up).
        settled: index of the sample whose COM height the rise is measured
            from (see :func:`settled_index`; 0: the start).

    Returns:
        ``com_settled_height``: that height, m; ``climb``: final minus settled
        COM height, m (negative when the body sags or falls); ``climb_max``:
        highest COM height from then on minus the settled one, m (>= 0; the
        robust one: a body that got up a step and fell back, or stepped off
        the top, still counts).
    """
    z = np.asarray(com, float)[:, 2]
    base = float(z[settled])
    return {"com_settled_height": base, "climb": float(z[-1] - base),
            "climb_max": float(z[settled:].max() - base)}


#: A COM over a step's tread counts as standing on it when its height above the
#: tread is at least this fraction of the settled COM height. The quadruped (seed 0,
#: stance 0.48 m, bobbing 1 cm) that walks into the first step and falls forward
#: onto it passes the tread's middle 0.38 m above it (0.79) and ends 0.25 m above
#: it; climbing, hind legs still on the floor, its COM would be about 0.45 m (0.95)
#: above the first tread.
UPRIGHT_FRACTION = 0.9


def steps_reached(com: np.ndarray, stairs: Stairs, front_x: float,
                  stance: float | None = None) -> int:
    """The highest step of the flight the centre of mass got onto, 0 to ``count``.

    Step i (1-based) counts when, at some sample within the flight's width
    (``|y| <= width / 2``), the COM's x reached the middle of the step's
    tread (its front edge plus ``run / 2``) and, with ``stance``, the COM was
    at least ``UPRIGHT_FRACTION * stance`` above the tread (``i * rise``):
    standing on it, not fallen onto it.

    Args:
        com: (T, 3) centre of mass, m (scene coordinates).
        stairs: the flight.
        front_x: x of the creature's front-most cell surface at the start, m
            (where ``relative_to: front`` measures from).
        stance: the settled COM height above the floor, m, or None (no
            height test).
    """
    com = np.asarray(com, float)
    inside = np.abs(com[:, 1]) <= stairs.width / 2
    middles = np.asarray(step_edges(stairs, front_x)) + stairs.run / 2    # (count,)
    over = inside[:, None] & (com[:, :1] >= middles[None, :])              # (T, count)
    if stance is not None:
        treads = stairs.rise * np.arange(1, stairs.count + 1)
        over &= com[:, 2:3] - treads[None, :] >= UPRIGHT_FRACTION * stance
    reached = np.flatnonzero(over.any(axis=0))
    return int(reached[-1] + 1) if len(reached) else 0


def sway(com: np.ndarray) -> float:
    """RMS horizontal distance (m) of the (T, 3) centre of mass from the straight
    line through its start and end points (from the start point itself when they
    coincide): how much a walk wobbles sideways, whichever way it heads."""
    xy = np.asarray(com, float)[:, :2] - com[0, :2]
    chord = xy[-1]
    norm = float(np.linalg.norm(chord))
    if norm == 0.0:
        return float(np.sqrt(np.mean(np.einsum("ij,ij->i", xy, xy))))
    across = (xy @ np.array([-chord[1], chord[0]])) / norm
    return float(np.sqrt(np.mean(across**2)))


def summarize(*, com: np.ndarray, footprints: np.ndarray, x_start: np.ndarray,
              ball: np.ndarray | None, stairs: Stairs | None = None, radius: float = 0.0,
              times: np.ndarray | None = None, gravity_ramp: float = 0.0,
              ) -> dict[str, float | int | bool | list[float] | None]:
    """Trajectory metrics.

    Args:
        com: (T, 3) centre of mass, m.
        footprints: (K, 3) floor contacts, m.
        x_start: (N, 3) cell centres at the start, m.
        ball: (T, 3) ball centre, m, or None.
        stairs: the scene's flight of stairs, or None (then ``steps_reached``
            is None; with it, the COM's settled height is the stance of
            :func:`steps_reached`).
        radius: cell sphere radius, m (the front-most cell surface is the
            largest start x plus it, as the stairs are placed).
        times: (T,) sample times of ``com``, s, or None (then the climb is
            measured from the start height).
        gravity_ramp: how long gravity took to reach full strength, s (the
            climb is measured from the height :data:`SETTLE_S` after that).

    Returns:
        body_length, com_start, com_end, distance (net horizontal COM
        displacement), path_length, sway (m, see :func:`sway`); straightness (distance / path
        length, 0 to 1; a float always, the paper's, even for a body that
        did not move); ``moved`` (see :func:`moved`) and
        ``straightness_valid`` (the same bool: the straightness of a body
        that did not move is that of a jiggle); com_min_height,
        com_final_height (m); ``com_settled_height``, ``climb``,
        ``climb_max`` (m, see :func:`climb_metrics`); ``steps_reached`` (see
        :func:`steps_reached`; None without stairs); footprint_area (m²);
        ball_displacement (m, or None).
    """
    steps = np.linalg.norm(np.diff(com[:, :2], axis=0), axis=1)
    path = float(steps.sum())
    distance = float(np.linalg.norm(com[-1, :2] - com[0, :2]))
    length = horizontal_extent(x_start)
    went = moved(distance, length)
    climbed = climb_metrics(com, settled_index(times, gravity_ramp))
    reached = None
    if stairs is not None:
        front_x = (float(np.max(x_start[:, 0])) if len(x_start) else 0.0) + radius
        reached = steps_reached(com, stairs, front_x, climbed["com_settled_height"])
    return {
        "body_length": length,
        "com_start": com[0].tolist(),
        "com_end": com[-1].tolist(),
        "distance": distance,
        "path_length": path,
        "sway": sway(com),
        "straightness": distance / path if path > 0 else 0.0,
        "moved": went,
        "straightness_valid": went,
        "com_min_height": float(com[:, 2].min()),
        "com_final_height": float(com[-1, 2]),
        **climbed,
        "steps_reached": reached,
        "footprint_area": hull_area(footprints[:, :2]),
        "ball_displacement": (None if ball is None
                              else float(np.linalg.norm(ball[-1, :2] - ball[0, :2]))),
    }
