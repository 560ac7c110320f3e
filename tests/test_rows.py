"""morphogen.rows: the narrow-array row tests agree with numpy's reductions."""

from __future__ import annotations

import numpy as np
import pytest

from morphogen.rows import any_nonzero


@pytest.mark.parametrize("dtype", [bool, np.int64, np.float64])
@pytest.mark.parametrize("k", [1, 3, 6])
def test_any_nonzero_is_numpy_any_over_rows(dtype, k):
    rng = np.random.default_rng(k)
    values = (rng.random((200, k)) < 0.3).astype(dtype) * rng.integers(-3, 4, (200, k))
    values = values.astype(dtype)
    values[-1] = -0.0 if dtype is np.float64 else 0    # a row of zeros (signed, for floats)
    assert np.array_equal(any_nonzero(values), np.any(values != 0, axis=1))
    assert any_nonzero(np.empty((0, k), dtype)).shape == (0,)
