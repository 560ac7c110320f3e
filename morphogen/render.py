"""Pictures of embryos (matplotlib, imported only when a picture is asked for)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from morphogen.atomic import atomic_savefig
from morphogen.errors import MorphogenError

TISSUE_NAMES = ("flesh", "bone", "muscle", "joint", "hoof")
#: RGBA per tissue code, as in the paper's Fig. 4e: flesh red, bone white, muscle pink.
TISSUE_COLORS = ((0.80, 0.25, 0.20, 0.45), (0.95, 0.95, 0.92, 1.0), (1.0, 0.45, 0.75, 0.9),
                 (0.20, 0.45, 0.95, 1.0), (0.25, 0.20, 0.15, 1.0))


def gradient_key(embryo: Any, name: str) -> str:
    """Resolve ``--color-by`` names: ``W``, ``g_W``, ``limb.S`` or ``limb.g_S``."""
    if name in embryo.gradients:
        return name
    head, _, last = name.rpartition(".")
    if last.startswith("g_"):
        candidate = f"{head}.{last[2:]}" if head else last[2:]
        if candidate in embryo.gradients:
            return candidate
    known = ", ".join(sorted(embryo.gradients)) or "none"
    raise MorphogenError(f"--color-by {name!r}: no such gradient (gradients: {known})")


def body_frame(embryo: Any) -> np.ndarray:
    """(N, dim) positions turned into the embryo's own frame, when it has one.

    With the root module's sources W, E, N, S present, x runs from W to E and
    the last axis from S to N (so a creature's S side, its legs, is drawn
    down); otherwise positions are returned centred as they are.
    """
    x = embryo.positions - embryo.positions.mean(axis=0)
    cols = embryo.columns
    if not all(f"source:{a}" in cols and cols[f"source:{a}"].any() for a in "WENS"):
        return x

    def at(a: str) -> np.ndarray:
        return embryo.positions[np.flatnonzero(cols[f"source:{a}"])[0]]

    east = at("E") - at("W")
    north = at("N") - at("S")
    if np.linalg.norm(east) == 0:
        return x
    east /= np.linalg.norm(east)
    north -= (north @ east) * east
    if np.linalg.norm(north) == 0:
        return x
    north /= np.linalg.norm(north)
    if embryo.dim == 2:
        return x @ np.stack([east, north], axis=1)
    return x @ np.stack([east, np.cross(north, east), north], axis=1)


def render_png(embryo: Any, path: str | Path, *, color_by: str = "type",
               title: str | None = None, size: float = 6.0,
               tissue: np.ndarray | None = None) -> Path:
    """Write a picture of the embryo.

    Args:
        embryo: a :class:`morphogen.embryo.Embryo`.
        path: PNG file to write.
        color_by: ``"type"`` (cell types, one colour each), ``"module"``,
            ``"tissue"`` (flesh, bone, muscle, joint, hoof: needs ``tissue``),
            or a gradient name (cells coloured by counter; −1 grey).
        title: figure title; default: genome name, cells, colouring.
        size: figure size in inches.
        tissue: (N,) int8 tissue codes of the cells, for ``color_by="tissue"``:
            the compiled body's (``morphogen.physics.compile_tissues(embryo).tissue``).

    Returns:
        The path written.
    """
    import matplotlib
    from matplotlib.figure import Figure  # not pyplot: a notebook's backend stays its own

    x = body_frame(embryo)
    fig = Figure(figsize=(size, size), dpi=110)
    ax = fig.add_subplot(projection="3d" if embryo.dim == 3 else None)
    if color_by in ("type", "module"):
        codes = embryo.cell_type if color_by == "type" else embryo.module
        names = embryo.type_names if color_by == "type" else embryo.module_names
        cmap = matplotlib.colormaps["tab20" if len(names) <= 20 else "gist_ncar"]
        colors = cmap(codes / max(len(names) - 1, 1)) if len(names) > 20 else cmap(codes % 20)
        label = f"{len(np.unique(codes))} {color_by}s"
    elif color_by == "tissue":
        if tissue is None:
            raise MorphogenError("--color-by tissue: the embryo has no tissues (the "
                                 "genome's body section names no module)")
        colors = np.array(TISSUE_COLORS)[tissue]
        counts = np.bincount(tissue, minlength=len(TISSUE_COLORS))
        label = ", ".join(f"{n} {name}" for name, n in zip(TISSUE_NAMES, counts, strict=True)
                          if n)
    else:
        key = gradient_key(embryo, color_by)
        g = embryo.gradients[key].astype(float)
        reached = g >= 0
        norm = g / max(g.max(), 1)
        colors = matplotlib.colormaps["viridis"](norm)
        colors[~reached] = (0.8, 0.8, 0.8, 0.4)
        label = f"gradient {key} (0..{int(g.max())})"
    marker = 2000.0 / max(np.ptp(x, axis=0).max(), 1.0) ** 2 * (4 if embryo.dim == 2 else 2)
    if color_by == "tissue":  # white bone shows on a dark ground, as in the paper
        fig.patch.set_facecolor("0.12")
        ax.set_facecolor("0.12")
        ax.title.set_color("0.9")
    if embryo.dim == 3:
        ax.scatter(x[:, 0], x[:, 1], x[:, 2], c=colors, s=marker,  # type: ignore[misc]
                   depthshade=True, edgecolors="none")
        ax.set_box_aspect(np.ptp(x, axis=0) + 1e-9)
        ax.set_axis_off()
    else:
        ax.scatter(x[:, 0], x[:, 1], c=colors, s=marker, edgecolors="none")
        ax.set_aspect("equal")
        ax.set_axis_off()
    name = getattr(embryo.genome, "name", "") or "embryo"
    ax.set_title(title or f"{name}: {embryo.n_cells} cells, {label}",
                 color="0.9" if color_by == "tissue" else "black")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_savefig(fig, out, bbox_inches="tight", facecolor=fig.get_facecolor())
    return out
