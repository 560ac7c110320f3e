"""morphogen.integrate on linear systems whose every step can be written down.

For F(x) = −K x the methods' steps are polynomials (or, implicit, a solve) in
z = −h m k: the tests compare each integrator's step, error estimate, step-size
factor and counters with the formulas of the literature, so that a changed
coefficient, comparison or counter in integrate.py fails one of them
(``make mutants``, docs/reliability.md).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.polynomial import chebyshev

from morphogen import integrate, kernels
from morphogen.genome import Numerics
from morphogen.integrate import (
    INTEGRATORS,
    BogackiShampine,
    ExplicitEuler,
    IntegrationError,
    Integrator,
    LinearisedBackwardEuler,
    RungeKuttaChebyshev,
    Stats,
    System,
    cell_error,
    conjugate_gradients,
    gershgorin_radius,
    make_integrator,
    power_radius,
    rkc_step,
    rkc_table,
    stability_estimate,
    worst_cells,
)


def linear(stiffness, mobility=None, jacobian=True, key=None) -> System:
    """dx/dt = −M K x for (N, 1) positions, K = diag(stiffness) (or a matrix)."""
    k = np.atleast_2d(np.diag(stiffness) if np.ndim(stiffness) == 1 else stiffness)
    k = np.asarray(k, dtype=np.float64)
    m = np.ones(len(k)) if mobility is None else np.asarray(mobility, dtype=np.float64)
    return System(force=lambda x: -(k @ x), mobility=m,
                  jacobian=(lambda x: sp.csr_matrix(-k)) if jacobian else None, key=key)


def numerics(**values) -> SimpleNamespace:
    return SimpleNamespace(**{**Numerics().model_dump(), **values})


def test_cell_errors_are_the_norms_of_each_cells_vector():
    np.testing.assert_allclose(cell_error(np.array([[3.0, 4.0], [0, 0], [1, 0]])), [5, 0, 1])


def test_worst_cells_are_the_largest_first_nan_before_all():
    assert worst_cells(np.array([1.0, np.nan, 3.0, 2.0]), 2) == [1, 2]
    assert worst_cells(np.array([1.0, 3.0]), 10) == [1, 0]
    assert worst_cells(np.array([2.0, 5.0, 2.0, 0.5]), 3) == [1, 0, 2]
    assert worst_cells(np.array([])) == []
    assert worst_cells(np.arange(20.0)) == list(range(19, 9, -1))
    assert worst_cells(np.array([3.0, 9.0, 1.0, 7.0]), 1) == [1]
    shuffled = np.random.default_rng(5).permutation(50).astype(np.float64)
    assert worst_cells(shuffled, 10) == [int(np.flatnonzero(shuffled == k)[0])
                                         for k in range(49, 39, -1)]


def test_gershgorin_bounds_each_row_by_its_cells_mobility():
    jac = sp.csr_matrix(np.array([[-2, 1, 0, 0], [1, -3, 0, 1], [0, 0, -1, 0],
                                  [0, 1, 0, -4.0]]))
    # rows 3, 5 (cell 0, mobility 1) and 1, 5 (cell 1, mobility 0.5)
    assert gershgorin_radius(jac, np.array([1.0, 0.5])) == 5.0
    assert gershgorin_radius(jac, np.array([0.5, 1.0])) == 5.0
    assert gershgorin_radius(jac, np.array([0.5, 0.25])) == 2.5
    assert gershgorin_radius(sp.csr_matrix((0, 0)), np.zeros(0)) == 0.0
    # the largest row sum is on the slow cell: each row is weighed by its own cell's mobility
    rows = sp.csr_matrix(np.diag([-1.0, -2.0, -3.0, -8.0]))
    assert gershgorin_radius(rows, np.array([1.0, 0.25])) == 2.0


def test_the_power_iteration_starts_from_a_fixed_vector():
    v = integrate._start_vector((3, 2))
    assert v.shape == (3, 2)
    i = np.arange(6)
    np.testing.assert_array_equal(v.reshape(-1), np.sin(1.0 + i * 0.7548776662)
                                  + 0.3 * np.cos(i * 2.3))


def test_power_iteration_finds_the_spectral_radius_from_below():
    system = linear([1.0, 2.0, 5.0])
    x = np.ones((3, 1))
    rho, v, evals = power_radius(system, x, iterations=200)
    assert 5.0 * 0.97 < rho <= 5.0 * (1 + 1e-6)
    assert 3 <= evals < 201 and v.shape == (3, 1)
    # one iteration: |K v0| / |v0| for the start vector, one evaluation more for F(x)
    start = integrate._start_vector((3, 1))
    once, _, evals = power_radius(system, x, iterations=1)
    assert once == pytest.approx(np.linalg.norm([1, 2, 5] * start[:, 0])
                                 / np.linalg.norm(start), rel=1e-5)
    assert evals == 2
    assert power_radius(system, x, 1, f0=system.force(x))[2] == 1
    # a start of the right shape is used (and not changed); a zero or foreign one is not
    mine = np.array([[0.0], [0.0], [1.0]])
    assert power_radius(system, x, 1, start=mine)[0] == pytest.approx(5.0, rel=1e-5)
    assert mine[2, 0] == 1.0
    assert power_radius(system, x, 1, start=np.zeros((3, 1)))[0] == pytest.approx(once)
    assert power_radius(system, x, 1, start=np.ones((2, 1)))[0] == pytest.approx(once)
    # the mobility scales the rate; the step of the differences follows the positions
    assert power_radius(linear([1.0, 2.0, 5.0], [1, 1, 0.5]), x, 200)[0] == pytest.approx(
        2.5, rel=0.03)
    far = power_radius(system, 1e9 * x, 200)[0]
    assert far == pytest.approx(5.0, rel=0.03)


def alternating(a: float, b: float, jacobian: bool) -> System:
    """dx/dt = K x, K = [[0, a], [b, 0]]: K² = ab I, so |K v| alternates between r and
    ab / r for a unit v and a power iteration never settles (unless r² = ab)."""
    k = np.array([[0.0, a], [b, 0.0]])
    return System(force=lambda x: k @ x, mobility=np.ones(2),
                  jacobian=(lambda x: sp.csr_matrix(k)) if jacobian else None)


def _alternating_norms(a: float, b: float) -> tuple[float, float]:
    v = integrate._start_vector((2, 1))[:, 0]
    r1 = float(np.linalg.norm(np.array([[0, a], [b, 0]]) @ (v / np.linalg.norm(v))))
    return r1, a * b / r1


def test_power_iteration_runs_its_iterations_until_two_estimates_agree_within_1_percent():
    # diag(1, 5) from (1, 1): estimates 3.606, 4.907, 4.996, 4.9998: the 4th is within 1 %
    system = linear([1.0, 5.0])
    x = np.zeros((2, 1))
    start = np.ones((2, 1))
    rho, _, evals = power_radius(system, x, 50, start=start, f0=system.force(x))
    assert evals == 4
    assert rho == pytest.approx(math.sqrt((1 + 5 ** 8) / (1 + 5 ** 6)), rel=1e-6)
    # a rate whose estimates alternate runs every iteration (20 by default)
    r1, r2 = _alternating_norms(4.0, 1.0)
    assert abs(r1 - r2) > 0.1 * r2
    never = alternating(4.0, 1.0, jacobian=False)
    rho, _, evals = power_radius(never, np.zeros((2, 1)))
    assert evals == 21 and rho == pytest.approx(r2, rel=1e-6)
    assert power_radius(never, np.zeros((2, 1)), 7)[0] == pytest.approx(r1, rel=1e-6)
    # the rule is relative: the same system scaled by 0.1 stops at the same iteration
    small = linear([0.1, 0.5])
    assert power_radius(small, x, 50, start=start, f0=small.force(x))[2] == 4
    # a zero rate: every estimate is 0 and the iteration never counts as converged
    still = System(force=lambda x: np.zeros_like(x), mobility=np.ones(2))
    assert power_radius(still, np.ones((2, 1)), 5)[::2] == (0.0, 6)


def test_power_iteration_differences_are_small_steps_of_a_nonlinear_rate():
    cubic = System(force=lambda x: -(x ** 3), mobility=np.ones(3))
    x = np.full((3, 1), 2.0)  # the Jacobian is -3 x² = -12 everywhere
    assert power_radius(cubic, x, 30)[0] == pytest.approx(12.0, rel=1e-4)


def test_the_power_iteration_stops_at_non_finite_rates():
    blows = System(force=lambda x: np.where(x == 1.0, 0.0, np.inf), mobility=np.ones(2))
    rho, _, evals = power_radius(blows, np.ones((2, 1)), iterations=10)
    assert rho == 0.0 and evals == 2


def test_stability_estimates_of_the_explicit_methods():
    stiff = np.array([[3.0, 1.0], [1.0, 1.0]])  # eigenvalues 2 ± √2; rows 4 and 2
    rho = 2 + math.sqrt(2)
    est = stability_estimate(linear(stiff), np.ones((2, 1)))
    assert est["spectral_radius"] == pytest.approx(rho, rel=1e-9)
    assert est["gershgorin_radius"] == 4.0
    assert est["dt_euler"] == pytest.approx(2.0 / rho, rel=1e-9)
    assert est["dt_euler_safe"] == 0.5
    assert est["dt_rk23"] == pytest.approx(2.51 / rho, rel=1e-9)
    free = stability_estimate(linear(stiff, jacobian=False), np.ones((2, 1)), iterations=60)
    assert free["spectral_radius"] == pytest.approx(rho, rel=0.02)
    assert free["gershgorin_radius"] is None and free["dt_euler_safe"] is None
    assert stability_estimate(linear(stiff), np.zeros((0, 1))) == {
        "spectral_radius": 0.0, "gershgorin_radius": None, "dt_euler": None,
        "dt_euler_safe": None, "dt_rk23": None}
    still = stability_estimate(linear(np.zeros((2, 2))), np.ones((2, 1)))
    assert still["dt_euler"] is None and still["dt_rk23"] is None
    none = stability_estimate(linear(stiff), np.ones((2, 1)), iterations=0)
    assert none["spectral_radius"] == 0.0 and none["dt_euler"] is None


def test_stability_estimates_iterate_30_times_on_the_jacobian_or_as_asked():
    r1, r2 = _alternating_norms(4.0, 1.0)  # J = −K: the same norms
    jac = System(force=lambda x: x, mobility=np.ones(2),
                 jacobian=lambda x: sp.csr_matrix(-np.array([[0.0, 4.0], [1.0, 0.0]])))
    x = np.zeros((2, 1))
    assert stability_estimate(jac, x)["spectral_radius"] == pytest.approx(r2, rel=1e-9)
    assert stability_estimate(jac, x, 7)["spectral_radius"] == pytest.approx(r1, rel=1e-9)
    free = alternating(4.0, 1.0, jacobian=False)
    assert stability_estimate(free, x, 31)["spectral_radius"] == pytest.approx(r1, rel=1e-6)
    # estimates below 1 are normalised too
    small = stability_estimate(linear([0.1, 0.5]), np.ones((2, 1)))
    assert small["spectral_radius"] == pytest.approx(0.5, rel=1e-6)


def test_integrators_read_their_settings_with_the_schemas_defaults():
    defaults = Numerics()
    plain = Integrator()
    assert (plain.substeps, plain.rtol, plain.max_substeps, plain.cg_rtol, plain.cg_maxiter) \
        == (defaults.substeps, defaults.rtol, defaults.max_substeps, defaults.cg_rtol,
            defaults.cg_maxiter)
    mine = Integrator(SimpleNamespace(substeps=3, rtol=0.5, max_substeps=7, cg_rtol=1e-3,
                                      cg_maxiter=9))
    assert (mine.substeps, mine.rtol, mine.max_substeps, mine.cg_rtol, mine.cg_maxiter) == (
        3, 0.5, 7, 1e-3, 9)
    assert Integrator(SimpleNamespace(substeps=0)).substeps == 1
    assert Integrator().energy_slack(10, 2.0, 1.0) == 0.0
    assert BogackiShampine(numerics(rtol=0.01)).energy_slack(10, 2.0, 3.0) == pytest.approx(
        10 * 2.0 * 0.03 ** 2)


def test_make_integrator_by_name():
    for name, cls in INTEGRATORS.items():
        assert type(make_integrator(numerics(method=name))) is cls
    assert type(make_integrator(SimpleNamespace())) is ExplicitEuler
    with pytest.raises(ValueError, match=r"^unknown integration method 'rk4'; methods: "
                       r"euler, rk23, rkc, implicit$"):
        make_integrator(SimpleNamespace(method="rk4"))


def test_stats_give_json_without_nans():
    stats = Stats(steps=2, last_substep=0.5)
    assert stats.as_dict() == {"steps": 2, "substeps": 0, "rejected": 0, "force_evals": 0,
                               "jacobian_evals": 0, "linear_iterations": 0,
                               "linear_unconverged": 0, "max_stages": 0,
                               "last_substep": 0.5, "spectral_radius": None}
    error = IntegrationError("m", [3, 1], 0.25)
    assert (str(error), error.cells, error.suggested_dt) == ("m", [3, 1], 0.25)


def test_explicit_euler_takes_equal_substeps():
    euler = ExplicitEuler(numerics(substeps=4))
    x = euler.advance(np.array([[1.0], [2.0]]), linear([1.0, 2.0], [1.0, 0.5]), 1.0)
    np.testing.assert_allclose(x[:, 0], [(1 - 0.25) ** 4, 2 * (1 - 0.25) ** 4])
    s = euler.stats
    assert (s.steps, s.substeps, s.force_evals, s.last_substep) == (1, 4, 4, 0.25)
    euler.advance(x, linear([1.0, 2.0]), 0.5)
    assert (s.steps, s.substeps, s.force_evals, s.last_substep) == (2, 8, 8, 0.125)


def test_the_euler_substep_is_x_plus_h_m_f_on_either_path(monkeypatch):
    rng = np.random.default_rng(2)
    x0 = rng.normal(size=(5, 3))
    mobility = rng.uniform(0.5, 2.0, 5)
    stiff = np.diag(rng.uniform(0.5, 3.0, 5))
    want, h = x0.copy(), 0.3 / 3
    for _ in range(3):
        want = want + h * mobility[:, None] * -(stiff @ want)
    paths = [False, True] if kernels.exact_available() else [False]
    for compiled in paths:  # numpy, then the compiled loop (when numba is there)
        monkeypatch.setattr(kernels, "enabled", lambda n, on=compiled: on)
        got = ExplicitEuler(numerics(substeps=3)).advance(x0, linear(stiff, mobility), 0.3)
        np.testing.assert_array_equal(got, want, err_msg=f"compiled={compiled}")


def test_bogacki_shampine_is_the_third_order_pair_with_its_embedded_estimate():
    lam, h, x = -2.0, 0.3, np.array([[1.5]])
    system = linear([-lam])
    rk = BogackiShampine()
    rate = rk._counted(system)
    f0 = rate(x)
    y, f1, err = rk._try(x, f0, h, system, rate)
    z = lam * h
    assert y[0, 0] == pytest.approx(x[0, 0] * (1 + z + z * z / 2 + z ** 3 / 6), rel=1e-13)
    np.testing.assert_allclose(f1, lam * y, rtol=1e-13)
    k1 = lam * x
    k2 = lam * (x + 0.5 * h * k1)
    k3 = lam * (x + 0.75 * h * k2)
    k4 = lam * y
    second = x + h * (7 / 24 * k1 + 1 / 4 * k2 + 1 / 3 * k3 + 1 / 8 * k4)
    np.testing.assert_allclose(err, y - second, rtol=1e-10)
    assert rk.stats.force_evals == 4


def test_the_step_size_factor_is_pi_control_clamped():
    rk = BogackiShampine()
    assert rk._controller(0.5, True) == pytest.approx(0.9 * 0.5 ** (-0.7 / 3))
    assert rk._err_old == 0.5
    assert rk._controller(0.01, True) == pytest.approx(
        0.9 * 0.01 ** (-0.7 / 3) * 0.5 ** (0.4 / 3))
    assert rk._err_old == 0.1  # floored
    assert rk._controller(0.0, True) == 5.0  # clamped (err floored at 1e-10)
    assert rk._controller(1e6, True, remember=False) == 0.2
    assert rk._err_old == 0.1  # not remembered
    rk._err_old = 1.0
    assert rk._controller(1e-3, True) == pytest.approx(0.9 * 1e-3 ** (-0.7 / 3))
    # rejections: I control within [0.2, 0.9]; the next accepted factor is at most 1
    assert rk._controller(8.0, False) == pytest.approx(0.45)
    assert rk._controller(1.01, False) == pytest.approx(0.9 * 1.01 ** (-1 / 3))
    assert rk._controller(0.5, False) == 0.9
    assert rk._controller(1e3, False) == 0.2
    assert rk._controller(1e-3, True) == 1.0
    assert rk._controller(1e-3, True) > 1.0  # once past the rejection
    assert rk._controller(math.inf, True) == 0.2 and rk._controller(1e-3, True) == 1.0
    assert rk._controller(math.nan, False) == 0.2


def test_adaptive_steps_meet_the_tolerance_and_count_their_work():
    rk = BogackiShampine(numerics(rtol=1e-6))
    system = linear([1.0, 4.0])
    x0 = np.array([[1.0], [1.0]])
    x = rk.advance(x0, system, 1.0)
    np.testing.assert_allclose(x[:, 0], np.exp([-1.0, -4.0]), atol=1e-5)
    s = rk.stats
    assert s.steps == 1 and s.substeps >= 10
    assert s.force_evals == 1 + 3 * (s.substeps + s.rejected)
    assert 0 < s.last_substep < 0.2 and rk._h is not None
    # the next step starts from the last substep size, not from dt
    before = s.substeps
    rk.advance(x, system, 1.0)
    assert s.substeps - before <= before + 1 and s.steps == 2


def test_the_tolerance_is_rtol_times_the_length_scale():
    counts = []
    for length in (0.25, 1.0, 4.0):
        rk = BogackiShampine(numerics(rtol=1e-4))
        system = linear([1.0, 4.0])
        system.length = length
        rk.advance(np.ones((2, 1)), system, 1.0)
        counts.append(rk.stats.substeps)
    assert counts[0] > counts[1] > counts[2]


def test_max_substeps_counts_every_try():
    system = linear([1.0, 4.0])
    free = BogackiShampine(numerics(rtol=1e-5))
    free.advance(np.ones((2, 1)), system, 1.0)
    tries = free.stats.substeps + free.stats.rejected
    exact = BogackiShampine(numerics(rtol=1e-5, max_substeps=tries))
    exact.advance(np.ones((2, 1)), system, 1.0)
    assert exact.stats.substeps == free.stats.substeps
    with pytest.raises(IntegrationError, match=f"more than {tries - 1} substeps"):
        BogackiShampine(numerics(rtol=1e-5, max_substeps=tries - 1)).advance(
            np.ones((2, 1)), system, 1.0)
    with pytest.raises(IntegrationError, match="more than 0 substeps") as error:
        BogackiShampine(SimpleNamespace(max_substeps=0)).advance(np.ones((2, 1)), system, 1.0)
    assert error.value.cells == [0, 1]  # no error measured yet: every cell, in order


def test_rkc_estimates_from_the_steps_own_first_rate():
    never = alternating(4.0, 1.0, jacobian=False)  # F(0) = 0: one substep is exact
    rkc = RungeKuttaChebyshev()
    rkc.advance(np.zeros((2, 1)), never, 1e-3)
    # F(x) once, 20 power iterations reusing it, one 2-stage substep (2 rates)
    assert (rkc.stats.substeps, rkc.stats.rejected, rkc.stats.force_evals) == (1, 0, 23)


def test_an_adaptive_step_ends_exactly_at_dt_without_a_sliver():
    rk = BogackiShampine(numerics(rtol=0.5))
    rk._h = 0.6
    x = rk.advance(np.array([[1.0]]), linear([0.1]), 1.0)
    # 0.6 would leave 0.4 < 2 h: the step is split into two halves
    assert rk.stats.substeps == 2 and rk.stats.last_substep == pytest.approx(0.5)
    assert x[0, 0] == pytest.approx(math.exp(-0.1), rel=1e-4)
    rk = BogackiShampine(numerics(rtol=0.5))
    rk.advance(np.array([[1.0]]), linear([0.1]), 0.25)
    assert rk.stats.substeps == 1 and rk.stats.last_substep == 0.25


def test_a_full_substep_is_remembered_by_the_controller_a_split_one_is_not():
    rk = BogackiShampine(numerics(rtol=0.5))
    rk._h = 0.25  # four full substeps of h (the error tiny: its memory floored at 0.1)
    rk.advance(np.array([[1.0]]), linear([0.1]), 1.0)
    assert rk._err_old == 0.1
    split = BogackiShampine(numerics(rtol=0.5))
    split._h = 0.6  # two halves, each shorter than h: not remembered
    split.advance(np.array([[1.0]]), linear([0.1]), 1.0)
    assert split._err_old == 1.0 and split._h >= 0.6


def test_an_adaptive_step_of_no_cells():
    rk = BogackiShampine()
    empty = System(force=lambda x: x, mobility=np.zeros(0))
    assert rk.advance(np.zeros((0, 3)), empty, 1.0).shape == (0, 3)
    assert rk.stats.substeps == 1 and rk._h == 5.0  # no error: the step may grow fivefold


def test_too_many_substeps_name_the_other_methods():
    rk = BogackiShampine(numerics(max_substeps=2, rtol=1e-9))
    with pytest.raises(IntegrationError, match=r"^rk23 needed more than 2 substeps .* in one "
                       r"step of dt = 1 at rtol = 1e-09: too stiff or too tight for it; use "
                       r"method rkc or implicit, or raise development.numerics.max_substeps or "
                       r"development.numerics.rtol$") as error:
        rk.advance(np.array([[1.0], [3.0]]), linear([1.0, 50.0]), 1.0)
    assert error.value.cells == [1, 0] and error.value.suggested_dt is None
    rkc = RungeKuttaChebyshev(numerics(max_substeps=1, rtol=1e-9))
    with pytest.raises(IntegrationError, match="use method implicit, or"):
        rkc.advance(np.array([[1.0]]), linear([50.0]), 1.0)


def test_a_substep_that_is_not_finite_is_rejected_even_with_a_finite_error():
    class Blows(BogackiShampine):
        def _try(self, x, f0, h, system, rate):
            y, f1, err = super()._try(x, f0, h, system, rate)
            return np.full_like(y, np.inf), f1, err  # the estimate says nothing of it

    with pytest.raises(IntegrationError, match="substep underflow"):
        Blows().advance(np.ones((2, 1)), linear([1.0, 2.0]), 1.0)


class Scripted(BogackiShampine):
    """A method whose substeps stay put and report the errors of ``errors`` in turn
    (then 0.95), recording the substeps it is asked to try."""

    def __init__(self, errors, **values):
        super().__init__(numerics(rtol=1.0, **values))
        self.errors, self.tried = list(errors), []

    def _try(self, x, f0, h, system, rate):
        self.tried.append(h)
        err = self.errors.pop(0) if self.errors else 0.95
        return x.copy(), f0, np.full_like(x, err)  # one 1-d cell: its error is err


def test_a_rejection_shrinks_the_substep_by_i_control():
    rk = Scripted([4.0, 0.0])
    rk._h = 0.25
    rk.advance(np.ones((1, 1)), linear([1.0]), 1.0)
    assert rk.tried[:2] == [0.25, pytest.approx(0.25 * 0.9 * 4.0 ** (-1 / 3))]


def test_after_a_full_substep_the_proposal_is_taken_after_a_split_one_the_larger():
    shrinking = Scripted([], max_substeps=100)
    shrinking._h = 0.1  # full substeps at an error of 0.95: each proposes less
    shrinking.advance(np.ones((1, 1)), linear([1.0]), 1.0)
    assert shrinking.tried[1] < shrinking.tried[0] == 0.1
    split = Scripted([])
    split._h = 0.6  # two halves of 0.5, neither full: h stays 0.6
    split.advance(np.ones((1, 1)), linear([1.0]), 1.0)
    assert split.tried == [0.5, 0.5] and split._h == 0.6


def test_the_underflow_bound_is_relative_to_the_step():
    bad = System(force=lambda x: np.full_like(x, np.nan), mobility=np.ones(1))
    counts = []
    for dt in (0.01, 1.0, 100.0):
        rk = BogackiShampine()
        with pytest.raises(IntegrationError, match="substep underflow"):
            rk.advance(np.ones((1, 1)), bad, dt)
        counts.append(rk.stats.rejected)
    assert counts[0] == counts[1] == counts[2] > 10


def test_a_force_that_is_never_finite_underflows_the_substep():
    bad = System(force=lambda x: np.full_like(x, np.nan), mobility=np.ones(3))
    with pytest.raises(IntegrationError, match=r"^rk23: substep underflow \(h = .*\) in a "
                       r"step of dt = 1; the forces are not finite") as error:
        BogackiShampine().advance(np.ones((3, 1)), bad, 1.0)
    assert error.value.cells == [0, 1, 2]


def _rkc_amplification(s: int, z: float) -> float:
    """a_s + b_s T_s(w0 + w1 z), Sommeijer, Shampine & Verwer (1998), eq. 2.5."""
    w0 = 1 + (2 / 13) / s ** 2
    t = chebyshev.Chebyshev.basis(s)
    d1, d2 = t.deriv(1), t.deriv(2)
    w1 = d1(w0) / d2(w0)
    b = d2(w0) / d1(w0) ** 2
    return 1 - b * t(w0) + b * t(w0 + w1 * z)


@pytest.mark.parametrize("s", [2, 3, 5, 9])
def test_rkc_steps_are_the_damped_chebyshev_polynomial(s):
    tab = rkc_table(s)
    assert tab.s == s
    for z in (-0.1, -1.0, -0.6 * (s * s - 1)):
        x = np.array([[2.0]])
        y = rkc_step(x, z * x, 1.0, lambda v, z=z: z * v, tab)
        assert y[0, 0] == pytest.approx(2 * _rkc_amplification(s, z), rel=1e-9, abs=1e-12)
    small = rkc_step(np.array([[1.0]]), np.array([[-1e-3]]), 1.0, lambda v: -1e-3 * v, tab)
    assert small[0, 0] == pytest.approx(1 - 1e-3 + 0.5e-6, abs=1e-9)


def test_rkc_chooses_its_stages_and_caps_the_substep_by_rho():
    rkc = RungeKuttaChebyshev()
    rkc._rho = 100.0
    assert rkc._stages(1.0) == 1 + int(math.sqrt(155.0)) == 13
    assert rkc._stages(0.0) == 2
    assert rkc._limit(1e9) == pytest.approx((199 ** 2 - 1) / 154.0)
    assert rkc._limit(0.5) == 0.5
    rkc._rho = 0.5
    assert rkc._limit(1e9) == pytest.approx((199 ** 2 - 1) / 0.77)
    rkc._rho = 0.0
    assert rkc._limit(1e9) == 1e9 and rkc._stages(5.0) == 2


def test_rkc_estimates_rho_when_the_links_change_and_every_25_steps():
    key = object()
    system = linear([1.0, 4.0], key=key)
    rkc = RungeKuttaChebyshev()
    x = np.ones((2, 1))
    rkc.advance(x, system, 0.1)
    assert rkc._rho == 4.0 and rkc.stats.spectral_radius == 4.0  # Gershgorin, exact here
    assert rkc.stats.jacobian_evals == 1 and rkc._rho_key is key and rkc._rho_age == 0
    for _ in range(25):
        rkc.advance(x, system, 0.1)
    assert rkc.stats.jacobian_evals == 1 and rkc._rho_age == 25
    rkc.advance(x, system, 0.1)
    assert rkc.stats.jacobian_evals == 2 and rkc._rho_age == 0
    rkc.advance(x, linear([1.0, 4.0], key=object()), 0.1)
    assert rkc.stats.jacobian_evals == 3
    rkc.advance(x, linear([1.0, 4.0]), 0.1)  # no key: every step
    rkc.advance(x, linear([1.0, 4.0]), 0.1)
    assert rkc.stats.jacobian_evals == 5
    free = RungeKuttaChebyshev()
    free.advance(x, linear([1.0, 4.0], jacobian=False, key=key), 0.1)
    assert free._rho == pytest.approx(1.2 * 4.0, rel=0.03) and free.stats.jacobian_evals == 0
    assert free._vector is not None and free.stats.force_evals > 3


def test_rkc_starts_each_estimate_from_its_last_vector():
    rkc = RungeKuttaChebyshev()
    system = linear([1.0, 5.0], jacobian=False)
    x = np.zeros((2, 1))
    rkc._estimate(x, system, system.force(x))
    first = rkc.stats.force_evals
    rkc._estimate(x, system, system.force(x))
    # from the converged vector the next two estimates agree at once
    assert first > 2 and rkc.stats.force_evals - first == 2


def test_rkc_re_estimates_once_after_a_rejection():
    rkc = RungeKuttaChebyshev()
    system = linear([1.0], key="k")
    rkc._estimate(np.ones((1, 1)), system, None)
    assert rkc.stats.jacobian_evals == 1
    rkc._rho_age = 3
    rkc._rejected(np.ones((1, 1)), system, None)
    assert rkc.stats.jacobian_evals == 2 and rkc._rho_age == 0
    rkc._rejected(np.ones((1, 1)), system, None)
    assert rkc.stats.jacobian_evals == 2
    rkc._rho_age = 1  # one step since the estimate
    rkc._rejected(np.ones((1, 1)), system, None)
    assert rkc.stats.jacobian_evals == 3
    # without a Jacobian the re-estimate reuses the step's rate F(x): 20 evaluations
    free = RungeKuttaChebyshev()
    never = alternating(4.0, 1.0, jacobian=False)
    x = np.zeros((2, 1))
    free._rho_age = 2
    free._rejected(x, never, never.force(x))
    assert free.stats.force_evals == 20
    free._begin(x, never, never.force(x))  # no key: a new estimate, from the same F(x)
    assert free.stats.force_evals == 40


def test_the_rkc_error_estimate_and_stage_count():
    rkc = RungeKuttaChebyshev()
    system = linear([30.0], key="k")
    rkc._estimate(np.ones((1, 1)), system, None)
    rate = rkc._counted(system)
    x = np.array([[1.0]])
    f0 = rate(x)
    y, f1, err = rkc._try(x, f0, 0.5, system, rate)
    s = rkc._stages(0.5)
    assert rkc.stats.max_stages == s == 1 + int(math.sqrt(1 + 1.54 * 0.5 * 30))
    assert y[0, 0] == pytest.approx(_rkc_amplification(s, -15.0), rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(f1, -30.0 * y)
    np.testing.assert_allclose(err, 0.8 * (x - y) + 0.2 * (f0 + f1))
    assert set(rkc._tables) == {s}
    rkc.max_stages = 3
    rkc._try(x, f0, 0.5, system, rate)
    assert set(rkc._tables) == {s, 3}


def test_rkc_computes_the_table_of_a_stage_count_once(monkeypatch):
    made = []
    monkeypatch.setattr(integrate, "rkc_table", lambda s: made.append(s) or rkc_table(s))
    rkc = RungeKuttaChebyshev()
    system = linear([30.0], key="k")
    rkc._estimate(np.ones((1, 1)), system, None)
    rate = rkc._counted(system)
    x = np.array([[1.0]])
    for _ in range(3):
        rkc._try(x, rate(x), 0.5, system, rate)
    assert made == [rkc._stages(0.5)]


def test_implicit_euler_solves_the_linearised_step():
    stiff = np.array([[3.0, 1.0], [1.0, 2.0]])
    mobility = np.array([1.0, 0.5])
    x0 = np.array([[1.0], [-2.0]])
    implicit = LinearisedBackwardEuler(numerics(substeps=2, cg_rtol=1e-12))
    x = implicit.advance(x0.copy(), linear(stiff, mobility), 1.0)
    want = x0[:, 0]
    for _ in range(2):  # (Γ/h + K) Δx = −K x
        want = want + np.linalg.solve(np.diag(1 / mobility) / 0.5 + stiff, -stiff @ want)
    np.testing.assert_allclose(x[:, 0], want, rtol=1e-10)
    s = implicit.stats
    assert (s.steps, s.substeps, s.force_evals, s.jacobian_evals, s.last_substep) == (
        1, 2, 2, 2, 0.5)
    assert s.linear_iterations == 4 and s.linear_unconverged == 0  # 2 per 2 x 2 solve
    loose = LinearisedBackwardEuler(numerics(substeps=2, cg_maxiter=1, cg_rtol=1e-12))
    loose.advance(x0.copy(), linear(stiff, mobility), 1.0)
    assert loose.stats.linear_unconverged == 2 and loose.stats.linear_iterations == 2
    # cells without links between them: the Jacobi preconditioner solves at once
    apart = LinearisedBackwardEuler(numerics(substeps=3, cg_rtol=1e-12))
    apart.advance(x0.copy(), linear([1.0, 4.0], mobility), 1.0)
    assert apart.stats.linear_iterations == 3


def test_implicit_euler_without_a_jacobian_steps_explicitly_and_refuses_a_bad_one():
    implicit = LinearisedBackwardEuler()
    x = implicit.advance(np.array([[1.0]]), linear([2.0], jacobian=False), 0.25)
    assert x[0, 0] == 0.5
    twice = LinearisedBackwardEuler(numerics(substeps=2))
    x = twice.advance(np.array([[1.0]]), linear([2.0], [0.5], jacobian=False), 1.0)
    assert x[0, 0] == 0.5 * 0.5  # two explicit substeps of h = 0.5 at mobility 0.5
    assert twice.stats.steps == 1
    twice.advance(x, linear([2.0], jacobian=False), 1.0)
    assert twice.stats.steps == 2 and twice.stats.substeps == 4
    # one non-zero entry is a Jacobian: (γ/h + k) Δx = −k x
    one = LinearisedBackwardEuler(numerics(cg_rtol=1e-12))
    assert one.advance(np.array([[1.0]]), linear([2.0]), 1.0)[0, 0] == pytest.approx(1 / 3)
    # a loose body (mobility 4) and a soft spring: diag(Γ/h + K) = 0.25 + 0.5 < 1 is fine
    soft = one.advance(np.array([[1.0]]), linear([0.5], [4.0]), 1.0)
    assert soft[0, 0] == pytest.approx(1 - 0.5 / 0.75)
    empty = System(force=lambda x: -x, mobility=np.ones(1),
                   jacobian=lambda x: sp.csr_matrix((1, 1)))
    assert implicit.advance(np.array([[1.0]]), empty, 0.25)[0, 0] == 0.75
    wrong = linear(np.array([[-5.0, 0.0], [0.0, 1.0]]))  # J positive: not a descent
    with pytest.raises(IntegrationError, match=r"^implicit: the Jacobian from force_jacobian "
                       r"has a non-finite or positive diagonal \(it must be symmetric "
                       r"negative semi-definite\)$") as error:
        implicit.advance(np.ones((2, 1)), wrong, 1.0)
    assert error.value.cells == [0, 1] and error.value.suggested_dt is None
    edge = linear(np.array([[-1.0]]))  # Γ/h − J = 1 − 1: zero is not positive
    with pytest.raises(IntegrationError, match="positive diagonal"):
        implicit.advance(np.ones((1, 1)), edge, 1.0)
    indefinite = linear(np.array([[1.0, 3.0], [3.0, 1.0]]))
    with pytest.raises(IntegrationError, match=r"^implicit: conjugate gradients broke down "
                       r"\(Γ/h − J is not positive definite: force_jacobian must be symmetric "
                       r"negative semi-definite\)$") as error:
        LinearisedBackwardEuler(numerics(cg_rtol=1e-12)).advance(
            np.array([[1.0], [-1.0]]), indefinite, 10.0)
    assert error.value.cells == [] and error.value.suggested_dt is None


def test_conjugate_gradients_edges():
    a = np.diag([1.0, 4.0, 9.0])
    b = np.array([1.0, 2.0, 3.0])
    x, iterations, converged = conjugate_gradients(lambda z: a @ z, b, 1 / np.diag(a), 1e-12,
                                                   50)
    # the Jacobi preconditioner makes a diagonal system one iteration
    np.testing.assert_allclose(x, [1.0, 0.5, 1 / 3])
    assert (iterations, converged) == (1, True)
    assert conjugate_gradients(lambda z: a @ z, np.zeros(3), np.ones(3), 1e-3, 5)[1:] == (0, True)
    assert conjugate_gradients(lambda z: -z, b, np.ones(3), 1e-3, 5) == (None, 1, False)
    full = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])
    x, iterations, converged = conjugate_gradients(lambda z: full @ z, b, np.ones(3), 1e-12, 1)
    assert (iterations, converged) == (1, False)
    x, iterations, converged = conjugate_gradients(lambda z: full @ z, b, np.ones(3), 1e-12, 10)
    np.testing.assert_allclose(full @ x, b, rtol=1e-10)
    assert converged and iterations == 3
    x, iterations, converged = conjugate_gradients(lambda z: full @ z, b, np.ones(3), 1e-12, 3)
    assert converged and iterations == 3
    one = conjugate_gradients(lambda z: full @ z, b, np.ones(3), 1e-12, 1)[0]
    np.testing.assert_allclose(one, (b @ b) / (b @ full @ b) * b)  # the first CG step
    assert conjugate_gradients(lambda z: 0 * z, b, np.ones(3), 1e-3, 5) == (None, 1, False)
    loose = conjugate_gradients(lambda z: full @ z, b, np.ones(3), 0.5, 10)
    assert loose[2] and loose[1] < 3
    assert np.linalg.norm(full @ loose[0] - b) <= 0.5 * np.linalg.norm(b)


def test_integrator_memory_round_trips_and_ties_the_estimate_to_the_graph():
    key = object()
    rkc = RungeKuttaChebyshev()
    rkc.advance(np.ones((2, 1)), linear([1.0, 4.0], jacobian=False, key=key), 0.1)
    memory = rkc.memory(key)
    assert memory["scalars"]["_rho_key"] is True
    assert memory["scalars"]["_rho"] == rkc._rho and memory["scalars"]["_h"] == rkc._h
    assert memory["arrays"]["_vector"] == rkc._vector.tolist()
    assert memory["stats"]["force_evals"] == rkc.stats.force_evals
    assert rkc.memory(object())["scalars"]["_rho_key"] is False
    other = object()
    again = RungeKuttaChebyshev()
    again.restore_memory(memory, other)
    assert again._rho_key is other and again._rho == rkc._rho and again._h == rkc._h
    np.testing.assert_array_equal(again._vector, rkc._vector)
    assert again._vector.dtype == np.float64 and again.stats == rkc.stats
    stale = RungeKuttaChebyshev()
    stale.restore_memory(rkc.memory(object()), other)
    assert stale._rho_key is not other
    stale.restore_memory({"scalars": {"unknown": 1}, "arrays": {}, "stats": {}})
    assert not hasattr(stale, "unknown") and stale.stats == Stats()
