"""Tests of per-cell arrays, faster than numpy's reductions on a few hundred cells.

For an (N, k) array with small k (three dimensions, six gradient axes), k
column passes cost less than one ``np.any(..., axis=1)``; and whether any or
every entry of an array is non-zero is its count of non-zero entries, which
numpy computes without its reduction machinery: about 2× cheaper than
``.any()`` and ``.all()`` on a few hundred entries, the same answers.
"""

from __future__ import annotations

import numpy as np


def any_nonzero(values: np.ndarray) -> np.ndarray:
    """(N,) bool: whether each row of (N, k) ``values`` has a non-zero (True) entry.

    The same as ``np.any(values != 0, axis=1)``, for bool or numeric arrays.
    """
    out = np.zeros(len(values), dtype=bool)
    for column in range(values.shape[1]):
        out |= values[:, column] != 0
    return out


def any_true(values: np.ndarray) -> bool:
    """``values.any()``: whether some entry is non-zero (True, or NaN)."""
    return bool(np.count_nonzero(values) > 0)


def all_true(values: np.ndarray) -> bool:
    """``values.all()``: whether every entry is non-zero (True for no entries)."""
    return bool(np.count_nonzero(values) == values.size)
