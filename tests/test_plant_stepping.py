"""Plant stepping (Rosenbrock on CasADi graphs) against a tight-tolerance stiff reference.

The reference is SciPy's BDF at rtol = atol = 1e-10 with the model's exact Jacobian, restarted
at every interval (the inputs are held over an interval, so the reference solves exactly the
problem the plant solves).
"""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root

from truckcool.codegen import compiled
from truckcool.params import CircuitParams, Params
from truckcool.thermal import N_U, N_X, Plant, derivatives, heat_flows, model, stored_heat_j
from truckcool.thermal.integrator import step_function

P = CircuitParams().to_vector()
TOL_K = 0.01  # the acceptance bound for Plant.step against the reference


def reference_step(x0, u, dt_s, params=P, method="BDF", rtol=1e-10):
    m = model()
    sol = solve_ivp(lambda t, x: np.asarray(m.f(x, u, params)).ravel(), (0.0, dt_s),
                    np.asarray(x0, float), method=method,
                    jac=lambda t, x: np.asarray(m.jac_x(x, u, params)), rtol=rtol, atol=1e-10)
    assert sol.success, sol.message
    return sol.y[:, -1]


def random_case(rng):
    """A random state and input across the operating envelope, degenerate cases included.

    States are drawn far from equilibrium (e.g. motor 100 degC over oil at 20 degC), so the
    fast oil and radiator modes are excited; the inputs include standstill (v = 0, no oil
    flow), fan off, pump at its limits and 0..45 degC ambient.
    """
    t_amb = rng.uniform(0, 45)
    x0 = np.array([rng.uniform(t_amb, 110), rng.uniform(t_amb, 90), rng.uniform(t_amb, 85),
                   rng.uniform(t_amb, 60), rng.uniform(t_amb, 60)])
    standing = rng.random() < 0.25
    v = 0.0 if standing else rng.uniform(0, 100)
    u = np.array([
        0.0 if standing else rng.uniform(0, 25e3),
        rng.uniform(0, 40e3),
        v,
        0.0 if standing else rng.uniform(0, 0.848),
        t_amb,
        rng.choice([0.0, 2570.0, rng.uniform(0, 2570)]),
        rng.choice([1400.0, 5600.0, rng.uniform(1400, 5600)]),
    ])
    return x0, u


def test_reference_is_converged():
    # The reference must be far tighter than the 0.01 K it judges: BDF and Radau agree.
    rng = np.random.default_rng(11)
    for _ in range(3):
        x0, u = random_case(rng)
        a = reference_step(x0, u, 10.0)
        b = reference_step(x0, u, 10.0, method="Radau")
        np.testing.assert_allclose(a, b, atol=1e-6, rtol=0)


@pytest.mark.parametrize("seed", range(4))
def test_ten_second_steps_across_the_envelope(seed):
    rng = np.random.default_rng(100 + seed)
    plant = Plant()
    for _ in range(10):
        x0, u = random_case(rng)
        err = np.abs(plant.step(x0, u, 10.0) - reference_step(x0, u, 10.0))
        assert err.max() < TOL_K, (x0, u, err)


@pytest.mark.slow
def test_ten_second_steps_across_the_envelope_many():
    rng = np.random.default_rng(2026)
    plant = Plant()
    worst = 0.0
    for _ in range(300):
        x0, u = random_case(rng)
        worst = max(worst, np.abs(plant.step(x0, u, 10.0) - reference_step(x0, u, 10.0)).max())
    assert worst < TOL_K


@pytest.mark.parametrize("case", ["standstill", "fan_off_standing", "pump_min", "pump_max",
                                  "ambient_0", "ambient_45"])
def test_named_corners_of_the_envelope(case):
    x0 = np.array([95.0, 30.0, 80.0, 55.0, 25.0])  # strong transients in every node
    u = np.array([8000.0, 25000.0, 60.0, 0.6, 30.0, 1500.0, 3000.0])
    if case == "standstill":
        u[[0, 2, 3]] = 0.0
    elif case == "fan_off_standing":
        u[[0, 2, 3, 5]] = 0.0
    elif case == "pump_min":
        u[6] = 1400.0
    elif case == "pump_max":
        u[6] = 5600.0
    elif case == "ambient_0":
        u[4] = 0.0
    else:
        u[4] = 45.0
    err = np.abs(Plant().step(x0, u, 10.0) - reference_step(x0, u, 10.0))
    assert err.max() < TOL_K, (case, err)


def test_a_sequence_of_ten_second_steps_does_not_drift():
    # Thirty NMPC-like intervals with inputs changing at each; errors must not accumulate.
    rng = np.random.default_rng(5)
    plant = Plant()
    x_plant = x_ref = np.array([30.0, 30.0, 30.0, 30.0, 30.0])
    for _ in range(30):
        u = np.array([rng.uniform(0, 15e3), rng.uniform(5e3, 30e3), rng.uniform(0, 90),
                      rng.uniform(0, 0.848), 35.0, rng.uniform(0, 2570), rng.uniform(1400, 5600)])
        x_plant = plant.step(x_plant, u, 10.0)
        x_ref = reference_step(x_ref, u, 10.0)
        assert np.abs(x_plant - x_ref).max() < TOL_K


def test_one_second_steps_along_a_driving_like_trajectory():
    """1 s plant steps (the RB/PI sample time) along a trajectory with inputs jumping each second.

    Starts from a steady state, as a simulation does; the fast oil and radiator modes then stay
    near their quasi-steady values. (From a state far from that, e.g. T_M - T_oil = 65 K, the
    first single 1 s substep is off by up to ~0.25 K in T_oil; the error decays within ~5 s and
    10 s steps are within 0.01 K, see the tests above.)
    """
    rng = np.random.default_rng(4)
    n = 300
    jumps = rng.normal(0, 1, (n, N_U)) * np.array([1500, 1500, 3, 0.08, 0.02, 300, 400])
    lo = np.array([0, 0, 0, 0, 0, 0, 1400.0])
    hi = np.array([2.5e4, 4e4, 100, 0.848, 45, 2570, 5600])
    u = np.empty((n, N_U))
    u_k = np.array([5e3, 1.5e4, 50, 0.4, 32, 1200, 3000])
    for k in range(n):
        u_k = np.clip(u_k + jumps[k], lo, hi)
        u[k] = u_k
    sol = root(lambda x: derivatives(x, u[0]), np.full(N_X, 50.0), tol=1e-12)
    assert sol.success
    traj = Plant().simulate(sol.x, u, 1.0)
    x_ref = sol.x
    for k in range(n):
        x_ref = reference_step(x_ref, u[k], 1.0)
        assert np.abs(traj[k + 1] - x_ref).max() < TOL_K, k


def test_simulate_equals_repeated_step():
    # 1100 steps cross simulate's internal chunk boundary (1024).
    rng = np.random.default_rng(2)
    n = 1100
    inputs = np.column_stack([rng.uniform(0, 1e4, n), rng.uniform(0, 3e4, n), rng.uniform(0, 90, n),
                              rng.uniform(0, 0.848, n), np.full(n, 30.0), rng.uniform(0, 2570, n),
                              rng.uniform(1400, 5600, n)])
    plant = Plant()
    x0 = np.array([40.0, 40.0, 40.0, 40.0, 40.0])
    traj = plant.simulate(x0, inputs, 1.0)
    assert traj.shape == (n + 1, N_X)
    x = x0
    for k in range(n):
        x = plant.step(x, inputs[k], 1.0)
        np.testing.assert_allclose(traj[k + 1], x, rtol=1e-12, atol=1e-10)
    # Empty input: just the initial state.
    np.testing.assert_array_equal(plant.simulate(x0, np.zeros((0, N_U)), 1.0), x0[None, :])
    with pytest.raises(ValueError, match="7 columns"):
        plant.simulate(x0, np.zeros((3, N_U - 1)), 1.0)


def test_buffered_stepper_equals_step():
    rng = np.random.default_rng(8)
    plant = Plant(Params().with_circuit(m_cl1_kg=25.0))
    for dt in (1.0, 10.0):
        stepper = plant.stepper(dt)
        for _ in range(5):
            x0, u = random_case(rng)
            np.testing.assert_allclose(stepper(x0, u), plant.step(x0, u, dt), rtol=1e-14, atol=0)
    # The result is a buffer that the next call overwrites (documented): callers must copy.
    first = stepper(x0, u)
    kept = first.copy()
    second = stepper(kept + 5.0, u)
    assert second is first and not np.array_equal(kept, second)


def test_compiled_and_vm_paths_give_the_same_numbers():
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler: only the CasADi VM path exists")
    rng = np.random.default_rng(9)
    vm_step = step_function(10)
    native_step = compiled(vm_step)
    vm_f = model().f
    native_f = compiled(vm_f)
    assert native_step is not vm_step and native_f is not vm_f  # really two paths
    for _ in range(20):
        x0, u = random_case(rng)
        np.testing.assert_allclose(np.asarray(native_step(x0, u, P, 10.0)),
                                   np.asarray(vm_step(x0, u, P, 10.0)), rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(np.asarray(native_f(x0, u, P)), np.asarray(vm_f(x0, u, P)),
                                   rtol=1e-12, atol=1e-12)
    # The plant uses the compiled path with the same numbers.
    x0, u = random_case(rng)
    np.testing.assert_allclose(Plant().step(x0, u, 10.0), np.asarray(vm_step(x0, u, P, 10.0)).ravel(),
                               rtol=1e-12, atol=1e-10)


def test_step_jacobians_are_finite_in_degenerate_operation():
    # The NMPC differentiates through the Rosenbrock step: at standstill (no oil flow), fan
    # off without ram air, and pump at its limits the sensitivities must stay finite.
    fun = step_function(2)
    x, u, p = ca.SX.sym("x", N_X), ca.SX.sym("u", N_U), ca.SX.sym("p", P.size)
    x_next = fun(x, u, p, 10.0)
    jac = ca.Function("step_jacobians", [x, u, p],
                      [ca.jacobian(x_next, x), ca.jacobian(x_next, u), ca.jacobian(x_next, p)])
    x0 = np.array([60.0, 70.0, 55.0, 45.0, 40.0])
    for u0 in ([0.0, 3000.0, 0.0, 0.0, 30.0, 0.0, 1400.0],
               [0.0, 8000.0, 0.0, 0.0, 45.0, 2570.0, 5600.0],
               [500.0, 2000.0, 60.0, 0.3, 0.0, 0.0, 1400.0]):
        for out in jac(x0, u0, P):
            assert np.all(np.isfinite(np.asarray(out)))


def test_substep_rule_and_argument_checks():
    plant = Plant()
    assert [plant.substeps(dt) for dt in (0.25, 1.0, 2.5, 10.0)] == [1, 1, 3, 10]
    assert Plant(max_substep_s=0.5).substeps(10.0) == 20
    with pytest.raises(ValueError):
        Plant(max_substep_s=0.0)


def test_plant_uses_its_own_parameters():
    # A plant may run on other parameters than the controller's model (mismatch studies).
    x0 = np.array([80.0, 60.0, 70.0, 50.0, 45.0])
    u = np.array([6000.0, 15000.0, 60.0, 0.5, 35.0, 1000.0, 3000.0])
    heavy = Params().with_circuit(m_aux_kg=2 * 321.52)
    a = Plant(heavy).step(x0, u, 10.0)
    b = Plant(heavy.circuit).step(x0, u, 10.0)
    np.testing.assert_array_equal(a, b)
    ref = reference_step(x0, u, 10.0, params=heavy.circuit.to_vector())
    assert np.abs(a - ref).max() < TOL_K
    assert abs(a[2] - Plant().step(x0, u, 10.0)[2]) > 1e-3


def test_energy_balance_of_plant_stepping_over_an_hour():
    """Stored heat change = heat in - heat out along the plant's own trajectory, within 0.1 %.

    Quadrature: the inputs are held over 1 s intervals, the plant is sampled at 0.5 s, and the
    outflows (q_motor_air + q_rad, evaluated with the interval's held input at the interval's
    start, middle and end) are integrated with Simpson's rule on each interval separately.
    Within an interval the flows are smooth in time (inputs held), so Simpson's error is
    O(h^5 q'''') per interval; at the interval boundaries the flows jump with the inputs, which
    is why no quadrature spans two intervals. The inflow (2 Q_loss_M + Q_loss_aux) is an input,
    constant over each interval, so its integral is exact.
    """
    rng = np.random.default_rng(31)
    n_int = 3600
    # A random walk of inputs (bounded): every channel moves every second.
    steps = rng.normal(0, 1, (n_int, N_U)) * np.array([400, 600, 2, 0.03, 0.02, 150, 200])
    lo = np.array([0, 0, 0, 0, 0, 0, 1400.0])
    hi = np.array([2.5e4, 4e4, 100, 0.848, 45, 2570, 5600])
    u = np.empty((n_int, N_U))
    u_k = np.array([5e3, 1.5e4, 50, 0.4, 32, 1200, 3000])
    for k in range(n_int):
        u_k = np.clip(u_k + steps[k], lo, hi)
        u[k] = u_k
    x0 = np.full(N_X, 25.0)
    traj = Plant().simulate(x0, np.repeat(u, 2, axis=0), 0.5)   # (2 n + 1, 5)
    x_start, x_mid, x_end = traj[0:-1:2], traj[1::2], traj[2::2]

    def q_out(x):
        fl = heat_flows(x, u)
        return fl["q_motor_air_w"] + fl["q_rad_w"]

    e_out = np.sum((q_out(x_start) + 4 * q_out(x_mid) + q_out(x_end)) / 6.0)  # h = 1 s
    e_in = np.sum(2 * u[:, 0] + u[:, 1])
    d_stored = stored_heat_j(traj[-1]) - stored_heat_j(x0)
    assert d_stored > 0.2 * e_in  # warm-up: the storage term is a large part of the budget
    assert abs(d_stored - (e_in - e_out)) < 1e-3 * abs(d_stored)   # issue: 0.1 %
    assert abs(d_stored - (e_in - e_out)) < 1e-5 * abs(d_stored)   # measured: ~3e-8
