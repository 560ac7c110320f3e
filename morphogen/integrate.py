"""Integrators of the overdamped dynamics γ dx/dt = F(x).

Each integrator is a function ``(x, force, dt, mobility) -> x_new`` where
``x`` is (N, dim), ``force(x)`` returns (N, dim) forces, ``dt`` is the step
in time units and ``mobility`` is (N,) 1/γ per cell.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

ForceFn = Callable[[np.ndarray], np.ndarray]


def explicit_euler(x: np.ndarray, force: ForceFn, dt: float, mobility: np.ndarray) -> np.ndarray:
    """First-order explicit Euler: x + dt · F(x) / γ. Stable for dt < 2γ / λ_max(K)."""
    return x + dt * mobility[:, None] * force(x)


METHODS: dict[str, Callable[..., np.ndarray]] = {"euler": explicit_euler}
