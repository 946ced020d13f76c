"""The NMPC's optimal control problem: prediction, cost, derivatives, constraints."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from synthetic_disturbances import synthetic_disturbances
from truckcool.actuators import fan_power_w, pump_power_w
from truckcool.control.nmpc import NMPCConfig, NMPCProblem
from truckcool.thermal import Plant


@pytest.fixture(scope="module")
def problem() -> NMPCProblem:
    return NMPCProblem(NMPCConfig())


@pytest.fixture(scope="module")
def preview() -> np.ndarray:
    return synthetic_disturbances(1200, 38.0, seed=3)[300:420]


def _random_moves(rng, problem, n=1):
    lo, hi = problem.lb_rpm, problem.ub_rpm
    return [rng.uniform(lo, hi, size=(problem.c, 2)) for _ in range(n)]


def _plant_reference(x0, moves, preview, problem):
    """The plant (1 s Rosenbrock substeps, each second's own disturbance) under the moves."""
    ts = int(problem.config.ts_s)
    u = np.zeros((problem.p * ts, 7))
    u[:, :5] = preview[: problem.p * ts]
    for i in range(problem.p):
        u[i * ts:(i + 1) * ts, 5:] = moves[min(i, problem.c - 1)]
    return Plant().simulate(x0, u, 1.0)[::ts]


def _worst_error(problem, preview, rng, trials=8):
    worst = np.zeros(5)
    for moves in _random_moves(rng, problem, trials):
        x0 = rng.uniform([50, 45, 45, 40, 38], [90, 80, 75, 60, 55])  # far from equilibrium
        pred = problem.predict_rpm(moves, x0, preview)
        worst = np.maximum(worst, np.abs(pred - _plant_reference(x0, moves, preview,
                                                                 problem)).max(axis=0))
    return worst


def test_prediction_integrator_respects_the_stiffness(problem, preview, rng):
    # Disturbances held over each 5 s substep isolate the integrator: two A-stable Rosenbrock
    # steps per 10 s sample against the plant's ten 1 s steps, with the 1 s oil node.
    held = np.repeat(preview[::5], 5, axis=0)
    assert _worst_error(problem, held, rng).max() < 0.1  # measured: 0.053 K worst (T_cl1)


def test_prediction_of_t_cl1_on_1hz_disturbances(problem, preview, rng):
    # Interval means of 1 Hz data: the fast oil node follows each second's load, which the
    # means smooth (T_oil off by up to ~2 K at the samples), but the controlled T_cl1 stays close.
    assert _worst_error(problem, preview, rng)[3] < 0.25
    fine = NMPCProblem(NMPCConfig(prediction_substeps=5))
    assert _worst_error(fine, preview, rng)[3] < 0.06


def test_prediction_equals_the_plant_on_its_own_grid(preview, rng):
    # With 1 s substeps the prediction is the plant's own integrator on the same inputs.
    pr = NMPCProblem(NMPCConfig(prediction_substeps=10, prediction_horizon=3,
                                control_horizon=2))
    moves = rng.uniform(pr.lb_rpm, pr.ub_rpm, size=(pr.c, 2))
    x0 = np.array([80.0, 70.0, 65.0, 55.0, 50.0])
    err = np.abs(pr.predict_rpm(moves, x0, preview) - _plant_reference(x0, moves, preview, pr))
    assert err.max() < 1e-9


def test_disturbance_grid_is_substep_means_and_pads_the_tail(problem):
    prev = np.arange(60 * 5, dtype=float).reshape(60, 5)  # a short preview: 60 of 120 rows
    grid = problem.disturbance_grid(prev)
    assert grid.shape == (5, problem.p * problem.n_sub)
    np.testing.assert_allclose(grid[:, 0], prev[0:5].mean(axis=0))
    np.testing.assert_allclose(grid[:, 3], prev[15:20].mean(axis=0))
    np.testing.assert_allclose(grid[:, -1], prev[-1])  # past the preview: last row held


def test_cost_by_hand(problem, preview, rng):
    cfg = problem.config
    moves = _random_moves(rng, problem)[0]
    x0 = np.array([85.0, 75.0, 70.0, 55.0, 50.0])
    xs = problem.predict_rpm(moves, x0, preview)
    # terms i = 0..p: state at k+i, input from k+i on; u_i = move min(i, c-1), also for i = p
    u = np.array([moves[min(i, problem.c - 1)] for i in range(problem.p + 1)])
    power_w = fan_power_w(u[:, 0]) + pump_power_w(u[:, 1])
    expected = np.sum(cfg.k1 * np.maximum(xs[:, 3] - cfg.t_ref_c, 0) ** 2
                      + cfg.k2 * cfg.ts_s * power_w)
    assert problem.cost_rpm(moves, x0, preview) == pytest.approx(expected, rel=1e-12)


def test_cold_circuit_costs_only_energy(problem, preview):
    moves = np.tile([0.0, 1400.0], (problem.c, 1))
    x0 = np.full(5, 30.0)
    cfg = problem.config
    expected = (problem.p + 1) * cfg.k2 * cfg.ts_s * (fan_power_w(0.0) + pump_power_w(1400.0))
    assert problem.cost_rpm(moves, x0, preview) == pytest.approx(expected, rel=1e-12)


def test_gradient_exact_and_hessian_close_to_exact(problem, preview, rng):
    fn = problem.functions
    d = problem.disturbance_grid(preview)
    x0 = np.array([85.0, 75.0, 70.0, 54.0, 50.0])
    w = problem.to_w(np.array([[1800.0, 4000.0]] * problem.c))
    j, g, h = (np.asarray(v) for v in fn.sqp(w, x0, d))
    hess_ad = np.asarray(ca.Function("h", [fn.w, fn.x0, fn.d],
                                     [ca.hessian(fn.j, fn.w)[0]])(w, x0, d))
    j_ref, g_ref = (np.asarray(v) for v in fn.grad(w, x0, d))
    assert j.item() == pytest.approx(j_ref.item(), rel=1e-12)
    np.testing.assert_allclose(g.ravel(), g_ref.ravel(), rtol=1e-8, atol=1e-8)
    step = 1e-6
    fd = [(float(fn.cost(w + step * e, x0, d)) - float(fn.cost(w - step * e, x0, d))) / (2 * step)
          for e in np.eye(problem.n_w)]
    np.testing.assert_allclose(g.ravel(), fd, rtol=1e-5, atol=1e-3)
    # Only the state-state curvature of the intervals is left out (and the energy's fan
    # corner floored, inactive here): within 0.5 % of AD's exact Hessian.
    assert np.linalg.norm(h - hess_ad) < 5e-3 * np.linalg.norm(hess_ad)
    # The reference solver's Hessian is the exact one.
    h_exact = np.asarray(fn.sqp_exact(w, x0, d)[2])
    np.testing.assert_allclose(h_exact, hess_ad, rtol=1e-7, atol=1e-6 * np.abs(hess_ad).max())


def test_first_move_is_rate_limited_and_pinned_when_unreachable(problem):
    lbw, ubw = problem.first_move_box([1000.0, 3000.0])
    lo, hi = problem.to_rpm(lbw)[0], problem.to_rpm(ubw)[0]
    np.testing.assert_allclose(lo, [486.0, 1600.0])
    np.testing.assert_allclose(hi, [1514.0, 4400.0])
    assert np.all(lbw[2:] == 0) and np.all(ubw[2:] == 1)
    tight = NMPCProblem(NMPCConfig(d_pump_max_rpm=500.0, prediction_horizon=3,
                                   control_horizon=2))
    lbw, ubw = tight.first_move_box([0.0, 0.0])  # pump at rest, 500 rpm/step < 1400 rpm
    np.testing.assert_allclose(tight.to_rpm(lbw)[0], [0.0, 1400.0])
    np.testing.assert_allclose(tight.to_rpm(ubw)[0], [514.0, 1400.0])


def test_projection_gives_a_feasible_plan(problem, rng):
    lbw, ubw = problem.first_move_box([0.0, 1400.0])
    for _ in range(20):
        w = problem.project(rng.uniform(-0.5, 1.5, problem.n_w), lbw, ubw)
        assert problem.is_feasible(w, lbw, ubw)
        rpm = problem.to_rpm(w)
        steps = np.abs(np.diff(np.vstack([[0.0, 1400.0], rpm]), axis=0))
        assert np.all(steps <= problem.rate_rpm + 1e-6)


def test_native_calls_match_casadi(problem, preview):
    # The ctypes path (preallocated buffers, column-major layout) gives CasADi's own numbers.
    from truckcool.control.nmpc.native import NativeFunction
    fn = problem.functions
    d = problem.disturbance_grid(preview)
    x0 = np.array([85.0, 75.0, 70.0, 54.0, 50.0])
    w = np.linspace(0.1, 0.9, problem.n_w)
    native = NativeFunction(fn.sqp)
    for got, want in zip(native(w, x0, d), fn.sqp(w, x0, d), strict=True):
        np.testing.assert_allclose(got.reshape(np.asarray(want).shape), np.asarray(want),
                                   rtol=1e-12, atol=1e-9)
    xs = NativeFunction(fn.predict)(w, x0, d)[0]
    np.testing.assert_allclose(xs, np.asarray(fn.predict(w, x0, d)), rtol=1e-12)
