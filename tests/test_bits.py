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


def test_large_arrays_are_compared_word_by_word_with_the_same_answer():
    from morphogen import bits

    rng = np.random.default_rng(3)
    x = rng.random((bits.WORDS_MIN_BYTES // 8 // 3 + 5, 3))
    assert x.nbytes >= bits.WORDS_MIN_BYTES
    assert same_bits(x, x.copy())
    for flat in (0, 1, x.size // 2, x.size - 1):   # one word changed, anywhere
        y = x.copy()
        y.reshape(-1)[flat] = np.nextafter(y.reshape(-1)[flat], 2.0)
        assert not same_bits(x, y) and not same_bits(y, x)
    y = x.copy()
    y.reshape(-1)[7] = -0.0
    z = y.copy()
    z.reshape(-1)[7] = 0.0
    assert not same_bits(y, z)                            # -0.0 and 0.0 differ, as bytes
    assert same_bits(x[:, 1], x[:, 1].copy())             # a strided view: bytes compared
    assert not same_bits(x[:, 1], x[:, 2].copy())
    links = rng.integers(0, 10 ** 6, (bits.WORDS_MIN_BYTES // 16 + 1, 2))
    assert same_bits(links, links.copy()) and not same_bits(links, links[::-1].copy())
