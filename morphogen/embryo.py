"""The result of development: positions, links, types, gradients; saving it."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Embryo:
    """A grown (or growing) embryo; arrays are copies owned by the embryo.

    Attributes:
        positions: (N, dim) float64 cell positions (length units).
        links: (E, 2) int64 neighbour pairs ``i < j`` (the final link graph).
        cell_type: (N,) int64 index into ``type_names``.
        type_names: names of cell types.
        module: (N,) int64 index into ``module_names``.
        module_names: names of the genome's modules, in genome order.
        gradients: axis name -> (N,) int counters (−1 outside the axis' module).
        columns: every per-cell column by name, core and plugin ones.
        step: number of steps run. seed: the run's seed.
        stop_reason: why development stopped ("max_steps", "settled", ...).
        energy: potential energy of the final configuration (NaN if none).
        timings: seconds spent per stage.
        genome: the validated genome.
        numerics: integrator counters (substeps, force evaluations, ...) and
            ``stability``, the largest stable dt estimates at the end.
        ablation: the cuts made during development, one record each.

    What the body makes of the cells (tissues, muscle groups) is not kept here:
    :func:`morphogen.physics.compile_body` compiles it from the embryo, which it
    only reads.
    """

    positions: np.ndarray
    links: np.ndarray
    cell_type: np.ndarray
    type_names: tuple[str, ...]
    module: np.ndarray
    module_names: tuple[str, ...]
    gradients: dict[str, np.ndarray]
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    step: int = 0
    seed: int = 0
    stop_reason: str = ""
    energy: float = float("nan")
    timings: dict[str, float] = field(default_factory=dict)
    genome: Any = None
    numerics: dict[str, Any] = field(default_factory=dict)
    ablation: list[dict[str, Any]] = field(default_factory=list)

    @property
    def n_cells(self) -> int:
        return int(self.positions.shape[0])

    @property
    def dim(self) -> int:
        return int(self.positions.shape[1])

    def link_lengths(self) -> np.ndarray:
        """(E,) lengths of the links."""
        v = self.positions[self.links[:, 1]] - self.positions[self.links[:, 0]]
        return np.sqrt(np.einsum("ij,ij->i", v, v))

    def summary(self, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """A JSON-ready summary of the embryo; ``extra`` entries (e.g. the compiled
        body's ``structure`` block) go after ``numerics``."""
        lengths = self.link_lengths()
        lo, hi = self.positions.min(axis=0), self.positions.max(axis=0)
        counts = np.bincount(self.cell_type, minlength=len(self.type_names))
        modules = np.bincount(self.module, minlength=len(self.module_names))
        return {
            "genome": getattr(self.genome, "name", ""),
            "seed": self.seed,
            "steps": self.step,
            "stop_reason": self.stop_reason,
            "n_cells": self.n_cells,
            "n_links": len(self.links),
            "dimensions": self.dim,
            "mean_link_length": float(lengths.mean()) if len(lengths) else None,
            "min_link_length": float(lengths.min()) if len(lengths) else None,
            "extent": (hi - lo).tolist(),
            "energy": None if np.isnan(self.energy) else float(self.energy),
            "cell_types": {name: int(c) for name, c in zip(self.type_names, counts,
                                                             strict=False)},
            "modules": {name: int(c) for name, c in zip(self.module_names, modules,
                                                          strict=False)},
            "gradients": sorted(self.gradients),
            "timings_s": {k: round(v, 6) for k, v in self.timings.items()},
            "numerics": self.numerics,
            **(extra or {}),
            **({"ablation": self.ablation} if self.ablation else {}),
        }

    def save(self, out_dir: str | Path, *, columns: Mapping[str, np.ndarray] | None = None,
             summary: Mapping[str, Any] | None = None) -> dict[str, Path]:
        """Write ``embryo.npz`` (every array) and ``summary.json`` into ``out_dir``.

        Args:
            out_dir: the folder (made if missing).
            columns: more (N,) per-cell arrays to write beside the embryo's own as
                ``column_<name>`` (the compiled body's ``tissue`` and ``muscle_group``).
            summary: more entries of ``summary.json`` (see :meth:`summary`).
        """
        out = Path(out_dir)
        arrays: dict[str, Any] = {"positions": self.positions, "links": self.links,
                                  "cell_type": self.cell_type, "module": self.module,
                                  "type_names": np.array(self.type_names),
                                  "module_names": np.array(self.module_names)}
        arrays.update({f"column_{k}": v for k, v in {**self.columns, **(columns or {})}.items()})
        arrays.update({f"gradient_{k}": v for k, v in self.gradients.items()})
        from morphogen.atomic import atomic_savez, atomic_write_text

        npz = atomic_savez(out / "embryo.npz", **arrays)
        written = atomic_write_text(out / "summary.json",
                                    json.dumps(self.summary(summary), indent=2) + "\n")
        return {"npz": npz, "summary": written}

    @classmethod
    def load(cls, out_dir: str | Path) -> Embryo:
        """The embryo :meth:`save` wrote into ``out_dir``: its arrays, and its step,
        seed and stop reason from ``summary.json`` when there is one (no genome,
        timings or numerics).

        Raises:
            FileNotFoundError: no ``embryo.npz`` in ``out_dir``.
            ValueError: ``embryo.npz`` is not an archive that :meth:`save` wrote.
        """
        import zipfile

        npz = Path(out_dir) / "embryo.npz"
        if not npz.is_file():
            raise FileNotFoundError(f"{npz}: no such file")
        if not zipfile.is_zipfile(npz):
            raise ValueError(f"{npz}: not a saved embryo (not an npz archive)")
        with np.load(npz) as data:
            arrays = {k: data[k] for k in data.files}
        missing = [k for k in ("positions", "links", "cell_type", "type_names", "module",
                               "module_names") if k not in arrays]
        if missing:
            raise ValueError(f"{npz}: not a saved embryo (no {', '.join(missing)})")
        try:
            summary = json.loads((Path(out_dir) / "summary.json").read_text())
        except (OSError, ValueError):
            summary = {}
        return cls(positions=arrays["positions"], links=arrays["links"],
                   cell_type=arrays["cell_type"], type_names=tuple(map(str, arrays["type_names"])),
                   module=arrays["module"], module_names=tuple(map(str, arrays["module_names"])),
                   gradients={k.removeprefix("gradient_"): v for k, v in arrays.items()
                              if k.startswith("gradient_")},
                   columns={k.removeprefix("column_"): v for k, v in arrays.items()
                            if k.startswith("column_")},
                   step=int(summary.get("steps", 0)), seed=int(summary.get("seed", 0)),
                   stop_reason=str(summary.get("stop_reason", "")))
