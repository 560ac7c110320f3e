"""Integrators, the force Jacobian, stability estimates, the blow-up guard, skipped work."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh

import morphogen
from morphogen.cli import main
from morphogen.integrate import (
    INTEGRATORS,
    conjugate_gradients,
    rkc_step,
    rkc_table,
)
from morphogen.scheduler import Simulation
from morphogen.testing import small_genome

METHODS = tuple(INTEGRATORS)


def close_packing(n, dim=3, spacing=1.0, jitter=0.0, seed=0):
    """(n, dim) face-centred cubic (3D) or triangular (2D) ball, nearest neighbours
    ``spacing`` apart: a stable rest state of the springs (next shell beyond r_0)."""
    m = 6
    axis = np.arange(-m, m + 1, dtype=np.float64)
    if dim == 3:
        cube = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        pts = (cube[:, None, :] + basis[None]).reshape(-1, 3) * math.sqrt(2.0)
    else:
        i, j = (a.reshape(-1) for a in np.meshgrid(axis, axis, indexing="ij"))
        pts = np.stack([i + 0.5 * j, j * math.sqrt(3.0) / 2.0], axis=1)
    pts = pts[np.argsort(np.einsum("ij,ij->i", pts, pts), kind="stable")[:n]] * spacing
    return pts + np.random.default_rng(seed).normal(0.0, jitter, pts.shape)


def _relaxing(dim=3, n=64, method="euler", dt=0.1, jitter=0.05, seed=3, **numerics):
    """A jittered close packing with no division, links built; returns the Simulation."""
    genome = small_genome(dim, n_cells=n, seed=seed)
    genome["development"]["start"]["positions"] = close_packing(n, dim, jitter=jitter,
                                                         seed=seed).tolist()
    genome["development"]["numerics"] = {"method": method, "dt": dt, **numerics}
    genome["development"]["limits"] = {"max_steps": 10_000, "max_cells": n, "settle_speed": None}
    sim = Simulation(genome, seed=seed)
    sim.start()
    return sim


def _relax(method, dt, sim_time=1.0, **numerics):
    sim = _relaxing(method=method, dt=dt, **numerics)
    sim.run(steps=round(sim_time / dt))
    return sim.state.positions.copy(), sim


def _rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


# --- the Jacobian hook ---------------------------------------------------------------

@pytest.mark.parametrize("dim", [2, 3])
def test_adhesion_jacobian_matches_finite_differences_of_the_forces(dim):
    genome = small_genome(dim, n_cells=40, seed=1)
    # stretched 7%: every link has r_e < r < r_0, where the projected Hessian is exact
    x = close_packing(40, dim, spacing=1.07, jitter=0.01, seed=1)
    genome["development"]["start"]["positions"] = x.tolist()
    sim = Simulation(genome, seed=1)
    sim.start()
    r = np.linalg.norm(sim.graph.vectors(x), axis=1)
    assert (r > 1.0).all() and (r < 1.15).all()
    jac = sim.total_jacobian(x)
    assert sp.issparse(jac) and jac.shape == (x.size, x.size)
    v = np.random.default_rng(0).normal(size=x.shape)
    h = 1e-6
    fd = (sim.total_force(x + h * v) - sim.total_force(x - h * v)) / (2 * h)
    np.testing.assert_allclose(jac @ v.reshape(-1), fd.reshape(-1),
                               atol=1e-6 * np.abs(fd).max())


def test_jacobian_is_symmetric_negative_semidefinite_even_when_compressed():
    sim = _relaxing(n=60, jitter=0.15)
    x = sim.state.positions * 0.9  # compressed: the exact Hessian is indefinite here
    jac = sim.total_jacobian(x).tocsr()
    assert abs(jac - jac.T).max() <= 1e-12
    top = eigsh(jac, k=1, which="LA", return_eigenvectors=False)[0]
    assert top <= 1e-9
    # and it is the plugin's per-link parameters (differential adhesion) that enter
    stiff = small_genome(3, n_cells=60, seed=3)
    stiff["development"]["modules"]["tissue"]["sa"]["k"] = 7.0
    sim7 = Simulation(stiff, seed=3)
    sim7.start()
    sim7.data.graph = sim.graph
    np.testing.assert_allclose((sim7.total_jacobian(x) @ np.ones(x.size)),
                               7.0 * (sim.total_jacobian(x) @ np.ones(x.size)), atol=1e-12)


class _Drift:
    """A constant force with no Jacobian hook."""

    @morphogen.hookimpl
    def declare_behaviour(self):
        return morphogen.Behaviour(name="drift", scope="genome")

    @morphogen.hookimpl
    def cell_forces(self, ctx):
        f = np.zeros_like(ctx.positions)
        f[:, 0] = 0.01
        return f


class _DriftWithJacobian(_Drift):
    @morphogen.hookimpl
    def force_jacobian(self, ctx):
        return None  # constant force: no stiffness


def test_implicit_refuses_a_force_plugin_without_jacobian_and_names_it():
    genome = small_genome(3, n_cells=20)
    genome["development"]["numerics"] = {"method": "implicit"}
    with pytest.raises(morphogen.PluginError, match=r"'drift'.*force_jacobian"):
        Simulation(genome, plugins=[_Drift()])
    sim = Simulation(genome, plugins=[_DriftWithJacobian()])
    sim.run(3)
    for method in ("euler", "rk23", "rkc"):  # they need no Jacobian
        genome["development"]["numerics"] = {"method": method}
        Simulation(genome, plugins=[_Drift()]).run(3)


# --- accuracy -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def reference():
    """rk23 at rtol 1e-8: the relaxation at t = 1 (no core contact: no splitting error)."""
    x, sim = _relax("rk23", 0.1, rtol=1e-8)
    check, _ = _relax("rk23", 0.1, rtol=1e-7)
    assert _rms(x, check) < 1e-6
    r = np.linalg.norm(sim.graph.vectors(x), axis=1)
    assert r.min() > 0.6, "the scene must not touch the solid core"
    return x, sim


def test_explicit_and_implicit_euler_converge_at_first_order(reference):
    x_ref, _ = reference
    for method in ("euler", "implicit"):
        errors = [_rms(_relax(method, 0.1, substeps=k)[0], x_ref) for k in (1, 2, 4)]
        orders = [math.log2(a / b) for a, b in itertools.pairwise(errors)]
        assert all(0.8 < p < 1.3 for p in orders), (method, errors, orders)


@pytest.mark.parametrize("method", ["rk23", "rkc"])
def test_adaptive_methods_meet_tighter_tolerances_with_smaller_errors(reference, method):
    x_ref, _ = reference
    errors, evals = [], []
    for rtol in (1e-2, 1e-3, 1e-4):
        x, sim = _relax(method, 0.1, rtol=rtol)
        errors.append(_rms(x, x_ref))
        evals.append(sim.integrator.stats.force_evals)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-4
    assert evals[0] < evals[1] < evals[2]


def test_rkc_is_second_order_and_stable_on_its_interval():
    # the s-stage step of y' = −y: |R(−z)| ≤ 1 for 0 ≤ z ≤ 0.65 s², and R ≈ e^−z near 0
    one = np.ones((1, 1))
    for s in (2, 5, 12, 40):
        tab = rkc_table(s)
        for z in np.linspace(0.0, 0.653 * (s * s - 1), 200):
            y = rkc_step(one, -one, z, lambda y: -y, tab)
            assert abs(y[0, 0]) <= 1.0 + 1e-9, (s, z)
        errs = [abs(rkc_step(one, -one, h, lambda y: -y, tab)[0, 0] - math.exp(-h))
                for h in (0.02, 0.01)]
        assert 6.0 < errs[0] / errs[1] < 10.0, (s, errs)  # local error O(h^3)


def test_every_method_is_deterministic_in_2d_and_3d():
    for dim in (2, 3):
        genome = small_genome(dim, n_cells=10)
        genome["development"]["modules"]["tissue"]["sa"]["p"] = 0.3
        genome["development"]["limits"] = {"max_steps": 15, "max_cells": 60, "settle_speed": None}
        for method in METHODS:
            genome["development"]["numerics"] = {"method": method}
            a = morphogen.develop(genome, seed=4).positions
            b = morphogen.develop(genome, seed=4).positions
            assert a.tobytes() == b.tobytes(), method


# --- stability ---------------------------------------------------------------------

def test_stable_dt_estimate_is_accurate_and_euler_breaks_just_beyond_it():
    sim = _relaxing(n=120, jitter=0.05)
    est = sim.stability()
    jac = sim.total_jacobian(sim.state.positions)
    rho = eigsh(-jac.tocsr(), k=1, which="LA", return_eigenvectors=False)[0]
    assert est["spectral_radius"] == pytest.approx(rho, rel=0.1)
    assert est["gershgorin_radius"] >= rho * (1 - 1e-9)
    assert est["dt_euler_safe"] <= est["dt_euler"]
    stable = _relaxing(n=120, jitter=0.05, dt=0.8 * est["dt_euler"])
    stable.run(40)
    with pytest.raises(morphogen.SimulationError) as info:
        _relaxing(n=120, jitter=0.05, dt=1.6 * est["dt_euler"]).run(200)
    err = info.value
    assert err.suggested_dt is not None and err.suggested_dt < est["dt_euler"]
    assert err.cells and err.last_good is not None and f"step {err.step}" in str(err)


@pytest.mark.parametrize("method", ["rk23", "rkc", "implicit"])
def test_stiff_methods_stay_stable_ten_times_beyond_the_explicit_bound(method):
    probe = _relaxing(n=80, jitter=0.1)
    bound = probe.stability()["dt_euler"]
    sim = _relaxing(n=80, jitter=0.1, method=method, dt=10 * bound)
    energies = [sim.energy()]
    for _ in range(8):
        sim.step_once()
        energies.append(sim.energy())
    assert np.isfinite(sim.state.positions).all()
    # never rising beyond what the method's own tolerance allows (0 for implicit)
    slack = sim.integrator.energy_slack(sim.state.n, 1.0, 1.0)
    assert np.all(np.diff(energies) <= 1e-9 * abs(energies[0]) + slack)
    assert energies[-1] < energies[0]


# --- the CLI on an unstable run -----------------------------------------------------

def test_unstable_run_exits_2_names_step_cells_dt_and_saves_the_last_good_state(
        tmp_path, capsys):
    genome = tmp_path / "unstable.yaml"
    genome.write_text(
        "dimensions: 3\n"
        "run: {max_steps: 60, max_cells: 200}\n"
        "numerics: {method: euler, dt: 3.0}\n"
        "modules:\n  body:\n    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.3, delta: 0.5}\n")
    out = tmp_path / "out"
    assert main(["run", str(genome), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "unstable run: step " in err and "worst cells [" in err and "try dt " in err
    assert "Traceback" not in err
    saved = np.load(out / "last_good.npz")
    assert np.isfinite(saved["positions"]).all() and saved["positions"].shape[1] == 3
    assert int(saved["step"]) >= 0 and len(saved["cells"]) > 0


def test_run_summary_reports_the_largest_stable_dt(tmp_path, disc_path, capsys):
    import json

    assert main(["run", str(disc_path), "--steps", "30", "--out", str(tmp_path), "--quiet"]) == 0
    assert "largest stable dt (explicit Euler) ~ " in capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["numerics"]["method"] == "euler"
    assert 0.1 < summary["numerics"]["stability"]["dt_euler"] < 1.0


# --- skipping what a scene does not need ----------------------------------------------

def test_neighbour_rebuilds_are_skipped_until_a_cell_moves_beyond_the_skin():
    sim = _relaxing(n=64, jitter=0.02, skin=0.2)
    sim.run(60)  # settle: no cell is near the skin distance any more
    graph = sim.graph
    sim.run(sim.step + 30)
    assert sim.graph is graph, "nothing moved beyond the skin: the links must be kept"
    cell = 5
    sim.state.positions[cell] += [0.21, 0.0, 0.0]  # one cell beyond the skin
    sim.step_once()
    assert sim.graph is not graph and sim.graph.built_step == sim.step - 1
    graph = sim.graph
    sim.genome.development.numerics.skin = 0.0  # skin 0: rebuilt every step
    sim.step_once()
    assert sim.graph is not graph


def test_conjugate_gradients_solves_an_spd_system_to_its_tolerance():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(40, 40))
    a = m @ m.T + 40 * np.eye(40)
    b = rng.normal(size=40)
    x, iterations, converged = conjugate_gradients(lambda z: a @ z, b, 1 / np.diag(a),
                                                   1e-8, 200)
    assert converged and iterations < 40
    assert np.linalg.norm(a @ x - b) <= 1e-8 * np.linalg.norm(b)
    x, _, ok = conjugate_gradients(lambda z: -z, b, np.ones(40), 1e-8, 10)
    assert x is None and not ok  # not positive definite: breakdown is reported
