"""Golden digests: what every shipped genome grows, bit for bit, kept in the repository.

``tests/golden/embryos.json`` holds, for every shipped genome and the seeds of
:data:`SEEDS`, the snapshot digest of the grown embryo (:func:`morphogen.snapshot.record`:
every array, in a fixed order), its cell count and its cell types;
``tests/golden/behaviour.json`` holds the quadruped's behaviour metrics on the floor
for the same seeds. ``tests/test_golden.py`` grows them again and compares; a change
that alters an embryo or a walk fails there, and the commit that makes it updates the
files (``tools/golden.py --update``) and says why. ``tools/same_embryos.py`` compares two
revisions. Both grow and walk through the stages of ``morphogen run``
(:mod:`morphogen.pipeline`).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from morphogen.atomic import atomic_write_text
from morphogen.pipeline import behave, develop, jsonable, snapshot

#: The development seeds of every golden entry.
SEEDS = (0, 1)
#: The genome whose behaviour is kept, and how: its floor walk of this many seconds,
#: behaviour seed 0.
BEHAVIOUR_GENOME = "quadruped"
BEHAVIOUR_SECONDS = 2.0
#: Behaviour metrics that are measurements of the machine, not of the walk.
NOT_KEPT = frozenset({"wall_seconds"})

EMBRYOS_FILE = "embryos.json"
BEHAVIOUR_FILE = "behaviour.json"


def embryo_entry(embryo: Any) -> dict[str, Any]:
    """``digest`` (sha256 of every array, the compiled body's tissue columns too),
    ``cells`` and ``types`` (name -> count)."""
    rec = snapshot(embryo)
    return {"digest": rec["digest"], "cells": rec["cells"], "types": rec["types"]}


def behaviour_entry(embryo: Any) -> dict[str, Any]:
    """The embryo's metrics after :data:`BEHAVIOUR_SECONDS` on the floor, behaviour
    seed 0 (every metric of ``behave`` but :data:`NOT_KEPT`), as JSON values."""
    metrics = behave(embryo, "floor", seconds=BEHAVIOUR_SECONDS, seed=0).metrics
    kept = {k: v for k, v in metrics.items() if k not in NOT_KEPT}
    return json.loads(json.dumps(kept, default=jsonable))


def grow(genome: str | os.PathLike[str], seed: int) -> Any:
    """The embryo of ``genome`` (a file) and ``seed``, grown to its end."""
    return develop(genome, seed=seed)


def read(folder: str | os.PathLike[str], name: str) -> dict[str, Any]:
    """A golden file of ``folder`` as stored (empty if there is none)."""
    path = Path(folder) / name
    return json.loads(path.read_text()) if path.exists() else {}


def write(folder: str | os.PathLike[str], name: str, content: dict[str, Any]) -> Path:
    """Store ``content`` as the golden file ``name`` of ``folder``, keys sorted."""
    return atomic_write_text(Path(folder) / name,
                             json.dumps(content, indent=1, sort_keys=True) + "\n")


def embryo_difference(stored: dict[str, Any], now: dict[str, Any]) -> str | None:
    """None when the two entries are the same embryo, else how they differ."""
    if stored == now:
        return None
    parts = []
    if stored.get("cells") != now["cells"]:
        parts.append(f"cells {stored.get('cells')} -> {now['cells']}")
    if stored.get("types") != now["types"]:
        parts.append(f"types {stored.get('types')} -> {now['types']}")
    return "; ".join(parts) or "the same cells and types, other bits (positions, links, columns)"


def behaviour_difference(stored: dict[str, Any], now: dict[str, Any]) -> str | None:
    """None when every kept metric is the same, else the metrics that differ."""
    keys = sorted(set(stored) | set(now))
    changed = [f"{k}: {stored.get(k)!r} -> {now.get(k)!r}" for k in keys
               if not _same(stored.get(k), now.get(k))]
    return "; ".join(changed) or None


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)
