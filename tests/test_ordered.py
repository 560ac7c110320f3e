"""The project's order of sums (morphogen.ordered) is the one it states, whatever numpy's."""

from __future__ import annotations

import numpy as np
import pytest

from morphogen.ordered import row_dots, sequential_sum, squared_norms


def in_order(terms: list[float]) -> float:
    """Σ terms from the first to the last, one rounding per addition (Python floats)."""
    total = terms[0]
    for t in terms[1:]:
        total += t
    return total


@pytest.mark.parametrize("dim", [2, 3])
def test_squares_and_products_are_added_in_column_order(dim):
    rng = np.random.default_rng(dim)
    a = rng.standard_normal((2000, dim)) * 10.0 ** rng.integers(-3, 3, (2000, dim))
    b = rng.standard_normal((2000, dim))
    want_sq = [in_order([float(x) * float(x) for x in row]) for row in a]
    want_dot = [in_order([float(x) * float(y) for x, y in zip(p, q, strict=True)])
                for p, q in zip(a, b, strict=True)]
    assert squared_norms(a).tolist() == want_sq
    assert row_dots(a, b).tolist() == want_dot


def test_the_order_is_not_numpys_choice():
    """On 3-vectors of mixed magnitudes, (x² + y²) + z² and (x² + z²) + y² differ for
    some rows: the order is a choice, and squared_norms makes the first."""
    rng = np.random.default_rng(7)
    v = rng.standard_normal((4000, 3)) * 10.0 ** rng.integers(-3, 3, (4000, 3))
    sq = v * v
    other = (sq[:, 0] + sq[:, 2]) + sq[:, 1]
    assert not np.array_equal(squared_norms(v), other)
    np.testing.assert_array_equal(squared_norms(v), (sq[:, 0] + sq[:, 1]) + sq[:, 2])


@pytest.mark.parametrize("n", [0, 1, 7, 129, 5000])
def test_the_sum_runs_from_the_first_entry_to_the_last(n):
    v = np.random.default_rng(n).standard_normal(n) * 10.0 ** (np.arange(n) % 7 - 3)
    assert sequential_sum(v) == (in_order(v.tolist()) if n else 0.0)
    assert isinstance(sequential_sum(v), float)
