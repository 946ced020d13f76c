"""Identification and validation (paper 3.8-3.9) on the virtual test bench.

Reference facts the tests use: the bench is the shared plant with CircuitParams() (paper
Appendix A) as the truth; the fit model is the same CasADi model stepped at 1 s, the bench
at 0.25 s, so a noise-free record is reproduced by the truth to a few mK.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from truckcool.cli.main import main
from truckcool.identification import (
    ESTIMATED_NAMES,
    TABLE4_PARAMETERS,
    BenchSettings,
    SensorNoise,
    fit_parameters,
    identify_and_validate,
    run_bench,
    signal_metrics,
)
from truckcool.identification.bench import disturbance_profile, thermostat
from truckcool.identification.estimation import FitSettings, initial_state
from truckcool.identification.trajectory import TrajectoryModel
from truckcool.identification.uncertainty import identifiability, unit_covariance
from truckcool.params import CircuitParams, load_params
from truckcool.thermal import Plant
from truckcool.vehicle import VehicleParams
from truckcool.vehicle.longitudinal import gear_sequence, wheel_speed_rpm

TRUTH = CircuitParams()
SCALE = np.array([p.initial for p in TABLE4_PARAMETERS])
SHORT = BenchSettings(duration_h=1.5)  # every phase of the 6 h plan, scaled by 1/4


@pytest.fixture(scope="module")
def exact_short():
    return run_bench(settings=SHORT, noise=SensorNoise.none(), seed=11)


@pytest.fixture(scope="module")
def noisy_short():
    return run_bench(settings=SHORT, noise=SensorNoise(), seed=1)


def truth_theta():
    return np.array([getattr(TRUTH, n) for n in ESTIMATED_NAMES]) / SCALE


def test_trajectory_is_the_shared_plant_model(exact_short):
    rec = exact_short.slice(0, 1500)
    tm = TrajectoryModel(ESTIMATED_NAMES, SCALE, TRUTH, rec.dt_s)
    x0 = initial_state(rec)
    ours = tm.simulate(truth_theta(), x0, rec.inputs())
    plant = Plant(TRUTH).simulate(x0, rec.inputs()[:-1], rec.dt_s)
    np.testing.assert_allclose(ours, plant, atol=1e-10)
    # The bench integrates 4x finer; the 1 s model reproduces its record to a few mK.
    assert np.abs(ours[:, [3, 0, 1]] - rec.measured()).max() < 0.01


def test_sensitivities_match_central_differences(exact_short):
    rec = exact_short.slice(0, 1200)
    tm = TrajectoryModel(ESTIMATED_NAMES, SCALE, TRUTH, rec.dt_s)
    theta = truth_theta() * 1.1  # away from the truth, to test a general point
    x0 = initial_state(rec)
    states, sens = tm.simulate(theta, x0, rec.inputs(), sensitivities=True)
    np.testing.assert_allclose(states, tm.simulate(theta, x0, rec.inputs()), atol=1e-12)
    for j in range(len(ESTIMATED_NAMES)):
        h = 1e-5 * theta[j]
        e = np.zeros_like(theta)
        e[j] = h
        fd = (tm.simulate(theta + e, x0, rec.inputs())
              - tm.simulate(theta - e, x0, rec.inputs())) / (2 * h)
        scale = max(np.abs(fd).max(), 1e-8)
        assert np.abs(sens[:, :, j] - fd).max() < 1e-4 * scale + 1e-9, ESTIMATED_NAMES[j]


def test_initial_state_sensitivities_match_central_differences(exact_short):
    rec = exact_short.slice(0, 900)
    tm = TrajectoryModel(ESTIMATED_NAMES, SCALE, TRUTH, rec.dt_s)
    theta, x0 = truth_theta(), initial_state(rec) + np.array([5.0, 3.0, 2.0, 1.0, -1.0])
    states, sens, sens_x0 = tm.simulate(theta, x0, rec.inputs(), sensitivities=True,
                                        x0_sensitivities=True)
    np.testing.assert_allclose(sens, tm.simulate(theta, x0, rec.inputs(), sensitivities=True)[1],
                               atol=1e-12)
    np.testing.assert_allclose(sens_x0[0], np.eye(5))
    for j in range(5):
        e = np.zeros(5)
        e[j] = 1e-4
        fd = (tm.simulate(theta, x0 + e, rec.inputs())
              - tm.simulate(theta, x0 - e, rec.inputs())) / 2e-4
        assert np.abs(sens_x0[:, :, j] - fd).max() < 1e-5


def test_metrics_against_hand_calculation():
    y = np.array([10.0, 12.0, 14.0, 16.0])
    yhat = y + np.array([1.0, -1.0, 1.0, -1.0])
    m = signal_metrics(y, yhat)
    assert m["rmse_k"] == pytest.approx(1.0)
    assert m["nrmse_pct"] == pytest.approx(100 / 6)  # range 6 K
    assert m["r2"] == pytest.approx(1 - 4 / 20)  # SS_tot = 9 + 1 + 1 + 9
    assert signal_metrics(y, np.full(4, y.mean()))["r2"] == pytest.approx(0.0)


def test_identifiability_flags_flat_and_collinear_columns():
    rng = np.random.default_rng(0)
    j = rng.normal(size=(3000, 4))
    j[:, 2] = 2 * j[:, 1] + 1e-6 * rng.normal(size=3000)  # only a combination is determined
    j[:, 3] = 0.0  # no influence at all
    cov = unit_covariance(j, np.ones(4))
    verdict = identifiability(cov, np.ones(4), ("a", "b", "c", "d"), 0.3)
    assert verdict[0][0] and not verdict[1][0] and not verdict[2][0] and not verdict[3][0]
    assert "correlated" in verdict[1][1] and "(c)" in verdict[1][1]
    assert np.isinf(cov[3, 3])


def test_bench_sensors_follow_the_documented_noise_model():
    exact = run_bench(settings=BenchSettings(duration_h=0.3), noise=SensorNoise.none(), seed=4)
    noisy = run_bench(settings=BenchSettings(duration_h=0.3), noise=SensorNoise(), seed=4)
    again = run_bench(settings=BenchSettings(duration_h=0.3), noise=SensorNoise(), seed=4)
    np.testing.assert_array_equal(noisy.measured(), again.measured())  # seeded
    q = noisy.measured() / 0.1
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)  # 0.1 K quantisation
    # Same loads (the disturbance draws come first), different sensors. Fan/pump follow the
    # noisy T_cl1, so compare in the first minutes where the thermostat sits at its minimum.
    n = 300
    np.testing.assert_array_equal(noisy.q_loss_aux_w, exact.q_loss_aux_w)
    err = noisy.measured()[:n] - exact.measured()[:n]
    offset = err.mean(axis=0)
    assert np.all(np.abs(offset) <= 0.5 * 3.29 + 0.05)
    assert np.std(err - offset, axis=0) == pytest.approx(np.full(3, np.hypot(0.3, 0.1 / 12**0.5)),
                                                       rel=0.15)


def test_bench_campaign_shape():
    c = run_bench(seed=0)  # the full 6 h campaign, 1 Hz
    assert c.n_samples == 6 * 3600 and c.dt_s == 1.0
    t_min = c.t_s / 60
    assert np.all(c.t_amb_c[t_min <= 280] == 40.0) and c.t_amb_c[-1] == pytest.approx(25.0)
    assert c.q_loss_m_w.max() < 15_000 * 1.5 and 5_000 < np.median(c.q_loss_aux_w) < 25_000
    # the R85-style block: 30 min at full load, motor loss above 10 kW per motor on average
    full = (t_min >= 101) & (t_min < 129)
    assert c.q_loss_m_w[full].mean() > 10_000 and np.all(c.v_kmh[full] == 80.0)
    assert c.measured().max() < 110 and c.n_pump_rpm.min() >= 1400 and c.n_fan_rpm.max() <= 2570


def test_bench_motor_speed_is_the_vehicles_gearbox():
    vp = VehicleParams()
    d = disturbance_profile(SHORT, np.random.default_rng(0))
    gear = gear_sequence(d["v_kmh"], vp)
    assert set(np.unique(gear)) == {1, 2, 3}
    moving = d["v_kmh"] > 0
    ratio = d["n_m_rpm"][moving] / wheel_speed_rpm(d["v_kmh"][moving] / 3.6, vp)
    assert np.allclose(ratio, np.asarray(vp.gear_ratios())[gear[moving] - 1], rtol=1e-12)
    # the shift speeds are the vehicle's: with a later 2->3 upshift the motor turns faster
    # (2nd gear) on the way up through 50..70 km/h
    late_vp = VehicleParams(v_up_23_kmh=70.0)
    d_late = disturbance_profile(dataclasses.replace(SHORT, vehicle=late_vp),
                                 np.random.default_rng(0))
    late_gear = gear_sequence(d_late["v_kmh"], late_vp)
    second = (late_gear == 2) & (gear == 3)
    assert second.sum() > 10
    assert np.allclose(d_late["n_m_rpm"][second],
                       d["n_m_rpm"][second] * vp.i_gear_2 / vp.i_gear_3, rtol=1e-12)


def test_thermostat_rule():
    assert thermostat(45.0, False) == (600.0 + (2570 - 600) * 10 / 40, 1400.0, True)
    assert thermostat(38.0, False)[2] is False and thermostat(38.0, True)[2] is True
    assert thermostat(34.0, True)[0] == 0.0
    assert thermostat(80.0, True)[:2] == (2570.0, 5600.0)


def test_noise_free_fit_recovers_identifiable_parameters(exact_short):
    k = int((exact_short.t_s <= SHORT.split_s).sum())
    fit = fit_parameters(exact_short.slice(0, k))  # from the Table 4 start
    ident = {e.name for e in fit.estimates if e.identifiable}
    # These four are set by the data; the oil mass (time constant ~1 s), the PHX oil side
    # (negligible resistance at the bench's oil flows) and the radiator coefficient pairs
    # (Nu = a Re^b over a narrow Re range) are not, on this short campaign.
    assert {"alpha_m_air_w_per_m2_k", "r_m_oil_k_per_w", "r_aux_cl_k_per_w", "a2_phx"} <= ident
    assert {"m_oil_kg", "a1_phx", "b1_phx", "a2_rad"}.isdisjoint(ident)
    for e in fit.estimates:
        if e.identifiable:
            assert e.final == pytest.approx(getattr(TRUTH, e.name), rel=0.01), e.name
    assert fit.rms_c < 0.01 and fit.cost < 1e-4 * fit.initial_cost


def test_noisy_fit_meets_the_paper_criteria_on_held_out_data(noisy_short):
    rep = identify_and_validate(noisy_short, split_min=SHORT.split_s / 60)
    assert rep.split_index == int((noisy_short.t_s <= SHORT.split_s).sum())
    for sig, windows in rep.validation.metrics.items():
        v = windows["validation"]
        assert v["r2"] > 0.9 and v["nrmse_pct"] < 10, (sig, v)
    # and better than the Table 4 start itself
    start = identify_and_validate(noisy_short, split_min=SHORT.split_s / 60,
                                  settings=type(rep.settings)(max_nfev=1))
    assert rep.fit.cost < 0.2 * start.fit.cost


def test_estimated_sensor_offsets_remove_the_bias(noisy_short):
    """Extension: with per-sensor offsets as unknowns the physics is recovered far better.

    Only the differences between the offsets are determined: a common offset of all three
    sensors against the (exact) ambient trades off against the heat transfer to ambient.
    """
    exact = run_bench(settings=SHORT, noise=SensorNoise.none(), seed=1)  # same loads, same seed
    true_offsets = (noisy_short.measured() - exact.measured())[:200].mean(axis=0)
    settings = FitSettings(estimate_offsets=True)
    rep = identify_and_validate(noisy_short, split_min=SHORT.split_s / 60, settings=settings)
    est = rep.fit.offsets_k
    np.testing.assert_allclose(est[[0, 2]] - est[1], true_offsets[[0, 2]] - true_offsets[1],
                               atol=0.3)
    final = {e.name: e.final for e in rep.fit.estimates}
    for name in ("r_m_oil_k_per_w", "r_aux_cl_k_per_w"):
        assert final[name] == pytest.approx(getattr(TRUTH, name), rel=0.05), name
    for windows in rep.validation.metrics.values():
        assert windows["validation"]["r2"] > 0.9 and windows["validation"]["nrmse_pct"] < 10
    assert rep.provenance["sensor_offsets_k"]["t_oil"] == pytest.approx(est[2])


def test_cli_synthetic_writes_loadable_results(tmp_path, capsys):
    out = tmp_path / "res"
    status = main(["identify", "--synthetic", "--seed", "2", "--hours", "1", "--out", str(out),
                   "--json"])
    assert status == 0
    summary = json.loads(capsys.readouterr().out)
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"t_cl1", "t_m", "t_oil"}
    for windows in metrics.values():
        assert set(windows) == {"identification", "validation"}
        for m in windows.values():
            assert set(m) == {"rmse_k", "nrmse_pct", "r2"}
    params = json.loads((out / "parameters.json").read_text())
    assert set(params["parameters"]) == set(ESTIMATED_NAMES)
    prov = params["provenance"]
    assert prov["solver"]["method"] == "trf" and prov["solver"]["xtol"] == 1e-3
    assert prov["data_sha256"] and prov["nfev"] <= 100
    loaded = load_params(out / "params.toml")
    for name, p in params["parameters"].items():
        assert getattr(loaded.circuit, name) == pytest.approx(p["final"], rel=1e-12)
        assert summary["parameters"][name] == pytest.approx(p["final"], rel=1e-12)
    assert (out / "validation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "campaign.csv").exists() and not list(out.glob("*.part"))


@pytest.mark.slow
def test_full_campaign_noise_free_recovery():
    c = run_bench(noise=SensorNoise.none(), seed=0)
    k = int((c.t_s <= 280 * 60).sum())
    fit = fit_parameters(c.slice(0, k))
    ident = {e.name for e in fit.estimates if e.identifiable}
    assert {"alpha_m_air_w_per_m2_k", "r_m_oil_k_per_w", "r_aux_cl_k_per_w", "a2_phx",
            "b2_phx", "a1_rad", "b1_rad"} <= ident
    for e in fit.estimates:
        if e.identifiable:
            assert e.final == pytest.approx(getattr(TRUTH, e.name), rel=0.01), e.name


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(8))
def test_full_campaign_noisy_meets_paper_criteria(seed):
    rep = identify_and_validate(run_bench(seed=seed))
    for sig, windows in rep.validation.metrics.items():
        v = windows["validation"]
        assert v["r2"] > 0.9 and v["nrmse_pct"] < 10, (seed, sig, v)


def test_intervals_respect_the_physics_of_each_parameter():
    from truckcool.identification.estimation import interval95

    lo, hi = interval95(2.5, 10.0, True)  # a mass with a huge standard deviation
    assert lo > 0 and hi > 2.5 and lo * hi == pytest.approx(2.5**2)  # symmetric on log scale
    assert interval95(0.5, 2.0, False, (0.0, 10.0)) == (0.0, pytest.approx(4.42))
    assert interval95(1.0, 0.01, False) == pytest.approx((1.0 - 0.0196, 1.0 + 0.0196))


def test_identify_prints_its_tables_on_stdout_with_reasons(tmp_path, capsys):
    from truckcool.cli.main import main

    assert main(["identify", "--synthetic", "--hours", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Table 4 parameters" in out and "validation metrics" in out
    assert "identifiable: the data fix the parameter" in out
    assert "campaign.csv" in out and "reuse with --data" in out
    import json

    params = json.loads((tmp_path / "parameters.json").read_text())["parameters"]
    for name in ("m_oil_kg", "r_m_oil_k_per_w", "r_aux_cl_k_per_w"):
        assert params[name]["ci95"][0] > 0  # no negative masses or resistances
