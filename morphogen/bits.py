"""Bit-for-bit equality of arrays: the test a memo of a pure function needs.

A function of an array gives the same result for the same bits, so a memo may
be reused when the array's shape, dtype and bytes are those it was computed
for. That test compares bytes (one ``memcmp``), about 4× cheaper than
``np.array_equal``'s value comparison on a few thousand numbers. It is
stricter: -0.0 and 0.0, or two integer dtypes holding equal values, count as
different, which only makes a memo recompute.

Arrays of :data:`WORDS_MIN_BYTES` or more (the positions and link tables of
10^5 cells and up) are compared by a compiled pass over their 8-byte words
that stops at the first difference: ``tobytes`` copies both arrays whole
first (24 ms of a step at 10^6 cells, 12 calls).
"""

from __future__ import annotations

import numpy as np

from morphogen import kernels

#: Contiguous arrays of at least this many bytes are compared word by word, compiled.
WORDS_MIN_BYTES = 1 << 20


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether ``a`` and ``b`` have the same shape and dtype and hold the same bytes."""
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if (a.nbytes >= WORDS_MIN_BYTES and a.nbytes % 8 == 0 and a.flags.c_contiguous
            and b.flags.c_contiguous and kernels.exact_available()):
        return kernels.same_words(a, b)
    return a.tobytes() == b.tobytes()
