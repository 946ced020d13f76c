"""The 5-state MT circuit model (SPEC 4): hand calculations, energy balance, limits, properties.

The hand calculations here are written again from the SPEC formulas with plain numpy (textbook
effectiveness forms, no smoothing), independent of the model's CasADi helpers.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import root

from truckcool.params import CircuitParams, Params
from truckcool.thermal import (
    HEAT_FLOW_NAMES,
    N_U,
    N_X,
    derivatives,
    heat_flows,
    model,
    stored_heat_j,
)

P = CircuitParams().to_vector()


# ----------------------------------------------------------------------------------------------
# Hand calculation of SPEC 4 (plain numpy, Appendix A values typed in again)
# ----------------------------------------------------------------------------------------------
def hand(x, u, n_rad: int = 2) -> dict:
    """Every heat flow and the derivatives of SPEC 4, written out from the formulas.

    ``n_rad`` identical radiators in parallel (the model's ``radiator_count``, default 2): each
    sees the full air flow of Eq. 33 and 1/n_rad of the coolant flow; Q_rad is their sum.
    """
    t_m, t_oil, t_aux, t1, t2 = x
    q_loss_m, q_loss_aux, v, mdot_oil, t_amb, n_fan, n_pump = u
    c_oil = 4.2857 * t_oil + 1864.0
    c1 = (0.0043 * t1 + 3.2254) * 1000
    c2 = (0.0043 * t2 + 3.2254) * 1000
    mdot_cl = 0.0327 * n_pump / 60000 * (-0.6154 * t1 + 1072.6)
    mdot_air = (n_fan / 2570 * (1.51977 - 1.15309e-2 * v + 9.07218e-5 * v**2)
                + 9.12982e-3 * v + 2.02924e-5 * v**2)
    # Plate heat exchanger (one of four), counterflow.
    ua_phx = 1 / (1 / (1.0291e10 * mdot_oil**5.725) + 1 / 212494.08 + 1 / (658.75 * mdot_cl**0.61269))
    c_a, c_b = mdot_oil * c_oil, mdot_cl * c1
    cmin, cmax = min(c_a, c_b), max(c_a, c_b)
    ntu, cr = ua_phx / cmin, cmin / cmax
    if 1 - cr < 1e-9:  # the textbook form is 0/0 there: use its limit
        eps_phx = ntu / (1 + ntu)
    else:
        eps_phx = (1 - np.exp(-ntu * (1 - cr))) / (1 - cr * np.exp(-ntu * (1 - cr)))
    q_phx = eps_phx * cmin * (t_oil - t1)
    # Radiator (one of n_rad), crossflow, both unmixed.
    mdot_cl_rad = mdot_cl / n_rad
    mu_air, mu_cl, l_air, l_cl = 1.9e-5, 3.2834e-3, 0.026, 0.4165
    pr_air, pr_cl = mu_air * 1005 / l_air, mu_cl * c2 / l_cl
    nu_air = 0.022253 * (mdot_air * 0.001 / (mu_air * 0.334595))**0.66179 * pr_air**(1 / 3)
    nu_cl = 0.62803 * (mdot_cl_rad * 0.15 / (mu_cl * 0.007))**1.0613 * pr_cl**(1 / 3)
    ua_rad = 1 / (0.001 / (nu_air * l_air * 83.4748) + 1 / 1217100.48 + 0.15 / (nu_cl * l_cl * 0.154))
    c_a, c_b = mdot_air * 1005, mdot_cl_rad * c2
    cmin, cmax = min(c_a, c_b), max(c_a, c_b)
    ntu, cr = ua_rad / cmin, cmin / cmax
    eps_rad = 1 - np.exp((1 / cr) * ntu**0.22 * (np.exp(-cr * ntu**0.78) - 1))
    q_rad = n_rad * eps_rad * cmin * (t2 - t_amb)
    q_m_oil = (t_m - t_oil) / 4.5395e-4           # one motor
    q_m_air = 57.35 * 1.287 * (t_m - t_amb)        # one motor
    q_aux_cl = (t_aux - t1) / 7.5e-4
    q_adv = mdot_cl * c1 * (t1 - t2)
    xdot = np.array([
        (2 * q_loss_m - 2 * q_m_oil - 2 * q_m_air) / (938.14 * 900),
        (2 * q_m_oil - 4 * q_phx) / (2.5448 * c_oil),
        (q_loss_aux - q_aux_cl) / (321.52 * 700),
        (4 * q_phx - q_adv + q_aux_cl) / (21.305 * c1),
        (q_adv - q_rad) / (4.7542 * c2),
    ])
    return {"xdot": xdot, "q_phx_w": q_phx, "q_rad_w": q_rad, "q_motor_oil_w": 2 * q_m_oil,
            "q_motor_air_w": 2 * q_m_air, "q_aux_cl_w": q_aux_cl, "q_advection_w": q_adv,
            "mdot_cl_kg_s": mdot_cl, "mdot_air_kg_s": mdot_air, "eps_phx": eps_phx,
            "eps_rad": eps_rad, "ua_phx_w_per_k": ua_phx, "ua_rad_w_per_k": ua_rad}


# Operating points: highway, slow climb, city with the fan at full speed.
POINTS = [
    ([72.0, 64.0, 70.0, 52.0, 47.0], [5000.0, 18000.0, 85.0, 0.62, 35.0, 1500.0, 3000.0]),
    ([90.0, 75.0, 80.0, 58.0, 50.0], [12000.0, 15000.0, 30.0, 0.45, 40.0, 2570.0, 5600.0]),
    ([40.0, 38.0, 45.0, 35.0, 33.0], [800.0, 6000.0, 15.0, 0.12, 20.0, 800.0, 1400.0]),
]


@pytest.mark.parametrize(("x", "u"), POINTS)
def test_heat_flows_and_derivatives_match_the_hand_calculation(x, u):
    ref = hand(np.array(x), np.array(u))
    got = heat_flows(x, u)
    assert set(got) == set(HEAT_FLOW_NAMES)
    for name in HEAT_FLOW_NAMES:
        assert got[name] == pytest.approx(ref[name], rel=1e-10), name
    np.testing.assert_allclose(derivatives(x, u), ref["xdot"], rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize(("x", "u"), POINTS[:2])
def test_one_radiator_reading_matches_the_hand_calculation(x, u):
    # radiator_count = 1 reads Eqs. 24-33 literally: one radiator for the whole package.
    one = Params().with_circuit(radiator_count=1.0)
    ref = hand(np.array(x), np.array(u), n_rad=1)
    got = heat_flows(x, u, one)
    for name in ("q_rad_w", "eps_rad", "ua_rad_w_per_k"):
        assert got[name] == pytest.approx(ref[name], rel=1e-10), name
    np.testing.assert_allclose(derivatives(x, u, one), ref["xdot"], rtol=1e-10, atol=1e-13)
    # Two radiators reject more than one at the same temperatures.
    assert heat_flows(x, u)["q_rad_w"] > got["q_rad_w"]


def test_stored_heat_by_hand():
    x = np.array([60.0, 55.0, 65.0, 45.0, 40.0])

    def integral_c(m, t, slope, c0):  # integral of m c(T) dT from 0 degC
        return m * (c0 * t + slope * t**2 / 2)

    ref = (938.14 * 900 * x[0] + integral_c(2.5448, x[1], 4.2857, 1864.0) + 321.52 * 700 * x[2]
           + integral_c(21.305, x[3], 4.3, 3225.4) + integral_c(4.7542, x[4], 4.3, 3225.4))
    assert stored_heat_j(x) == pytest.approx(ref, rel=1e-13)
    # Its time derivative along the model equals the net boundary heat flow (pointwise).
    u = np.array(POINTS[0][1])
    grad = np.asarray(ca.Function("g", [model().x, model().p],
                                  [ca.gradient(model().stored_heat(model().x, model().p),
                                               model().x)])(x, P)).ravel()
    fl = heat_flows(x, u)
    net = 2 * u[0] + u[1] - fl["q_motor_air_w"] - fl["q_rad_w"]
    assert grad @ derivatives(x, u) == pytest.approx(net, rel=1e-12)


@pytest.mark.parametrize("u", [pt[1] for pt in POINTS])
def test_steady_state_closes_every_balance_by_hand(u):
    u = np.array(u)
    sol = root(lambda x: derivatives(x, u), x0=np.full(N_X, u[4] + 20.0), tol=1e-12, method="hybr")
    assert sol.success, sol.message
    x = sol.x
    h = hand(x, u)
    t_m, t_oil, t_aux, t1, t2 = x
    scale = 2 * u[0] + u[1]
    balances = {
        "motor": 2 * u[0] - h["q_motor_oil_w"] - h["q_motor_air_w"],
        "oil": h["q_motor_oil_w"] - 4 * h["q_phx_w"],
        "aux": u[1] - (t_aux - t1) / 7.5e-4,
        "cl1": 4 * h["q_phx_w"] + h["q_aux_cl_w"] - h["q_advection_w"],
        "cl2": h["q_advection_w"] - h["q_rad_w"],
        "overall": 2 * u[0] + u[1] - h["q_motor_air_w"] - h["q_rad_w"],
    }
    for name, residual in balances.items():
        assert abs(residual) < 1e-7 * scale, (name, residual)
    # The coolant carries the auxiliary heat downhill to ambient. (The motor need not be
    # hotter than the oil: at light motor load the coolant warms the oil and the motor.)
    assert t_aux > t1 > t2 > u[4]
    assert np.sign(t_m - t_oil) == np.sign(t_oil - t1)


# ----------------------------------------------------------------------------------------------
# Energy balance over an hour of varying inputs (tight BDF solution with heat integrals)
# ----------------------------------------------------------------------------------------------
def varying_inputs(t):
    """Smooth, strongly varying inputs over an hour (all seven channels move)."""
    tau = 2 * np.pi
    return np.array([
        4000 + 3500 * np.sin(tau * t / 600),
        15000 + 6000 * np.sin(tau * t / 900 + 1.0),
        55 + 35 * np.sin(tau * t / 1300),
        0.45 + 0.4 * np.sin(tau * t / 500 + 0.3),
        32 + 5 * np.sin(tau * t / 3600),
        1285 + 1285 * np.sin(tau * t / 300),
        3500 + 2100 * np.sin(tau * t / 420 + 2.0),
    ])


def _augmented() -> ca.Function:
    m = model()
    e = ca.SX.sym("e", 2)
    fl = m.flows(m.x, m.u, m.p)
    i_air, i_rad = HEAT_FLOW_NAMES.index("q_motor_air_w"), HEAT_FLOW_NAMES.index("q_rad_w")
    rhs = ca.vertcat(m.f(m.x, m.u, m.p), 2 * m.u[0] + m.u[1], fl[i_air] + fl[i_rad])
    y = ca.vertcat(m.x, e)
    return ca.Function("aug", [y, m.u, m.p], [rhs, ca.jacobian(rhs, y)])


def test_energy_balance_over_an_hour_bdf():
    aug = _augmented()
    x0 = np.full(N_X, 25.0)  # a cold start: the circuit warms up, so the stored heat grows

    def rhs(t, y):
        return np.asarray(aug(y, varying_inputs(t), P)[0]).ravel()

    def jac(t, y):
        return np.asarray(aug(y, varying_inputs(t), P)[1])

    sol = solve_ivp(rhs, (0, 3600), np.r_[x0, 0, 0], method="BDF", jac=jac, rtol=1e-10,
                    atol=1e-8, max_step=5.0)
    assert sol.success
    y_end = sol.y[:, -1]
    d_stored = stored_heat_j(y_end[:N_X]) - stored_heat_j(x0)
    e_in, e_out = y_end[N_X], y_end[N_X + 1]
    assert d_stored > 0.2 * e_in  # a real test: the storage term is a large part of the budget
    assert abs(d_stored - (e_in - e_out)) < 1e-3 * abs(d_stored)   # issue: 0.1 %
    assert abs(d_stored - (e_in - e_out)) < 1e-7 * e_in            # conserved to solver precision


# ----------------------------------------------------------------------------------------------
# Degenerate operation that is normal for a truck
# ----------------------------------------------------------------------------------------------
def _jacobians() -> ca.Function:
    m = model()
    outs = [m.xdot, m.flows(m.x, m.u, m.p)]
    jacs = [ca.jacobian(o, v) for o in outs for v in (m.x, m.u, m.p)]
    return ca.Function("jacs", [m.x, m.u, m.p], [*outs, *jacs])


JACS = _jacobians()


def _mdot_cl(x, u):
    return 0.0327 * u[6] / 60000 * (-0.6154 * x[3] + 1072.6)


def _pump_cr_one_oil_flow(x, u):
    """The oil flow for which C_oil = C_cl in the plate heat exchanger (Cr = 1 exactly)."""
    return _mdot_cl(x, u) * (4.3 * x[3] + 3225.4) / (4.2857 * x[1] + 1864.0)


def _fan_cr_one_speed(x, u):
    """The fan speed for which C_air = C_cl in the radiator (Cr = 1 exactly), at v = u[2]."""
    mdot_cl = _mdot_cl(x, u)
    target_air = mdot_cl / 2 * (4.3 * x[4] + 3225.4) / 1005.0  # one of two radiators
    v = u[2]
    ram = 9.12982e-3 * v + 2.02924e-5 * v**2
    return (target_air - ram) * 2570 / (1.51977 - 1.15309e-2 * v + 9.07218e-5 * v**2)


X_DEG = np.array([60.0, 70.0, 55.0, 45.0, 40.0])


def degenerate_inputs():
    stand = [0.0, 3000.0, 0.0, 0.0, 30.0, 0.0, 1400.0]       # motor and fan off, standing
    fan_only = [0.0, 8000.0, 0.0, 0.0, 45.0, 2570.0, 5600.0]  # standing, fan full
    coast = [500.0, 2000.0, 60.0, 0.3, 0.0, 0.0, 1400.0]     # fan off, ram air only
    cr1_phx = [3000.0, 9000.0, 50.0, 0.0, 25.0, 1000.0, 2000.0]
    cr1_phx[3] = _pump_cr_one_oil_flow(X_DEG, np.array(cr1_phx))
    cr1_rad = [3000.0, 9000.0, 0.0, 0.5, 25.0, 0.0, 1400.0]
    cr1_rad[5] = _fan_cr_one_speed(X_DEG, np.array(cr1_rad))
    return {"standstill": stand, "fan_full_standing": fan_only, "coast_fan_off": coast,
            "cr1_phx": cr1_phx, "cr1_rad": cr1_rad}


@pytest.mark.parametrize("name", list(degenerate_inputs()))
def test_degenerate_operation_is_finite_with_finite_jacobians(name):
    u = np.array(degenerate_inputs()[name])
    for out in JACS(X_DEG, u, P):
        assert np.all(np.isfinite(np.asarray(out))), name
    fl = heat_flows(X_DEG, u)
    if u[3] == 0.0:
        assert abs(fl["q_phx_w"]) < 0.1       # no oil flow: (almost) no PHX heat (C_min -> 0)
    if u[5] == 0.0 and u[2] == 0.0:
        assert abs(fl["q_rad_w"]) < 0.1       # no air flow: (almost) no radiator heat


def test_cr_one_is_the_limit_from_both_sides():
    # Across C_oil = C_cl (PHX) and C_air = C_cl (radiator) the heat flows are continuous and
    # agree with the textbook limit the hand calculation uses at Cr = 1.
    for name, k in (("cr1_phx", 3), ("cr1_rad", 5)):
        u = np.array(degenerate_inputs()[name])
        key = "q_phx_w" if k == 3 else "q_rad_w"
        at = heat_flows(X_DEG, u)
        cr_name = "eps_phx" if k == 3 else "eps_rad"
        assert at[cr_name] == pytest.approx(hand(X_DEG, u)[cr_name], rel=1e-9)
        for sgn in (-1, 1):
            un = u.copy()
            un[k] *= 1 + sgn * 1e-7
            assert heat_flows(X_DEG, un)[key] == pytest.approx(at[key], rel=1e-6)


def test_heat_flow_vanishes_smoothly_as_the_oil_flow_stops():
    u = np.array(POINTS[0][1])
    flows = []
    for mdot in (0.1, 0.03, 0.01, 1e-3, 1e-5, 0.0):
        u[3] = mdot
        flows.append(heat_flows(X_DEG, u)["q_phx_w"])
    assert np.all(np.diff(flows) < 0) and flows[-1] >= 0 and flows[-1] < 1e-2


def test_jacobian_function_matches_finite_differences(rng):
    m = model()
    for _ in range(5):
        x = rng.uniform(20, 90, N_X)
        u = np.array([rng.uniform(0, 2e4), rng.uniform(0, 3e4), rng.uniform(0, 90),
                      rng.uniform(0, 0.85), rng.uniform(0, 45), rng.uniform(0, 2570),
                      rng.uniform(1400, 5600)])
        jac = np.asarray(m.jac_x(x, u, P))
        fd = np.empty((N_X, N_X))
        for j in range(N_X):
            dx = np.zeros(N_X)
            dx[j] = 1e-5
            fd[:, j] = (derivatives(x + dx, u) - derivatives(x - dx, u)) / 2e-5
        np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-9)


# ----------------------------------------------------------------------------------------------
# Properties (hypothesis)
# ----------------------------------------------------------------------------------------------
temps = st.floats(0.0, 110.0)
state = st.tuples(temps, temps, temps, temps, temps)
# derandomize: the same examples on every run and machine (reproducible CI).
PROPS = settings(max_examples=150, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow])


def _u(q_m=5e3, q_aux=1.5e4, v=60.0, mdot_oil=0.5, t_amb=30.0, n_fan=1000.0, n_pump=3000.0):
    return np.array([q_m, q_aux, v, mdot_oil, t_amb, n_fan, n_pump])


def _q_rad(x, u) -> float:
    return heat_flows(x, u)["q_rad_w"]


@PROPS
@given(x=state, t_amb=st.floats(0, 45), v=st.floats(0, 120), n_pump=st.floats(1400, 5600),
       n1=st.floats(0, 2570), n2=st.floats(0, 2570))
def test_more_fan_speed_never_lowers_q_rad(x, t_amb, v, n_pump, n1, n2):
    x = np.array(x)
    x[4] = max(x[4], t_amb + 0.1)
    lo, hi = sorted((n1, n2))
    q_lo = _q_rad(x, _u(v=v, t_amb=t_amb, n_fan=lo, n_pump=n_pump))
    q_hi = _q_rad(x, _u(v=v, t_amb=t_amb, n_fan=hi, n_pump=n_pump))
    assert q_hi >= q_lo * (1 - 1e-12)


@PROPS
@given(x=state, t_amb=st.floats(0, 45), n_fan=st.floats(0, 2570), n_pump=st.floats(1400, 5600),
       v1=st.floats(0, 120), v2=st.floats(0, 120))
def test_more_vehicle_speed_never_lowers_q_rad_where_the_air_flow_rises(x, t_amb, n_fan, n_pump,
                                                                        v1, v2):
    # The paper's air-flow fit falls with speed at full fan below ~21 km/h
    # (test_actuators::test_air_flow_fit_dips_at_full_fan_near_standstill); Q_rad follows the
    # air flow. So the property is: more speed never lowers Q_rad unless it lowers the air flow,
    # and it never does at fan speeds up to 79 % or at speeds above 22 km/h.
    x = np.array(x)
    x[4] = max(x[4], t_amb + 0.1)
    lo, hi = sorted((v1, v2))
    u_lo = _u(v=lo, t_amb=t_amb, n_fan=n_fan, n_pump=n_pump)
    u_hi = _u(v=hi, t_amb=t_amb, n_fan=n_fan, n_pump=n_pump)
    f_lo, f_hi = heat_flows(x, u_lo), heat_flows(x, u_hi)
    if f_hi["mdot_air_kg_s"] >= f_lo["mdot_air_kg_s"]:
        assert f_hi["q_rad_w"] >= f_lo["q_rad_w"] * (1 - 1e-12)
    if n_fan <= 0.79 * 2570 or lo >= 22.0:
        assert f_hi["q_rad_w"] >= f_lo["q_rad_w"] * (1 - 1e-12)


@PROPS
@given(x=state, t_amb=st.floats(0, 45), v=st.floats(0, 120), n_fan=st.floats(0, 2570),
       p1=st.floats(1400, 5600), p2=st.floats(1400, 5600))
def test_more_pump_speed_never_lowers_q_rad(x, t_amb, v, n_fan, p1, p2):
    x = np.array(x)
    x[4] = max(x[4], t_amb + 0.1)
    lo, hi = sorted((p1, p2))
    q_lo = _q_rad(x, _u(v=v, t_amb=t_amb, n_fan=n_fan, n_pump=lo))
    q_hi = _q_rad(x, _u(v=v, t_amb=t_amb, n_fan=n_fan, n_pump=hi))
    assert q_hi >= q_lo * (1 - 1e-12)


DRIVERS = {  # heat flow -> (index of the hotter side, index of the colder side) in [x, T_amb]
    "q_phx_w": (1, 3), "q_rad_w": (4, 5), "q_motor_oil_w": (0, 1), "q_motor_air_w": (0, 5),
    "q_aux_cl_w": (2, 3), "q_advection_w": (3, 4),
}


@PROPS
@given(x=state, t_amb=st.floats(0, 45), v=st.floats(0, 120), mdot_oil=st.floats(0.01, 0.85),
       n_fan=st.floats(0, 2570), n_pump=st.floats(1400, 5600))
def test_every_heat_flow_has_the_sign_of_its_temperature_difference(x, t_amb, v, mdot_oil,
                                                                     n_fan, n_pump):
    u = _u(v=v, mdot_oil=mdot_oil, t_amb=t_amb, n_fan=n_fan, n_pump=n_pump)
    fl = heat_flows(np.array(x), u)
    temps_ = np.r_[x, t_amb]
    for name, (a, b) in DRIVERS.items():
        dt = temps_[a] - temps_[b]
        if abs(dt) < 1e-9:  # e.g. 5e-324 K: the product underflows to 0, a float artifact
            continue
        assert np.sign(fl[name]) == np.sign(dt), (name, dt, fl[name])


@pytest.mark.parametrize("name", list(DRIVERS))
def test_every_heat_flow_changes_sign_with_its_temperature_difference(name):
    a, b = DRIVERS[name]
    u = _u()
    base = np.array([70.0, 60.0, 65.0, 50.0, 45.0, u[4]])
    out = []
    for dt in (-5.0, 0.0, 5.0):
        temps_ = base.copy()
        temps_[a] = temps_[b] + dt
        uu = u.copy()
        uu[4] = temps_[5]
        out.append(heat_flows(temps_[:5], uu)[name])
    assert out[0] < 0 and out[1] == 0 and out[2] > 0
    if name in ("q_motor_oil_w", "q_motor_air_w", "q_aux_cl_w"):  # linear couplings
        assert out[0] == pytest.approx(-out[2], rel=1e-12)


# ----------------------------------------------------------------------------------------------
# The numpy wrappers
# ----------------------------------------------------------------------------------------------
def test_wrappers_vectorise_and_accept_params(rng):
    xs = rng.uniform(20, 80, (6, N_X))
    us = np.array([POINTS[i % 3][1] for i in range(6)])
    batch = derivatives(xs, us)
    assert batch.shape == (6, N_X)
    for i in range(6):
        np.testing.assert_allclose(batch[i], derivatives(xs[i], us[i]), rtol=1e-14)
    # One input broadcast against many states.
    np.testing.assert_allclose(derivatives(xs, us[0])[2], derivatives(xs[2], us[0]), rtol=1e-14)
    fl = heat_flows(xs, us)
    assert fl["q_rad_w"].shape == (6,)
    assert stored_heat_j(xs).shape == (6,)
    # A parameter change reaches the model through Params and CircuitParams alike.
    heavy = Params().with_circuit(m_m_kg=2 * 938.14)
    d0 = derivatives(xs[0], us[0])
    d1 = derivatives(xs[0], us[0], heavy)
    assert d1[0] == pytest.approx(d0[0] / 2, rel=1e-12)
    np.testing.assert_allclose(derivatives(xs[0], us[0], heavy.circuit), d1, rtol=0)
    with pytest.raises(ValueError, match="7 entries"):
        derivatives(xs[0], np.zeros(N_U - 1))
