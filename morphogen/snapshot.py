"""Snapshots of grown embryos: a digest of every array, to tell what a change did.

``morphogen test --snapshot DIR`` keeps, per genome and seed, the digest of the
grown embryo (every array, bit for bit), its cell count, its cell types and
its positions. A later run compares: a genome whose embryos are unchanged for
every seed is reported unchanged; otherwise each changed seed says how (cells
before → after, types gained or lost, the RMS change of the positions when
the cell count is the same).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from morphogen.atomic import atomic_savez, atomic_write_text


def record(embryo: Any, columns: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
    """The snapshot of one embryo: ``digest`` (sha256 of every array: positions,
    links, cell types, modules, gradients and columns, with the (N,) per-cell
    ``columns`` given beside them, e.g. the compiled body's tissues of
    :func:`morphogen.physics.compile.body_columns`, in a fixed order),
    ``cells``, ``types`` (name -> count) and ``positions`` ((N, dim) float64)."""
    h = hashlib.sha256()
    arrays = {"positions": embryo.positions, "links": embryo.links,
              "cell_type": embryo.cell_type, "module": embryo.module}
    arrays.update({f"gradient:{k}": v for k, v in embryo.gradients.items()})
    arrays.update({f"column:{k}": v for k, v in {**embryo.columns, **(columns or {})}.items()})
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    counts = np.bincount(embryo.cell_type, minlength=len(embryo.type_names))
    types = {str(n): int(c) for n, c in zip(embryo.type_names, counts, strict=True) if c}
    return {"digest": h.hexdigest(), "cells": int(embryo.n_cells), "types": types,
            "positions": np.asarray(embryo.positions, np.float64).copy()}


def _folder(root: Path, genome_path: str) -> Path:
    """The snapshot folder of a genome: its file's stem (safe characters only)."""
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(genome_path).stem) or "genome"
    return root / stem


def compare(before: dict[str, Any], after: dict[str, Any]) -> str | None:
    """None when the two records are the same embryo bit for bit, else how they
    differ, in a few words."""
    if before["digest"] == after["digest"]:
        return None
    parts = []
    if before["cells"] != after["cells"]:
        parts.append(f"cells {before['cells']} → {after['cells']}")
    gained = sorted(set(after["types"]) - set(before["types"]))
    lost = sorted(set(before["types"]) - set(after["types"]))
    if gained:
        parts.append("types gained " + ", ".join(gained))
    if lost:
        parts.append("types lost " + ", ".join(lost))
    xb, xa = before["positions"], after["positions"]
    if xb.shape == xa.shape:
        rms = float(np.sqrt(np.mean(np.sum((xa - xb) ** 2, axis=1))))
        parts.append(f"positions RMS {rms:.3g}")
    return "; ".join(parts) or "arrays differ (same cells, types and positions)"


def load(root: str | os.PathLike, genome_path: str) -> dict[int, dict[str, Any]]:
    """The stored records of a genome by seed (empty if none)."""
    folder = _folder(Path(root), genome_path)
    index = folder / "snapshot.json"
    if not index.exists():
        return {}
    from morphogen.errors import MorphogenError

    try:
        meta = json.loads(index.read_text())
        out = {}
        for seed, entry in meta["seeds"].items():
            with np.load(folder / f"seed{int(seed)}.npz", allow_pickle=False) as data:
                positions = data["positions"]
            out[int(seed)] = {**entry, "positions": positions}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MorphogenError(f"snapshot {index}: unreadable ({exc}); delete the folder to "
                             "start a new snapshot") from None
    return out


def save(root: str | os.PathLike, genome_path: str,
         records: dict[int, dict[str, Any]]) -> Path:
    """Store ``records`` (seed -> :func:`record`) as the genome's snapshot."""
    folder = _folder(Path(root), genome_path)
    folder.mkdir(parents=True, exist_ok=True)
    for seed, rec in records.items():
        atomic_savez(folder / f"seed{seed}.npz", positions=rec["positions"])
    meta = {"genome": genome_path,
            "seeds": {str(s): {k: v for k, v in r.items() if k != "positions"}
                      for s, r in sorted(records.items())}}
    return atomic_write_text(folder / "snapshot.json", json.dumps(meta, indent=1) + "\n")


def changes(stored: dict[int, dict[str, Any]], now: dict[int, dict[str, Any]]
            ) -> dict[int, str]:
    """seed -> how it changed, for the seeds in both that differ, and the seeds
    grown now that the snapshot lacks ("new seed")."""
    out = {}
    for seed, rec in sorted(now.items()):
        if seed not in stored:
            out[seed] = "new seed"
            continue
        diff = compare(stored[seed], rec)
        if diff is not None:
            out[seed] = diff
    return out
