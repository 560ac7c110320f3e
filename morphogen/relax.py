"""Settling by minimisation: FIRE steps on the adhesion energy once no cell can divide.

After the last birth an embryo only relaxes to its energy minimum, and the
overdamped dynamics gets there slowly: the soft, long-wavelength modes of the
tissue decay at a rate ~ dt·λ_min per step. FIRE (Bitzek et al., Phys. Rev.
Lett. 97, 170201, 2006; the corrections of Guénolé et al., Comput. Mater.
Sci. 175, 109584, 2020) adds inertia with velocity mixing toward the force
and stops the motion whenever it goes uphill, and reaches the minimum in far
fewer force evaluations.

One FIRE iteration is one development step (one force evaluation), so links,
hop counters and the GRN are updated between iterations exactly as between
dynamics steps. The mass of a cell is γ·dt: with the starting step dt_F = dt
and no velocity, the first iteration is the explicit-Euler step of the
dynamics. dt_F then grows by ``f_inc`` per downhill iteration (after
``n_delay`` of them) up to ``fire_dt_max``·dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: FIRE's published constants (Bitzek et al. 2006, Table I).
N_DELAY = 5
F_INC = 1.1
F_DEC = 0.5
ALPHA_START = 0.1
F_ALPHA = 0.99


@dataclass
class Fire:
    """State of a FIRE minimisation over the current cells.

    Attributes:
        dt: development step (the mass scale and the starting FIRE step).
        dt_max: largest FIRE step (time units).
        velocity: (N, dim) velocities, or None before the first iteration.
        step: current FIRE step dt_F.
        alpha: current mixing factor.
        downhill: iterations since the power F·v was last ≤ 0.
        iterations: iterations done since the last reset.
    """

    dt: float
    dt_max: float
    velocity: np.ndarray | None = None
    step: float = 0.0
    alpha: float = ALPHA_START
    downhill: int = 0
    iterations: int = 0

    def reset(self) -> None:
        """Forget the motion (cells were added or removed, or dynamics resumed)."""
        self.velocity = None
        self.step = self.dt
        self.alpha = ALPHA_START
        self.downhill = 0
        self.iterations = 0

    def advance(self, x: np.ndarray, force: np.ndarray, mobility: np.ndarray) -> np.ndarray:
        """Positions after one FIRE iteration from (N, dim) ``x`` with forces ``force``.

        Args:
            x: (N, dim) positions.
            force: (N, dim) total force at ``x``.
            mobility: (N,) 1/γ per cell.
        """
        if self.velocity is None or self.velocity.shape != x.shape:
            self.reset()
            self.velocity = np.zeros_like(x)
        v = self.velocity
        power = float(np.einsum("ij,ij->", force, v))
        if power > 0.0:
            self.downhill += 1
            if self.downhill > N_DELAY:
                self.step = min(self.step * F_INC, self.dt_max)
                self.alpha *= F_ALPHA
        elif self.iterations:
            self.downhill = 0
            self.step = max(self.step * F_DEC, 1e-3 * self.dt)
            self.alpha = ALPHA_START
            x = x - 0.5 * self.step * v  # the uphill half step taken back (FIRE 2.0)
            v[:] = 0.0
        acceleration = force * (mobility / self.dt)[:, None]  # F / m, m = γ·dt
        v += self.step * acceleration
        f_norm = float(np.sqrt(np.einsum("ij,ij->", force, force)))
        if f_norm > 0.0 and self.downhill:
            v_norm = float(np.sqrt(np.einsum("ij,ij->", v, v)))
            v *= 1.0 - self.alpha
            v += (self.alpha * v_norm / f_norm) * force
        self.iterations += 1
        return x + self.step * v
