"""Integrators of the overdamped dynamics γ dx/dt = F(x).

The numerics of morphogen live here and nowhere else. One *development step*
of length ``dt`` (the cadence at which cells divide, links are rebuilt and
signals propagate) is integrated by one of these methods, chosen by
``numerics.method`` in the genome:

``euler``
    Explicit Euler, ``numerics.substeps`` equal substeps h = dt / substeps.
    First order; stable while h < 2 / ρ(M K), where K = −∂F/∂x is the spring
    Hessian and M = diag(1/γ) the mobility (ρ ≤ 2·k/γ·(bearing links per cell);
    measured ρ ≈ 9 for the shipped genomes, so h < 0.22). One force
    evaluation per substep: the cheapest method whenever h is below the bound.
``rk23``
    Bogacki–Shampine 3(2) embedded pair (FSAL) with a PI step-size controller,
    adaptive substeps inside each development step. The local error of every
    accepted substep is below ``rtol · r_e`` for every cell (max norm over
    cells of the per-cell error vector). Stiffness is handled by the controller
    (rejections keep h near its stability bound, 2.5 / ρ): stable, but the cost
    grows like ρ.
``rkc``
    Second-order Runge–Kutta–Chebyshev (Sommeijer, Shampine & Verwer 1998),
    adaptive like ``rk23`` (its own error estimate, PI controller). An s-stage
    RKC step is stable for h·ρ ≤ 0.653 (s² − 1), so s is chosen per substep from ρ:
    the cost grows like √ρ. The overdamped dynamics is a gradient flow with a
    real spectrum (K symmetric), which is exactly the case RKC is built for.
    ρ is a Gershgorin bound of M·K from the plugins' ``force_jacobian`` when
    every force plugin provides one, otherwise a power iteration on finite
    differences of the forces (with a 1.2 safety factor).
``implicit``
    Linearised backward Euler: (Γ/h + K) Δx = F(x), one sparse solve per
    substep (conjugate gradients, Jacobi preconditioner, ``numerics.cg_rtol``).
    K is assembled from the plugins' ``force_jacobian`` hooks (K = −ΣJ). For a
    spring the exact Hessian is indefinite when it is compressed (r < r_e: the
    transverse stiffness k(1 − r_e/r) is negative); the adhesion plugin returns
    the *projected* (Gauss–Newton) Hessian with that negative part clamped to
    zero, so K is positive semi-definite and Γ/h + K is SPD: CG applies, and
    every step moves along a descent direction whatever h (unconditionally
    stable for the linearised dynamics, first order). The clamped part is
    physical buckling, slow (rate ≤ k(r_e/r_c − 1)/γ) and still present in F,
    so it is integrated explicitly.

The stiff parts of the model and how each method treats them:

* **solid core** (r < r_c): no method integrates it; a projection
  (``constrain_positions``, adhesion's Jacobi sweeps) runs once after every
  development step, so substeps see the continued elastic force and the core
  is exact at step ends (operator splitting, first order in dt). Measured in
  ``tools/stress.py`` (r_c close to r_e, δ tiny at division).
* **stiff springs** (k large, γ small, bone-like links): they raise ρ. Euler
  must take h < 2/ρ (``SimulationError`` with a suggested dt otherwise);
  ``rk23`` substeps at ~2.5/ρ; ``rkc`` adds stages (√ρ); ``implicit`` keeps h
  and pays with CG iterations (≈ √(1 + hρ) each solve).

Shapes and units: positions ``x`` (N, dim) in length units; forces (N, dim) in
k·length; mobility (N,) 1/γ per cell; times in the genome's time unit;
Jacobians (N·dim, N·dim) scipy.sparse with index ``cell·dim + axis``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from morphogen import kernels

ForceFn = Callable[[np.ndarray], np.ndarray]
JacobianFn = Callable[[np.ndarray], "sp.spmatrix | sp.sparray | None"]

#: Real stability interval [−β, 0] per unit step of the explicit methods.
EULER_INTERVAL = 2.0
RK23_INTERVAL = 2.51  # Bogacki–Shampine third-order stability polynomial
RKC_DAMPING = 2.0 / 13.0  # ε of damped RKC; real stability interval ≈ 0.653 (s² − 1)


class IntegrationError(Exception):
    """An integrator could not complete a development step.

    Attributes:
        cells: indices of the worst cells (at most ten).
        suggested_dt: a development step likely to work, or None.
    """

    def __init__(self, message: str, cells: list[int], suggested_dt: float | None = None):
        super().__init__(message)
        self.cells = cells
        self.suggested_dt = suggested_dt


@dataclass
class System:
    """The dynamics of one development step: dx/dt = M F(x).

    Attributes:
        force: x (N, dim) -> F (N, dim), the summed ``cell_forces``.
        mobility: (N,) 1/γ per cell.
        jacobian: x -> J ≈ ∂F/∂x, (N·dim, N·dim) sparse, symmetric negative
            semi-definite; None when some force plugin provides none.
        length: length scale of tolerances (the smallest r_e).
        key: identity of what the forces depend on besides x (the link
            graph): cached estimates (ρ) are reused while it is unchanged.
    """

    force: ForceFn
    mobility: np.ndarray
    jacobian: JacobianFn | None = None
    length: float = 1.0
    key: Any = None


@dataclass
class Stats:
    """Counters of an integrator over a run."""

    steps: int = 0
    substeps: int = 0
    rejected: int = 0
    force_evals: int = 0
    jacobian_evals: int = 0
    linear_iterations: int = 0
    linear_unconverged: int = 0
    max_stages: int = 0
    last_substep: float = float("nan")
    spectral_radius: float = float("nan")

    def as_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def _norm(v: np.ndarray) -> float:
    """Euclidean norm by a numpy sum (no BLAS threads; see conjugate_gradients)."""
    return math.sqrt(float(np.sum(v * v)))


def cell_error(err: np.ndarray) -> np.ndarray:
    """(N,) Euclidean norm of each cell's error vector of an (N, dim) array."""
    return np.sqrt(np.einsum("ij,ij->i", err, err))


def worst_cells(values: np.ndarray, count: int = 10) -> list[int]:
    """Indices of the ``count`` largest entries of (N,) ``values`` (NaN first), largest first."""
    v = np.where(np.isfinite(values), values, np.inf)
    count = min(count, len(v))
    if count == 0:
        return []
    top = np.argpartition(-v, count - 1)[:count]
    return top[np.argsort(-v[top], kind="stable")].tolist()


# --- spectral radius ------------------------------------------------------------

def gershgorin_radius(jac: Any, mobility: np.ndarray) -> float:
    """Upper bound of the spectral radius of M·J: max over rows of m_i Σ_j |J_ij|."""
    dim = jac.shape[0] // max(len(mobility), 1)
    rows = np.asarray(abs(jac).sum(axis=1)).reshape(-1)
    if not len(rows):
        return 0.0
    return float(np.max(rows * np.repeat(mobility, dim)))


def _start_vector(shape: tuple[int, ...]) -> np.ndarray:
    """A deterministic, non-degenerate start vector for power iterations (no rng)."""
    n = int(np.prod(shape))
    v = np.sin(1.0 + np.arange(n) * 0.7548776662) + 0.3 * np.cos(np.arange(n) * 2.3)
    return v.reshape(shape)


def power_radius(system: System, x: np.ndarray, iterations: int = 20,
                 start: np.ndarray | None = None,
                 f0: np.ndarray | None = None) -> tuple[float, np.ndarray, int]:
    """Estimate ρ(M·∂F/∂x) by power iteration on finite differences of the rate.

    Returns:
        (ρ estimate, last iterate (N, dim), force evaluations used). The
        estimate approaches ρ from below; callers add a safety factor.
    """
    rate = _rate(system)
    evals = 0
    if f0 is None:
        f0, evals = rate(x), 1
    v = _start_vector(x.shape) if start is None or start.shape != x.shape else start.copy()
    scale = max(float(np.sqrt(np.mean(x * x))), system.length)
    eps = 1e-7 * scale
    rho = 0.0
    for _ in range(iterations):
        norm = float(_norm(v))
        if norm == 0 or not math.isfinite(norm):
            v = _start_vector(x.shape)
            norm = float(_norm(v))
        v = v / norm
        jv = (rate(x + eps * v) - f0) / eps
        evals += 1
        new = float(_norm(jv))
        if not math.isfinite(new):
            break
        converged = rho > 0 and abs(new - rho) <= 0.01 * new
        rho = new
        v = jv
        if converged:
            break
    return rho, v, evals


def _rate(system: System) -> ForceFn:
    m = system.mobility[:, None]
    return lambda y: m * system.force(y)


def stability_estimate(system: System, x: np.ndarray, iterations: int = 30) -> dict[str, Any]:
    """Largest stable development step estimates at ``x`` for each explicit method.

    ρ is the spectral radius of M·K (K = −∂F/∂x): a power iteration estimate
    (on the assembled Jacobian when there is one, else on finite differences)
    and, with a Jacobian, the Gershgorin upper bound. ``dt_euler`` = 2/ρ is the
    explicit Euler bound (``dt_euler_safe`` uses the Gershgorin bound and is a
    guaranteed-stable step for the linearised dynamics); ``dt_rk23`` = 2.51/ρ
    is the substep the adaptive Bogacki–Shampine pair settles at.

    Returns:
        dict with ``spectral_radius``, ``gershgorin_radius`` (or None),
        ``dt_euler``, ``dt_euler_safe`` (or None), ``dt_rk23``.
    """
    if x.size == 0:
        return {"spectral_radius": 0.0, "gershgorin_radius": None, "dt_euler": None,
                "dt_euler_safe": None, "dt_rk23": None}
    jac = system.jacobian(x) if system.jacobian is not None else None
    bound = None
    if jac is not None:
        bound = gershgorin_radius(jac, system.mobility)
        m = np.repeat(system.mobility, x.shape[1])
        v = _start_vector((x.size,))
        rho = 0.0
        for _ in range(iterations):
            v = v / max(float(_norm(v)), 1e-300)
            w = m * -(jac @ v)
            rho = float(_norm(w))
            v = w
    else:
        rho, _, _ = power_radius(system, x, iterations)

    def dt(interval: float, radius: float | None) -> float | None:
        return interval / radius if radius else None

    return {"spectral_radius": rho, "gershgorin_radius": bound,
            "dt_euler": dt(EULER_INTERVAL, rho), "dt_euler_safe": dt(EULER_INTERVAL, bound),
            "dt_rk23": dt(RK23_INTERVAL, rho)}


# --- integrators ----------------------------------------------------------------

class Integrator:
    """Advances positions over one development step; keeps counters in ``stats``.

    Args:
        numerics: the genome's ``numerics`` block (read with defaults, so any
            object with some of the attributes works).
    """

    name = ""
    needs_jacobian = False
    #: The attributes of the method's own state that the next steps depend on (its
    #: step-size memory), saved by :meth:`memory`.
    MEMORY: tuple[str, ...] = ()

    def __init__(self, numerics: Any = None) -> None:
        from morphogen.genome import Numerics  # the defaults live in one place: the schema

        defaults = Numerics()
        self.substeps = int(getattr(numerics, "substeps", defaults.substeps) or 1)
        self.rtol = float(getattr(numerics, "rtol", defaults.rtol))
        self.max_substeps = int(getattr(numerics, "max_substeps", defaults.max_substeps))
        self.cg_rtol = float(getattr(numerics, "cg_rtol", defaults.cg_rtol))
        self.cg_maxiter = int(getattr(numerics, "cg_maxiter", defaults.cg_maxiter))
        self.stats = Stats()

    def _counted(self, system: System) -> ForceFn:
        m = system.mobility[:, None]
        stats = self.stats

        def rate(y: np.ndarray) -> np.ndarray:
            stats.force_evals += 1
            return m * system.force(y)

        return rate

    def advance(self, x: np.ndarray, system: System, dt: float) -> np.ndarray:
        """Positions after one development step of length ``dt`` from (N, dim) ``x``."""
        raise NotImplementedError

    def memory(self, key: Any = None) -> dict[str, Any]:
        """What the next steps depend on besides positions: counters, step-size memory.

        The attributes named in :attr:`MEMORY` (scalars and arrays), ``stats``, and
        whether the cached estimate belongs to ``key`` (the current link graph). For
        checkpoints (:mod:`morphogen.checkpoint`).
        """
        scalars: dict[str, Any] = {}
        arrays: dict[str, Any] = {}
        for name in self.MEMORY:
            value = getattr(self, name)
            if name == "_rho_key":
                scalars[name] = value is key
            elif isinstance(value, np.ndarray):
                arrays[name] = value.tolist()
            else:
                scalars[name] = value
        return {"scalars": scalars, "arrays": arrays, "stats": asdict(self.stats)}

    def restore_memory(self, memory: dict[str, Any], key: Any = None) -> None:
        """Undo :meth:`memory`: the same state, with the cache tied to ``key`` again.
        Entries of other names (a checkpoint of another method) are left out."""
        for name, value in memory["scalars"].items():
            if name == "_rho_key":
                setattr(self, name, key if value else object())
            elif name in self.MEMORY:
                setattr(self, name, value)
        for name, value in memory["arrays"].items():
            if name in self.MEMORY:
                setattr(self, name, np.array(value, dtype=np.float64))
        self.stats = Stats(**memory["stats"])

    def energy_slack(self, n_cells: int, stiffness: float, length: float) -> float:
        """Energy rise one step may show without being unstable (k · length²).

        Explicit and implicit Euler contract every mode of the linearised gradient
        flow when stable, so the energy of a conservative system cannot rise: 0.
        """
        return 0.0


class ExplicitEuler(Integrator):
    """x ← x + h M F(x), ``substeps`` times per development step."""

    name = "euler"

    def advance(self, x: np.ndarray, system: System, dt: float) -> np.ndarray:
        self.stats.steps += 1
        h = dt / self.substeps
        mobility = system.mobility
        compiled = kernels.enabled(len(x))
        for _ in range(self.substeps):
            if compiled:
                x = kernels.euler_update(x, h, mobility, system.force(x))
            else:
                x = x + h * mobility[:, None] * system.force(x)
        self.stats.force_evals += self.substeps
        self.stats.substeps += self.substeps
        self.stats.last_substep = h
        return x


class _Adaptive(Integrator):
    """Shared substep loop: PI control of h inside [0, dt], max-norm over cells."""

    error_order = 3  # the local error estimate is O(h^3)
    MEMORY: tuple[str, ...] = ("_h", "_err_old", "_after_reject")

    def __init__(self, numerics: Any = None) -> None:
        super().__init__(numerics)
        self._h: float | None = None
        self._err_old = 1.0
        self._after_reject = False

    def _controller(self, err: float, accepted: bool, remember: bool = True) -> float:
        """Step-size factor: PI control (Gustafsson) on accept, I control on reject.

        h_new = h · 0.9 · err^(−0.7/k) · err_old^(0.4/k), with k = 3 the order of
        the error estimate, the memory err_old floored at 0.1 (a very accurate
        previous substep must not throttle the next) and the factor clamped to
        [0.2, 5] (to ≤ 1 right after a rejection).
        """
        k = self.error_order
        if not math.isfinite(err):
            self._after_reject = True
            return 0.2
        if accepted:
            fac = 0.9 * max(err, 1e-10) ** (-0.7 / k) * self._err_old ** (0.4 / k)
            if remember:
                self._err_old = max(err, 0.1)
            fac = min(1.0 if self._after_reject else 5.0, max(0.2, fac))
            self._after_reject = False
            return fac
        self._after_reject = True
        return min(0.9, max(0.2, 0.9 * err ** (-1.0 / k)))

    def _too_many(self, x: np.ndarray, err_cells: np.ndarray, dt: float,
                  h: float) -> IntegrationError:
        cells = worst_cells(err_cells) if len(err_cells) else []
        others = " or ".join(m for m in ("rkc", "implicit") if m != self.name)
        return IntegrationError(
            f"{self.name} needed more than {self.max_substeps} substeps (last h = {h:.3g}) "
            f"in one step of dt = {dt:g} at rtol = {self.rtol:g}: too stiff or too tight for "
            f"it; use method {others}, or raise development.numerics.max_substeps or "
            f"development.numerics.rtol",
            cells, suggested_dt=None)

    def advance(self, x: np.ndarray, system: System, dt: float) -> np.ndarray:
        self.stats.steps += 1
        rate = self._counted(system)
        tol = self.rtol * system.length
        t, h = 0.0, min(self._h or dt, dt)
        f0 = rate(x)
        self._begin(x, system, f0)
        count = 0
        err_cells = np.zeros(len(x))
        while t < dt * (1 - 1e-12):
            if count >= self.max_substeps:
                raise self._too_many(x, err_cells, dt, h)
            h = self._limit(h)
            last = t + h >= dt * (1 - 1e-9)
            # no sliver at the end: split what is left evenly when it is under 2 h
            step = dt - t if last else (0.5 * (dt - t) if t + 2 * h > dt else h)
            y, f1, err_vec = self._try(x, f0, step, system, rate)
            err_cells = cell_error(err_vec) / tol
            err = float(np.max(err_cells)) if len(err_cells) else 0.0
            if not (np.isfinite(y).all() and math.isfinite(err)):
                err = math.inf
            count += 1
            if err <= 1.0:
                t = dt if last else t + step
                x, f0 = y, f1
                self.stats.substeps += 1
                self.stats.last_substep = step
                full = step >= h * (1 - 1e-9)
                proposal = step * self._controller(err, True, remember=full)
                h = proposal if full else max(proposal, h)
            else:
                self.stats.rejected += 1
                h = step * self._controller(err, False)
                self._rejected(x, system, f0)
                if h < 1e-14 * max(dt, 1e-300):
                    raise IntegrationError(
                        f"{self.name}: substep underflow (h = {h:.3g}) in a step of dt = "
                        f"{dt:g}; the forces are not finite or not smooth near the worst cells",
                        worst_cells(err_cells), suggested_dt=None)
        self._h = h
        return x

    def energy_slack(self, n_cells: int, stiffness: float, length: float) -> float:
        """N · k · (rtol · r_e)²: near a minimum, an error δx of a substep raises the
        energy by ½ δxᵀ K δx ≤ k δx² per cell, without any instability."""
        return n_cells * stiffness * (self.rtol * length) ** 2

    def _begin(self, x: np.ndarray, system: System, f0: np.ndarray) -> None:
        """Hook at the start of a development step (refresh estimates)."""

    def _limit(self, h: float) -> float:
        """The largest substep the method may try (stability caps)."""
        return h

    def _rejected(self, x: np.ndarray, system: System, f0: np.ndarray) -> None:
        """Hook after a rejected substep."""

    def _try(self, x: np.ndarray, f0: np.ndarray, h: float, system: System,
             rate: ForceFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError


class BogackiShampine(_Adaptive):
    """RK23: third-order step, second-order embedded error estimate (FSAL)."""

    name = "rk23"

    def _try(self, x, f0, h, system, rate):
        k2 = rate(x + (0.5 * h) * f0)
        k3 = rate(x + (0.75 * h) * k2)
        y = x + h * ((2.0 / 9.0) * f0 + (1.0 / 3.0) * k2 + (4.0 / 9.0) * k3)
        k4 = rate(y)
        err = h * ((-5.0 / 72.0) * f0 + (1.0 / 12.0) * k2 + (1.0 / 9.0) * k3
                   - 0.125 * k4)
        return y, k4, err


@dataclass
class _RKCTable:
    """Coefficients of the s-stage damped second-order RKC method."""

    s: int
    mu_tilde_1: float
    mu: np.ndarray = field(repr=False)
    nu: np.ndarray = field(repr=False)
    mu_tilde: np.ndarray = field(repr=False)
    gamma_tilde: np.ndarray = field(repr=False)


def rkc_table(s: int) -> _RKCTable:
    """Coefficients of damped RKC2 with s ≥ 2 stages (Sommeijer et al. 1998, eq. 2.5)."""
    eps = RKC_DAMPING
    w0 = 1.0 + eps / (s * s)
    t = np.zeros(s + 1)
    dt_ = np.zeros(s + 1)
    ddt = np.zeros(s + 1)
    t[0], t[1], dt_[1] = 1.0, w0, 1.0
    for j in range(2, s + 1):
        t[j] = 2 * w0 * t[j - 1] - t[j - 2]
        dt_[j] = 2 * t[j - 1] + 2 * w0 * dt_[j - 1] - dt_[j - 2]
        ddt[j] = 4 * dt_[j - 1] + 2 * w0 * ddt[j - 1] - ddt[j - 2]
    w1 = dt_[s] / ddt[s]
    b = np.zeros(s + 1)
    b[2:] = ddt[2:] / dt_[2:] ** 2
    b[0] = b[1] = b[2]
    a = 1.0 - b * t
    mu = np.zeros(s + 1)
    nu = np.zeros(s + 1)
    mt = np.zeros(s + 1)
    gt = np.zeros(s + 1)
    for j in range(2, s + 1):
        mu[j] = 2 * b[j] * w0 / b[j - 1]
        nu[j] = -b[j] / b[j - 2]
        mt[j] = 2 * b[j] * w1 / b[j - 1]
        gt[j] = -a[j - 1] * mt[j]
    return _RKCTable(s, b[1] * w1, mu, nu, mt, gt)


class RungeKuttaChebyshev(_Adaptive):
    """RKC2: s-stage stabilised explicit step with s from the spectral radius ρ."""

    name = "rkc"
    max_stages = 200
    refresh_every = 25
    MEMORY = (*_Adaptive.MEMORY, "_rho", "_rho_key", "_rho_age", "_vector")

    def __init__(self, numerics: Any = None) -> None:
        super().__init__(numerics)
        self._rho = 0.0
        self._rho_key: Any = object()
        self._rho_age = 0
        self._vector: np.ndarray | None = None
        self._tables: dict[int, _RKCTable] = {}

    def _estimate(self, x: np.ndarray, system: System, f0: np.ndarray) -> None:
        jac = None
        if system.jacobian is not None:
            jac = system.jacobian(x)
            self.stats.jacobian_evals += 1
        if jac is not None:
            self._rho = gershgorin_radius(jac, system.mobility)
        else:
            rho, self._vector, evals = power_radius(system, x, 20, self._vector, f0)
            self.stats.force_evals += evals
            self._rho = 1.2 * rho
        self._rho_key, self._rho_age = system.key, 0
        self.stats.spectral_radius = self._rho

    def _begin(self, x, system, f0):
        self._rho_age += 1
        if (system.key is None or system.key is not self._rho_key
                or self._rho_age > self.refresh_every):
            self._estimate(x, system, f0)

    def _rejected(self, x, system, f0):
        if self._rho_age > 0:  # re-estimate once after a rejection
            self._estimate(x, system, f0)
            self._rho_age = 0

    def _stages(self, h: float) -> int:
        return max(2, 1 + int(math.sqrt(1.0 + 1.54 * h * self._rho)))

    def _limit(self, h: float) -> float:
        s = self.max_stages - 1
        cap = (s * s - 1.0) / (1.54 * self._rho) if self._rho > 0 else math.inf
        return min(h, cap)

    def _try(self, x, f0, h, system, rate):
        s = min(self._stages(h), self.max_stages)
        self.stats.max_stages = max(self.stats.max_stages, s)
        tab = self._tables.get(s)
        if tab is None:
            tab = self._tables[s] = rkc_table(s)
        y = rkc_step(x, f0, h, rate, tab)
        f1 = rate(y)
        err = 0.8 * (x - y) + (0.4 * h) * (f0 + f1)  # Sommeijer et al.'s estimate, O(h^3)
        return y, f1, err


def rkc_step(x: np.ndarray, f0: np.ndarray, h: float, rate: ForceFn,
             tab: _RKCTable) -> np.ndarray:
    """One s-stage RKC2 step of dx/dt = rate(x) from ``x`` with ``f0 = rate(x)``."""
    y_prev2 = x
    y_prev = x + (tab.mu_tilde_1 * h) * f0
    for j in range(2, tab.s + 1):
        mu, nu = tab.mu[j], tab.nu[j]
        y = ((1.0 - mu - nu) * x + mu * y_prev + nu * y_prev2
             + (tab.mu_tilde[j] * h) * rate(y_prev) + (tab.gamma_tilde[j] * h) * f0)
        y_prev2, y_prev = y_prev, y
    return y_prev


class LinearisedBackwardEuler(Integrator):
    """(Γ/h + K) Δx = F(x) per substep, K = −Σ force_jacobian (SPD), solved by CG."""

    name = "implicit"
    needs_jacobian = True

    def advance(self, x: np.ndarray, system: System, dt: float) -> np.ndarray:
        self.stats.steps += 1
        h = dt / self.substeps
        n, dim = x.shape
        gamma = np.repeat(1.0 / system.mobility, dim)
        for _ in range(self.substeps):
            f = system.force(x)
            self.stats.force_evals += 1
            jac = system.jacobian(x) if system.jacobian is not None else None
            self.stats.jacobian_evals += 1
            if jac is None or jac.nnz == 0:
                x = x + h * system.mobility[:, None] * f
                continue
            damping = gamma / h
            diag = damping - jac.diagonal()
            if not (np.isfinite(diag).all() and (diag > 0).all()):
                raise IntegrationError(
                    "implicit: the Jacobian from force_jacobian has a non-finite or "
                    "positive diagonal (it must be symmetric negative semi-definite)",
                    worst_cells(-diag.reshape(n, dim).min(axis=1)), suggested_dt=None)
            # A = Γ/h − J, applied matrix-free (no sparse sum or format conversion)
            def apply(z: np.ndarray, d: np.ndarray = damping, j: Any = jac) -> np.ndarray:
                return d * z - np.asarray(j @ z)

            dx, iterations, converged = conjugate_gradients(
                apply, f.reshape(-1), 1.0 / diag, self.cg_rtol, self.cg_maxiter)
            self.stats.linear_iterations += iterations
            if dx is None:
                raise IntegrationError("implicit: conjugate gradients broke down (Γ/h − J is "
                                       "not positive definite: force_jacobian must be "
                                       "symmetric negative semi-definite)", [],
                                       suggested_dt=None)
            if not converged:
                self.stats.linear_unconverged += 1
            x = x + dx.reshape(n, dim)
        self.stats.substeps += self.substeps
        self.stats.last_substep = h
        return x


def conjugate_gradients(apply: Callable[[np.ndarray], np.ndarray], b: np.ndarray,
                        inv_diag: np.ndarray, rtol: float, maxiter: int
                        ) -> tuple[np.ndarray | None, int, bool]:
    """Solve A x = b, A SPD, by Jacobi-preconditioned conjugate gradients from x = 0.

    Stops when ‖b − A x‖ ≤ rtol ‖b‖ (scipy's rule). Every iterate is a descent
    direction of the quadratic model, so an unconverged solve is still usable.
    Reductions are numpy sums, not BLAS dot products: on a loaded machine BLAS
    threads waking for each dot of a 10^4-cell vector cost milliseconds.

    Args:
        apply: z (n,) -> A z. b: (n,) right-hand side. inv_diag: (n,) 1 / diag(A).

    Returns:
        (x or None on breakdown, iterations, converged).
    """
    x = np.zeros_like(b)
    r = b.copy()
    limit = rtol * math.sqrt(float(np.sum(b * b)))
    if limit == 0.0:
        return x, 0, True
    z = inv_diag * r
    p = z.copy()
    rz = float(np.sum(r * z))
    for iteration in range(1, maxiter + 1):
        ap = apply(p)
        curvature = float(np.sum(p * ap))
        if not curvature > 0.0:
            return None, iteration, False
        alpha = rz / curvature
        x += alpha * p
        r -= alpha * ap
        if math.sqrt(float(np.sum(r * r))) <= limit:
            return x, iteration, True
        z = inv_diag * r
        rz_new = float(np.sum(r * z))
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x, maxiter, False


#: Integrators by ``numerics.method``.
INTEGRATORS: dict[str, type[Integrator]] = {
    cls.name: cls for cls in (ExplicitEuler, BogackiShampine, RungeKuttaChebyshev,
                              LinearisedBackwardEuler)
}


def integrator_class(numerics: Any) -> type[Integrator]:
    """The class of the integrator named by ``numerics.method`` (default euler)."""
    method = getattr(numerics, "method", "euler")
    try:
        return INTEGRATORS[method]
    except KeyError:
        raise ValueError(f"unknown integration method {method!r}; "
                         f"methods: {', '.join(INTEGRATORS)}") from None


def make_integrator(numerics: Any) -> Integrator:
    """The integrator named by ``numerics.method``, configured from ``numerics``."""
    return integrator_class(numerics)(numerics)
