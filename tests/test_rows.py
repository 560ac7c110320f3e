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


@pytest.mark.parametrize("dtype", [bool, np.int16, np.float64])
def test_any_true_and_all_true_are_numpy_any_and_all(dtype):
    from morphogen.rows import all_true, any_true

    rng = np.random.default_rng(3)
    cases = [np.zeros(0, dtype), np.zeros(5, dtype), np.ones(5, dtype),
             (rng.random(300) < 0.5).astype(dtype), np.ones((4, 3), dtype)]
    if dtype is np.float64:
        cases += [np.array([0.0, np.nan]), np.array([-0.0, 0.0]), np.array([np.nan, 1.0])]
    for values in cases:
        assert any_true(values) == bool(values.any()), values
        assert all_true(values) == bool(values.all()), values


def test_fresh_cells_compiled_is_the_numpy_mask():
    from morphogen import kernels

    if not kernels.available():
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(5)
    module = rng.integers(0, 3, 400).astype(np.int16)
    polarity = rng.normal(size=(400, 3)) * (rng.random((400, 1)) < 0.5)
    polarity[::7, 1] = np.nan           # set rows (a NaN counts as set, as != 0 says)
    polarity[::11] = -0.0               # unset rows of signed zeros
    for index in range(4):
        expected = (module == index) & ~any_nonzero(polarity)
        found = kernels.fresh_cells(module, index, polarity)
        if expected.any():
            assert np.array_equal(found, expected)
        else:
            assert found is None
