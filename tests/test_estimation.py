"""State estimation: sensor model, EKF accuracy and convergence, observability, closed loop."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from truckcool.control import PIController
from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.errors import InputError
from truckcool.estimation import (
    EKFSettings,
    ExtendedKalmanFilter,
    SensorModel,
    SensorSettings,
    ekf_settings,
    make_estimator,
    observability,
)
from truckcool.params import CircuitParams, Params
from truckcool.simulation import run_case, simulate
from truckcool.thermal import STATE_NAMES, Plant

MOTOR_AIR_TAU_S = 938.14 * 900 / (2 * 57.35 * 1.287)
"""Time constant of a T_M error when the oil does not flow: the motor's heat capacity over its
only remaining path, the air (2 alpha A_M), about 5 700 s."""


@pytest.fixture(scope="module")
def selv_35() -> pd.DataFrame:
    """First 30 min of the selv-like cycle at 35 degC (starts with a 40 s standstill)."""
    from truckcool.vehicle import build_disturbances

    d = build_disturbances("selv-like", 35.0)
    out = d[d["t_s"] <= 1800].reset_index(drop=True)
    out.attrs.update(d.attrs)
    return out


def _run_pi(dist, estimator=None, seed=0, x0=None):
    return simulate(PIController(), dist, estimator=estimator, seed=seed, x0=x0)


def _errors(ekf: ExtendedKalmanFilter) -> tuple[np.ndarray, np.ndarray]:
    h = ekf.history
    return h["t_s"], h["estimate_c"] - h["truth_c"]


# -- sensor model ------------------------------------------------------------------------------

def test_sensor_readings_have_the_stated_noise_and_resolution():
    s = SensorSettings(measured=("t_cl1_c",), noise_std_k=0.3, quantisation_k=0.1)
    sm = SensorModel(s, np.random.default_rng(3))
    x = np.array([70.0, 60.0, 55.0, 48.03, 46.0])
    y = np.array([sm.read(x)[0] for _ in range(20000)])
    assert np.allclose(y / 0.1, np.round(y / 0.1), atol=1e-9)  # on the 0.1 K grid
    assert abs(np.mean(y) - 48.03) < 0.01
    assert abs(np.std(y) - s.effective_std_k) < 0.01
    assert s.effective_std_k == pytest.approx(np.sqrt(0.09 + 0.01 / 12))
    exact = SensorModel(SensorSettings(noise_std_k=0.0, quantisation_k=0.0), np.random.default_rng(0))
    assert np.array_equal(exact.read(x), x[[3, 4]])


@pytest.mark.parametrize("data, key", [
    ({"sensors": {"noise_std_k": -0.1}}, "estimator.sensors.noise_std_k"),
    ({"sensors": {"measured": ["t_cl1_c", "t_coolant"]}}, "unknown state 't_coolant'"),
    ({"sensors": {"measured": []}}, "at least one state"),
    ({"process_noise_k2_per_s": [1e-3, -1, 0, 0, 0]}, "process noise"),
    ({"initial_state_c": [40.0, 40.0]}, "needs 5"),
    ({"measurement_std_k": 0.0}, "measurement_std_k"),
    ({"sensor": {}}, "unknown key 'estimator.sensor'"),
])
def test_bad_settings_are_one_line_input_errors(data, key):
    with pytest.raises(InputError) as exc:
        ekf_settings(data)
    assert key in str(exc.value)
    assert "\n" not in str(exc.value)


def test_make_estimator_refuses_unknown_kind_and_negative_noise():
    assert make_estimator(None) is None and make_estimator("none") is None
    with pytest.raises(InputError, match="unknown estimator 'kalman'; choose one of none, ekf"):
        make_estimator("kalman")
    with pytest.raises(InputError, match="noise_std_k"):
        make_estimator("ekf", sensor_noise_k=-0.3)
    ekf = make_estimator("ekf", sensor_noise_k=0.5)
    assert ekf.settings.sensors.noise_std_k == 0.5


# -- accuracy and convergence ------------------------------------------------------------------

def test_noise_free_sensors_right_model_track_truth(selv_35):
    """Same model, exact sensors. From a soaked start the default guess (all at T_cl1) is exact
    and the prediction is the plant's own step, so the estimate stays on the truth; from a
    guess 5 K off in T_M, T_oil and 3 K in T_aux it comes within 0.05 K after settling."""
    exact = SensorSettings(noise_std_k=0.0, quantisation_k=0.0)
    ekf = ExtendedKalmanFilter(EKFSettings(sensors=exact))
    _run_pi(selv_35, ekf)
    _, err = _errors(ekf)
    assert np.max(np.abs(err)) < 0.05
    x0 = np.full(5, 35.0)
    off = ExtendedKalmanFilter(EKFSettings(sensors=exact, initial_state_c=tuple(
        x0 + np.array([5.0, 5.0, 3.0, 0.0, 0.0]))))
    _run_pi(selv_35, off, x0=x0)
    t, err = _errors(off)
    assert np.max(np.abs(err[0])) == pytest.approx(5.0)
    assert np.max(np.abs(err[t >= off.settings.settle_time_s])) < 0.05


def test_converges_from_10k_wrong_motor_and_oil(selv_35):
    """T_M and T_oil start 10 K too warm, sensors with 0.3 K noise and 0.1 K steps.

    Settling time 600 s: while the oil flows, an error of T_M shows in T_oil (the oil's time
    constant is ~1 s) and through the plate exchangers in T_cl1, so it decays at least as fast
    as the motor-oil time constant (192 s): ln(10 K / 0.5 K) * 192 s = 575 s. The cycle starts
    with 40 s at standstill, where it cannot decay (see the standstill test)."""
    x0 = np.full(5, 35.0)
    guess = x0 + np.array([10.0, 10.0, 0.0, 0.0, 0.0])
    ekf = ExtendedKalmanFilter(EKFSettings(initial_state_c=tuple(guess)))
    res = _run_pi(selv_35, ekf, seed=7, x0=x0)
    t, err = _errors(ekf)
    assert err[0, 0] == pytest.approx(10.0) and err[0, 1] == pytest.approx(10.0)
    late = t >= ekf.settings.settle_time_s
    assert np.max(np.abs(err[late])) < 1.0
    assert res.summary["est_max_err_t_m_k"] < 1.0
    assert res.summary["est_max_err_t_oil_k"] < 1.0
    # the coolant estimates beat the raw 0.3 K readings (the filter smooths)
    assert res.summary["est_rmse_t_cl1_k"] < 0.3


def test_covariance_stays_symmetric_positive_definite(selv_35):
    ekf = ExtendedKalmanFilter(EKFSettings(initial_state_c=(45.0, 45.0, 35.0, 35.0, 35.0)))
    ekf.reset(np.full(5, 35.0), np.random.default_rng(1))
    plant = Plant()
    d = selv_35[list(DISTURBANCE_NAMES)].to_numpy(float)
    cmd = np.array([1000.0, 3000.0])
    x = np.full(5, 35.0)
    ekf.update(x, np.empty((0, 7)))
    min_eig = np.inf
    for k in range(0, 1200, 10):
        block = np.hstack([d[k:k + 10], np.broadcast_to(cmd, (10, 2))])
        x = plant.simulate(x, block, 1.0)[-1]
        ekf.update(x, block)
        assert np.array_equal(ekf.p, ekf.p.T)
        min_eig = min(min_eig, np.linalg.eigvalsh(ekf.p)[0])
    assert min_eig > 0


def test_standstill_motor_is_unobservable_then_recovers():
    """mdot_oil = 0: T_M and T_oil couple to the coolant only through the exchangers, whose heat
    flow vanishes with the oil flow. A T_M error then decays only with the motor-air time
    constant (~5 700 s) and the filter knows it (its std decays no faster); once the motor turns,
    the error goes within the settling time."""
    n_stop, n_drive = 1200, 600
    d = np.zeros((n_stop + n_drive, 5))
    d[:, 1] = 15000.0
    d[:, 4] = 35.0
    d[n_stop:, 0] = 3000.0
    d[n_stop:, 2] = 80.0
    d[n_stop:, 3] = 0.25
    u = np.hstack([d, np.broadcast_to([800.0, 3000.0], (len(d), 2))])
    x_true0 = np.array([60.0, 59.0, 50.0, 45.0, 43.0])  # a hot motor after a stop
    xs = Plant().simulate(x_true0, u, 1.0)
    ekf = ExtendedKalmanFilter()
    ekf.reset(x_true0, np.random.default_rng(2))
    ekf.update(xs[0], u[:0])
    for k in range(len(u)):
        ekf.update(xs[k + 1], u[k:k + 1])
    t, err = _errors(ekf)
    std = ekf.history["std_k"]
    e0 = err[0, 0]
    assert e0 < -14.0  # the default guess put T_M at T_cl1
    i_stop = n_stop
    expected = e0 * np.exp(-n_stop / MOTOR_AIR_TAU_S)
    assert err[i_stop, 0] == pytest.approx(expected, abs=1.5)
    assert abs(err[i_stop, 1] - err[i_stop, 0]) < 0.5  # oil error follows the motor's
    # no information gained: the filter's own std shrinks only by the same physical decay
    std_expected = ekf.settings.initial_std_k * np.exp(-n_stop / MOTOR_AIR_TAU_S)
    assert std[i_stop, 0] == pytest.approx(std_expected, rel=0.1)
    assert np.max(np.abs(err[-1])) < 1.0 and std[-1, 0] < 1.0


# -- observability ---------------------------------------------------------------------------

OPERATING_POINTS = [
    (np.array([70.0, 62.0, 60.0, 50.0, 47.0]), [3500.0, 18000.0, 80.0, 0.30, 35.0, 1500.0, 4000.0]),
    (np.array([55.0, 50.0, 52.0, 45.0, 43.0]), [800.0, 8000.0, 30.0, 0.08, 25.0, 0.0, 1400.0]),
    (np.array([90.0, 80.0, 70.0, 55.0, 52.0]), [6000.0, 20000.0, 60.0, 0.25, 40.0, 2570.0, 5600.0]),
]
STANDSTILL = (np.array([60.0, 58.0, 50.0, 45.0, 43.0]), [0.0, 15000.0, 0.0, 0.0, 35.0, 800.0, 3000.0])


@pytest.mark.parametrize("x, u", OPERATING_POINTS)
def test_coolant_sensors_observe_all_states_while_driving(x, u):
    rep = observability(x, u)
    assert rep.rank == 5
    assert rep.observable_states == STATE_NAMES


@pytest.mark.parametrize("x, u", [*OPERATING_POINTS, STANDSTILL])
def test_discrete_rank_matches_continuous_kalman_rank(x, u):
    """Independent reference: the Kalman rank test on the continuous model's Jacobian A =
    df/dx (the model's own jac_x, not the Rosenbrock step) gives the same rank."""
    from truckcool.thermal import model

    a = np.array(model().jac_x(x, u, CircuitParams().to_vector()))
    h = np.zeros((2, 5))
    h[0, 3] = h[1, 4] = 1.0
    o = np.vstack([h @ np.linalg.matrix_power(a, k) for k in range(5)])
    sv = np.linalg.svd(o, compute_uv=False)
    assert int(np.sum(sv / sv[0] > 1e-6)) == observability(x, u).rank


def test_step_jacobian_matches_finite_differences_of_the_plant():
    from truckcool.estimation.ekf import step_jacobian_stepper

    x, u = OPERATING_POINTS[0]
    step = step_jacobian_stepper(CircuitParams().to_vector())
    x_next, jac = step(x, np.asarray(u))
    plant = Plant()
    assert np.allclose(x_next, plant.step(x, u, 1.0), atol=1e-10)
    fd = np.empty((5, 5))
    for j in range(5):
        dx = np.zeros(5)
        dx[j] = 1e-4
        fd[:, j] = (plant.step(x + dx, u, 1.0) - plant.step(x - dx, u, 1.0)) / 2e-4
    assert np.allclose(jac, fd, atol=1e-7)


def test_standstill_hides_motor_and_oil_from_coolant_sensors():
    x, u = STANDSTILL
    rep = observability(x, u)
    assert rep.rank == 3
    assert rep.observable_states == ("t_aux_c", "t_cl1_c", "t_cl2_c")
    assert rep.unobservable_share["t_m_c"] > 0.99 and rep.unobservable_share["t_oil_c"] > 0.99
    # a winding sensor restores full observability
    with_tm = observability(x, u, SensorSettings(measured=("t_cl1_c", "t_cl2_c", "t_m_c")))
    assert with_tm.rank == 5


# -- closed loop -----------------------------------------------------------------------------

T_CL1_MAX_MARGIN_K = 0.5
"""Closed loop on the estimate vs the truth: T_cl1 max within 0.5 K (the sensors' 0.3 K noise
filtered, plus the estimate's lag)."""


def test_pi_closed_loop_with_ekf_close_to_perfect_measurement(selv_35):
    ref = _run_pi(selv_35).summary
    est = _run_pi(selv_35, ExtendedKalmanFilter(), seed=3).summary
    assert abs(est["t_cl1_max_c"] - ref["t_cl1_max_c"]) < T_CL1_MAX_MARGIN_K
    assert abs(est["t_cl1_mean_c"] - ref["t_cl1_mean_c"]) < 0.2
    assert est["energy_kwh"] == pytest.approx(ref["energy_kwh"], rel=0.05)
    assert est["estimator"] == "ekf" and "estimator" not in ref


def test_nmpc_closed_loop_with_ekf(selv_35):
    nmpc = pytest.importorskip("truckcool.control.nmpc")
    dist = selv_35[selv_35["t_s"] <= 900].reset_index(drop=True)
    ref = simulate(nmpc.NMPCController(nmpc.NMPCConfig(), Params()), dist).summary
    est = simulate(nmpc.NMPCController(nmpc.NMPCConfig(), Params()), dist,
                   estimator=ExtendedKalmanFilter(), seed=3).summary
    assert abs(est["t_cl1_max_c"] - ref["t_cl1_max_c"]) < T_CL1_MAX_MARGIN_K
    assert est["est_max_err_t_m_k"] < 1.0
    assert est["energy_kwh"] == pytest.approx(ref["energy_kwh"], rel=0.1)


def test_mismatched_filter_model_still_tracks_coolant(selv_35):
    """The filter's own parameters may differ from the plant's: 30 % off R_Moil and the motor's
    air-side coefficient. The measured coolant stays well estimated; T_M degrades but stays
    bounded (a few K), which is what a mismatch study would quantify."""
    c = CircuitParams()
    wrong = c.model_copy(update={"r_m_oil_k_per_w": 1.3 * c.r_m_oil_k_per_w,
                                 "alpha_m_air_w_per_m2_k": 0.7 * c.alpha_m_air_w_per_m2_k})
    ekf = ExtendedKalmanFilter(params=wrong)
    s = _run_pi(selv_35, ekf, seed=4).summary
    assert s["est_rmse_t_cl1_k"] < 0.3
    assert s["est_max_err_t_m_k"] < 5.0


def test_same_seed_same_run_other_seed_other_noise(selv_35):
    dist = selv_35[selv_35["t_s"] <= 300].reset_index(drop=True)
    ekfs = [ExtendedKalmanFilter() for _ in range(3)]
    a, b, _ = (_run_pi(dist, e, seed=s) for e, s in zip(ekfs, (11, 11, 12), strict=True))
    assert np.array_equal(a.states_c, b.states_c) and np.array_equal(a.inputs, b.inputs)
    ha, hb, hc = (e.history for e in ekfs)
    assert np.array_equal(ha["reading_c"], hb["reading_c"])
    assert np.array_equal(ha["estimate_c"], hb["estimate_c"])
    assert a.summary["est_rmse_t_m_k"] == b.summary["est_rmse_t_m_k"]
    assert not np.array_equal(ha["reading_c"], hc["reading_c"])


def test_run_case_and_cli_take_an_estimator(tmp_path, capsys):
    from truckcool.cli.main import main

    plain = run_case("selv-like", 35.0, "pi", duration_s=120)
    assert "estimator" not in plain.summary
    case = run_case("selv-like", 35.0, "pi", duration_s=120, estimator="ekf", sensor_noise_k=0.2)
    assert case.summary["estimator"] == "ekf" and case.summary["est_sensor_noise_k"] == 0.2
    out = tmp_path / "run"
    assert main(["simulate", "--controller", "pi", "--duration", "120", "--estimator", "ekf",
                 "--out", str(out), "--json"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["estimator"] == "ekf" and "est_rmse_t_m_k" in summary
    assert summary["est_max_err_t_m_k"] is None  # 120 s run, settling time 600 s
    est = pd.read_parquet(out / "estimates.parquet")
    assert len(est) == 120 and {"t_m_est_c", "t_m_std_k", "t_m_true_c", "t_cl1_reading_c"} <= set(est)
    rmse = float(np.sqrt(np.mean((est["t_m_est_c"] - est["t_m_true_c"]) ** 2)))
    assert rmse == pytest.approx(summary["est_rmse_t_m_k"])
    capsys.readouterr()
    bad = tmp_path / "bad"
    assert main(["simulate", "--controller", "pi", "--duration", "60", "--estimator", "ekf", "--sensor-noise", "-1",
                 "--out", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "noise_std_k" in err and err.count("\n") == 1
    assert not bad.exists()


def test_filter_is_statistically_consistent_with_the_right_noise(selv_35):
    """Right model, (almost) no process noise, R = the sensors' true noise and quantisation:
    the normalised innovation squared averages the number of sensors (chi-square mean, 2).
    With the default process noise (a model that admits errors the plant does not make) the
    filter is conservative: NIS below 2."""
    tight = EKFSettings(process_noise_k2_per_s=(1e-8,) * 5, initial_std_k=0.5)
    s = _run_pi(selv_35, ExtendedKalmanFilter(tight), seed=5).summary
    assert s["est_nis_mean"] == pytest.approx(2.0, abs=0.25)
    default = _run_pi(selv_35, ExtendedKalmanFilter(), seed=5).summary
    assert default["est_nis_mean"] < 1.8


def test_run_config_estimator_table(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text('[estimator]\ninitial_std_k = 5.0\n[estimator.sensors]\n'
                   'measured = ["t_cl1_c", "t_cl2_c", "t_m_c"]\nnoise_std_k = 0.5\n')
    case = run_case("selv-like", 35.0, "pi", duration_s=120, params_file=cfg, estimator="ekf")
    assert case.summary["est_sensors"] == ["t_cl1_c", "t_cl2_c", "t_m_c"]
    assert case.summary["est_sensor_noise_k"] == 0.5
    typo = tmp_path / "typo.toml"
    typo.write_text('[estimator.sensors]\nnoise_std = 0.5\n')
    with pytest.raises(InputError) as exc:
        run_case("selv-like", 35.0, "pi", duration_s=120, params_file=typo, estimator="ekf")
    msg = str(exc.value)
    assert str(typo) in msg and "estimator.sensors.noise_std" in msg and "noise_std_k" in msg


def test_full_day_pi_with_ekf_matches_perfect_measurement():
    """The whole 9.7 h selv-like day at 40 degC: the EKF on the coolant sensors keeps every
    estimate within 1 K after settling and the PI's outcome within 0.1 K / 0.5 %."""
    from truckcool.vehicle import build_disturbances

    dist = build_disturbances("selv-like", 40.0)
    ref = _run_pi(dist).summary
    est = _run_pi(dist, ExtendedKalmanFilter(), seed=0).summary
    assert abs(est["t_cl1_max_c"] - ref["t_cl1_max_c"]) < 0.1
    assert abs(est["t_cl1_mean_c"] - ref["t_cl1_mean_c"]) < 0.05
    assert est["energy_kwh"] == pytest.approx(ref["energy_kwh"], rel=0.005)
    assert max(est[f"est_max_err_{n.removesuffix('_c')}_k"] for n in STATE_NAMES) < 1.0
