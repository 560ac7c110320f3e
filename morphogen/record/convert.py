"""numpy -> Arrow conversions for the recorder (imported only when recording).

Everything here works on whole populations at once: (N, dim) float positions,
(E, 2) int links, (N, ...) per-cell columns. Lengths are in the genome's
length unit.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pyarrow as pa

#: Colours of cell types, by ``cell_type`` value (cycled): saturated, so that
#: cells stand out of the viewer's grey background (RGB, 0-255).
PALETTE: tuple[tuple[int, int, int], ...] = (
    (230, 97, 1), (31, 119, 180), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (23, 190, 207), (188, 189, 34), (227, 119, 194), (140, 86, 75), (255, 187, 120),
)

#: Colour of the links (RGBA): light grey, translucent.
LINK_COLOUR = (200, 200, 200, 90)
#: Cells cut out by an ablation (``/events/removed``): translucent red.
REMOVED_COLOUR = (220, 40, 40, 110)


def type_colour(index: int) -> tuple[int, int, int]:
    """The colour of cell type ``index``."""
    return PALETTE[index % len(PALETTE)]


def strips(positions: np.ndarray, links: np.ndarray) -> pa.Array:
    """One two-point line strip per link, as the Arrow array Rerun stores.

    Args:
        positions: (N, dim) float32 cell positions, dim 2 or 3.
        links: (E, 2) int cell index pairs.

    Returns:
        The ``LineStrip2D``/``LineStrip3D`` Arrow list array of E strips, built
        in one go (about 100x faster than handing Rerun an (E, 2, dim) array; ``np.take``
        gathers the ends 6x faster than fancy indexing).
    """
    from rerun.components import LineStrip2DBatch, LineStrip3DBatch

    dim = positions.shape[1]
    arrow_type = (LineStrip3DBatch if dim == 3 else LineStrip2DBatch)._ARROW_DATATYPE
    ends = np.asarray(links, dtype=np.intp).reshape(-1)
    segments = np.take(np.asarray(positions, dtype=np.float32), ends, axis=0)  # (2E, dim)
    points = pa.FixedSizeListArray.from_arrays(pa.array(segments.reshape(-1)),
                                               type=arrow_type.value_type)
    offsets = pa.array(np.arange(0, 2 * len(links) + 1, 2, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, points, type=arrow_type)


def column_values(name: str, values: np.ndarray) -> Iterator[tuple[str, np.ndarray]]:
    """The AnyValues components of one per-cell column.

    Args:
        name: the column name; ``id`` is logged as ``cell_id``.
        values: (N,) or (N, k, ...) column.

    Yields:
        ``(component name, (N,) array)``: the column itself, or one component
        ``name[i]`` per trailing entry of a vector column. Cell ids are
        uint32 (Rerun's class ids are uint16 and would wrap).
    """
    if name == "id":
        yield "cell_id", values.astype(np.uint32)
        return
    if values.ndim == 1:
        yield name, values
        return
    flat = values.reshape(len(values), -1)
    for i in range(flat.shape[1]):
        yield f"{name}[{i}]", np.ascontiguousarray(flat[:, i])


def same(a: np.ndarray, b: Any) -> bool:
    """Whether a column equals its last logged copy ``b`` (NaN equals NaN)."""
    if b is None or a.shape != b.shape:
        return False
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
