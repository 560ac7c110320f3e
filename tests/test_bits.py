"""Bit-for-bit equality, the memo test (morphogen.bits)."""

import numpy as np

from morphogen.bits import same_bits


def test_same_bits_means_same_shape_dtype_and_bytes():
    x = np.random.default_rng(0).normal(size=(40, 3))
    assert same_bits(x, x.copy())
    assert same_bits(x[:, 1], x[:, 1].copy())           # a strided view and its copy
    y = x.copy()
    y[17, 2] = np.nextafter(y[17, 2], np.inf)           # one unit in the last place
    assert not same_bits(x, y)
    assert not same_bits(x, x.reshape(3, 40))           # the same bytes, another shape
    assert not same_bits(x[:39], x)
    assert not same_bits(np.arange(4, dtype=np.int16), np.arange(4, dtype=np.int64))
    assert not same_bits(np.array([0.0]), np.array([-0.0]))   # stricter than ==
    nan = np.array([np.nan, 1.0])
    assert same_bits(nan, nan.copy())                   # the same NaN: the same result
