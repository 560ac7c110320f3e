"""Row tests of narrow per-cell arrays, faster than numpy's ``axis=1`` reductions.

For an (N, k) array with small k (three dimensions, six gradient axes), k
column passes cost less than one ``np.any(..., axis=1)``.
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
