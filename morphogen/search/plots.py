"""Pictures of a sweep: a heat map and line plots of the fitness, like the paper's Fig. 6a-b.

matplotlib (extra ``plot``) is imported only here, with the Agg backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphogen.atomic import atomic_savefig
from morphogen.search.paths import Vary


def _grid(summary: list[dict[str, Any]], shape: tuple[int, ...], what: str) -> np.ndarray:
    out = np.full(shape, np.nan)
    for e in summary:
        out[e["point"]] = e[what]
    return out


def sweep_plots(summary: list[dict[str, Any]], varies: Sequence[Vary], folder: Path, *,
                fitness: str, task: str, repeats: int) -> dict[str, Path]:
    """Write ``heatmap.png`` (two axes) and ``lines.png``; their paths by role.

    With one axis only ``lines.png`` is drawn; with more than two, the first
    two axes are drawn averaged over the others.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shape = tuple(len(v.values) for v in varies)
    mean, std, ok = (_grid(summary, shape, w) for w in ("mean", "std", "n_ok"))
    if len(varies) > 2:
        axes = tuple(range(2, len(varies)))
        with np.errstate(invalid="ignore"):
            mean, std = np.nanmean(mean, axis=axes), np.nanmean(std, axis=axes)
        ok = np.nansum(ok, axis=axes)
    title = f"{task}: {fitness}, mean of up to {repeats} seeds"
    files: dict[str, Path] = {}
    if len(varies) >= 2:
        a, b = varies[0], varies[1]
        fig, ax = plt.subplots(figsize=(1.2 * len(b.values) + 2.5, 1.0 * len(a.values) + 1.8))
        # grey: points where no evaluation succeeded
        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
        im = ax.imshow(np.ma.masked_invalid(mean), origin="lower", cmap=cmap, aspect="auto")
        ax.set_xticks(range(len(b.texts)), b.texts)
        ax.set_yticks(range(len(a.texts)), a.texts)
        ax.set_xlabel(b.label)
        ax.set_ylabel(a.label)
        for i in range(mean.shape[0]):
            for j in range(mean.shape[1]):
                text = "failed" if math.isnan(mean[i, j]) else (
                    f"{mean[i, j]:.3g}\n±{std[i, j]:.2g}" if not math.isnan(std[i, j])
                    else f"{mean[i, j]:.3g}")
                ax.text(j, i, f"{text}\nn={int(ok[i, j])}", ha="center", va="center",
                        fontsize=7, color="k" if math.isnan(mean[i, j]) else "w")
        fig.colorbar(im, ax=ax, label=fitness)
        ax.set_title(title, fontsize=9)
        fig.tight_layout()
        files["heatmap"] = folder / "heatmap.png"
        atomic_savefig(fig, files["heatmap"], dpi=120)
        plt.close(fig)
    fig, axs = plt.subplots(1, min(len(varies), 2), figsize=(5 * min(len(varies), 2), 3.6),
                            squeeze=False)
    if len(varies) == 1:
        v = varies[0]
        axs[0, 0].errorbar(range(len(v.texts)), mean, yerr=np.nan_to_num(std), marker="o",
                           capsize=3)
        axs[0, 0].set_xticks(range(len(v.texts)), v.texts)
        axs[0, 0].set_xlabel(v.label)
    else:
        for k, (x_axis, other) in enumerate(((0, 1), (1, 0))):
            ax = axs[0, k]
            xv, ov = varies[x_axis], varies[other]
            m = mean if x_axis == 0 else mean.T
            s = std if x_axis == 0 else std.T
            for j, t in enumerate(ov.texts):
                ax.errorbar(np.arange(len(xv.texts)) + 0.04 * (j - len(ov.texts) / 2),
                            m[:, j], yerr=np.nan_to_num(s[:, j]), marker="o", capsize=3,
                            label=f"{ov.label} {t}")
            ax.set_xticks(range(len(xv.texts)), xv.texts)
            ax.set_xlabel(xv.label)
            ax.legend(fontsize=7)
    for ax in axs[0]:
        ax.set_ylabel(f"{fitness} (mean ± std)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    files["lines"] = folder / "lines.png"
    atomic_savefig(fig, files["lines"], dpi=120)
    plt.close(fig)
    return files
