"""Pictures of a behaviour run (matplotlib, Agg backend): the track and the final pose."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from morphogen.atomic import atomic_savefig
from morphogen.physics.body import TISSUE_NAMES

#: Colour of each tissue code (flesh, bone, muscle, joint, hoof).
TISSUE_COLOURS = ("#e8a87c", "#f5f5f0", "#c0392b", "#2980b9", "#2c2c2c")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def track_png(result, path: str | os.PathLike, *, title: str | None = None) -> Path:
    """The COM track on the floor plane with the footprints (as the paper's Fig. 1c).

    Top view, metres; footprints are grey dots, the track goes from green
    (start) to red (end), and the ball's track is dashed.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5), dpi=110)
    fp = result.footprints
    if len(fp):
        ax.scatter(fp[:, 0], fp[:, 1], s=3, c="0.6", alpha=0.5, label="footprints",
                   linewidths=0)
    com = result.com
    ax.scatter(com[:, 0], com[:, 1], c=result.times, cmap="RdYlGn_r", s=4, label="COM")
    ax.plot(com[[0], 0], com[[0], 1], "o", color="green", ms=7)
    ax.plot(com[[-1], 0], com[[-1], 1], "s", color="red", ms=7)
    if result.ball_track is not None:
        b = result.ball_track
        ax.plot(b[:, 0], b[:, 1], "--", color="navy", lw=1.5, label="ball")
    m = result.metrics
    ax.set_title(title or f"{m.get('scene')}: {m.get('distance', 0):.2f} m in "
                 f"{m.get('sim_seconds', 0):.1f} s, straightness {m.get('straightness', 0):.2f}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    path = Path(path)
    atomic_savefig(fig, path, bbox_inches="tight")
    plt.close(fig)
    return path


def pose_png(result, path: str | os.PathLike, *, which: str = "final",
             title: str | None = None) -> Path:
    """Side (x-z) and front (y-z) views of the cells, coloured by tissue.

    Args:
        which: "final" or "start".
    """
    plt = _pyplot()
    x = result.final_positions if which == "final" else result.start_positions
    ok = np.all(np.isfinite(x), axis=1)
    x, tissue = x[ok], result.tissue[ok]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=110,
                             gridspec_kw={"width_ratios": [2, 1]})
    for ax, (i, name) in zip(axes, ((0, "x"), (1, "y")), strict=True):
        order = np.argsort(x[:, 1 - i] if i == 0 else -x[:, 0])  # far cells drawn first
        for code, colour in enumerate(TISSUE_COLOURS):
            sel = order[tissue[order] == code]
            if len(sel):
                ax.scatter(x[sel, i], x[sel, 2], s=14, c=colour, edgecolors="0.3",
                           linewidths=0.3, label=TISSUE_NAMES[code])
        ax.axhline(0, color="k", lw=1)
        ax.set_xlabel(f"{name} (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(title or f"{which} pose ({result.metrics.get('scene')}, "
                 f"t = {result.metrics.get('sim_seconds', 0):.1f} s)")
    path = Path(path)
    atomic_savefig(fig, path, bbox_inches="tight")
    plt.close(fig)
    return path
