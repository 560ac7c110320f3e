"""Settling by FIRE: the first iteration is the Euler step; it reaches the minimum sooner."""

from __future__ import annotations

import numpy as np
import pytest

import morphogen
from morphogen.relax import Fire


def _springs(x: np.ndarray) -> np.ndarray:
    """Forces of unit springs of rest length 1 along a chain (a convex energy)."""
    d = np.diff(x, axis=0)
    r = np.linalg.norm(d, axis=1)
    f = ((r - 1.0) / r)[:, None] * d
    out = np.zeros_like(x)
    out[:-1] += f
    out[1:] -= f
    return out


def test_the_first_fire_iteration_is_the_explicit_euler_step():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.uniform(0.5, 1.5, (20, 3)), axis=0)
    mobility = rng.uniform(0.5, 2.0, 20)
    fire = Fire(dt=0.1, dt_max=0.3)
    np.testing.assert_array_equal(fire.advance(x, _springs(x), mobility),
                                  x + 0.1 * mobility[:, None] * _springs(x))


def test_fire_relaxes_a_chain_in_fewer_force_evaluations_than_euler():
    rng = np.random.default_rng(1)
    start = np.cumsum(rng.uniform(0.6, 1.4, (60, 3)), axis=0)
    mobility = np.ones(60)

    def evaluations(step) -> int:
        x = start.copy()
        for n in range(1, 100_000):
            f = _springs(x)
            if np.abs(f).max() < 1e-6:
                return n
            x = step(x, f)
        raise AssertionError("did not converge")

    fire = Fire(dt=0.1, dt_max=0.3)
    euler = evaluations(lambda x, f: x + 0.1 * f)
    fired = evaluations(lambda x, f: fire.advance(x, f, mobility))
    assert fired < euler / 3, (fired, euler)


def _blob(cells: int, settle: str) -> dict:
    return {"dimensions": 3, "run": {"max_steps": 3000, "max_cells": cells,
                                     "settle_speed": 1e-3},
            "numerics": {"settle": settle},
            "modules": {"body": {"sa": {"d": 1.4, "r_c": 0.6, "r_e": 1.0, "r_0": 1.15,
                                        "p": 0.05, "delta": 0.5}}}}


@pytest.mark.parametrize("seed", [0, 1])
def test_fire_settles_the_blob_sooner_at_no_higher_energy(seed):
    genome, fired = _blob(150, "dynamics"), _blob(150, "fire")
    by_dynamics = morphogen.develop(genome, seed=seed)
    by_fire = morphogen.develop(fired, seed=seed)
    assert by_dynamics.stop_reason == by_fire.stop_reason == "settled"
    assert by_fire.n_cells == by_dynamics.n_cells == 150
    assert by_fire.step < by_dynamics.step
    assert by_fire.energy <= by_dynamics.energy + 1e-9
    again = morphogen.develop(fired, seed=seed)
    np.testing.assert_array_equal(again.positions, by_fire.positions)
