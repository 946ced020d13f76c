"""The model-tuned PI: its allocation, its plant model and gains, and that it does not chatter."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from truckcool.actuators import fan_power_w, oil_mass_flow_kg_s, pump_power_w
from truckcool.control import PIController
from truckcool.control.tuned_pi import TunedPIController, TunedPISettings, tune_pi
from truckcool.params import Params
from truckcool.simulation import simulate
from truckcool.thermal import Plant, steady_state


@pytest.fixture(scope="module")
def tuning():
    return tune_pi()


def _d0(s: TunedPISettings) -> np.ndarray:
    return np.array([s.q_loss_m_w, s.q_loss_aux_w, s.v_kmh,
                     float(oil_mass_flow_kg_s(s.n_motor_rpm)), s.t_amb_c])


def test_allocation_runs_from_least_to_full_cooling_monotonically(tuning):
    a = Params().actuators
    assert (tuning.n_fan_rpm[0], tuning.n_pump_rpm[0]) == (a.n_fan_min_rpm, a.n_pump_min_rpm)
    assert (tuning.n_fan_rpm[-1], tuning.n_pump_rpm[-1]) == (a.n_fan_max_rpm, a.n_pump_max_rpm)
    assert tuning.v_pct[0] == 0.0 and tuning.v_pct[-1] == pytest.approx(100.0)
    for arr in (tuning.v_pct, tuning.n_fan_rpm, tuning.n_pump_rpm, tuning.power_w):
        assert np.all(np.diff(arr) >= 0)
    # v is the position by power: the power of the allocated speeds is linear in v
    v = np.linspace(0, 100, 41)
    fan, pump = np.array([tuning.allocate(x) for x in v]).T
    p = np.asarray(fan_power_w(fan) + pump_power_w(pump))
    assert np.allclose(p, tuning.power_w[0] + v / 100 * (tuning.power_w[-1] - tuning.power_w[0]),
                       rtol=0.03)


def test_allocation_is_cheaper_than_either_actuator_alone(tuning):
    # same steady T_cl1 at the operating point for less power than pump-only or fan-first use
    s = TunedPISettings()
    d0 = _d0(s)
    fan, pump = tuning.allocate(tuning.v0_pct)
    p_alloc = float(fan_power_w(fan) + pump_power_w(pump))
    t_alloc = steady_state(np.r_[d0, fan, pump])[3]
    assert t_alloc == pytest.approx(s.t_ref_c, abs=1e-4)
    # full fan, then the pump speed that reaches the same temperature
    from scipy.optimize import brentq

    n_pump = brentq(lambda n: steady_state(np.r_[d0, 2570.0, n])[3] - t_alloc, 1400.0, 5600.0)
    assert p_alloc < float(fan_power_w(2570.0) + pump_power_w(n_pump))


def test_fopdt_model_reproduces_the_nonlinear_step(tuning):
    s = TunedPISettings()
    d0 = _d0(s)
    x0 = steady_state(np.r_[d0, tuning.allocate(tuning.v0_pct)])
    u = np.tile(np.r_[d0, tuning.allocate(tuning.v0_pct + 5.0)], (3600, 1))
    y = Plant().simulate(x0, u, 1.0)[:, 3] - x0[3]
    t = np.arange(3601.0)
    k, tau, theta = tuning.gain_k_per_pct * 5.0, tuning.tau_s, tuning.dead_time_s
    fit = k * (1 - np.exp(-np.clip(t - theta, 0, None) / tau))
    assert tuning.gain_k_per_pct < 0  # more cooling, lower temperature
    assert abs(fit[-1] - y[-1]) < 0.05 * abs(y[-1])
    # one time constant for a fast radiator and a slow motor mode: within a quarter
    assert np.max(np.abs(fit - y)) < 0.25 * abs(y[-1])
    # SIMC with tau_c = tau
    tau_c = s.closed_loop_factor * tau
    assert tuning.kc_pct_per_k == pytest.approx(tau / (abs(tuning.gain_k_per_pct)
                                                       * (tau_c + theta)))
    assert tuning.ti_s == pytest.approx(min(tau, 4 * (tau_c + theta)))


def _constant(n: int, s: TunedPISettings, aux_w: float) -> pd.DataFrame:
    d = _d0(s)
    return pd.DataFrame({"t_s": np.arange(n, dtype=float), "q_loss_m_w": d[0],
                         "q_loss_aux_w": aux_w, "v_kmh": d[2], "mdot_oil_kg_s": d[3],
                         "t_amb_c": d[4]})


def test_closed_loop_settles_on_the_setpoint_without_oscillating():
    s = TunedPISettings()
    res = simulate(TunedPIController(s), _constant(4 * 3600, s, 14000.0))
    t_cl1 = res.states_c[:, 3]
    assert np.abs(t_cl1[-1800:] - s.t_ref_c).max() < 0.05  # integral action
    fan = res.inputs[:, 5]
    late = np.diff(fan[-3600:])
    assert np.abs(late).max() < 1.0  # calm: below 1 rpm per second at the end


def test_tuned_pi_does_not_chatter_where_the_papers_does():
    s = TunedPISettings()
    rng = np.random.default_rng(0)
    n = 3600
    df = _constant(n, s, 12000.0)
    df["q_loss_aux_w"] = 12000.0 + 5000.0 * np.sin(np.arange(n) / 300.0) \
        + 500.0 * rng.standard_normal(n)
    x0 = np.array([55.0, 54.0, 56.0, 48.0, 46.0])

    def reversals(res, col):
        dx = np.diff(res.inputs[:, col])
        big = np.sign(dx[np.abs(dx) > 0.01 * 2570.0])  # moves above 1 % of the fan range
        return int(np.sum(big[1:] != big[:-1]))

    tuned = simulate(TunedPIController(s), df, x0=x0)
    paper = simulate(PIController(), df, x0=x0)
    assert reversals(paper, 5) > 300  # the paper's gains: limit to limit every few seconds
    assert reversals(tuned, 5) < 10
    # and it regulates as well on average, for less energy
    assert abs(tuned.summary["t_cl1_mean_c"] - paper.summary["t_cl1_mean_c"]) < 0.5
    assert tuned.summary["energy_kwh"] < paper.summary["energy_kwh"]
