"""Forecasts: perfect is today's preview exactly, the others have their stated error statistics."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from truckcool.control.base import DISTURBANCE_NAMES, Command, Controller, Measurement
from truckcool.errors import InputError
from truckcool.forecast import (
    FileForecast,
    ForecastSettings,
    HoldForecast,
    NoisyForecast,
    PerfectForecast,
    make_forecast,
)
from truckcool.simulation import simulate

H = 120


def _disturbances(n: int = 1800) -> pd.DataFrame:
    t = np.arange(n, dtype=float)
    return pd.DataFrame({
        "t_s": t,
        "q_loss_m_w": 3000.0 + 1500.0 * np.sin(t / 97.0),
        "q_loss_aux_w": 15000.0 + 4000.0 * np.sin(t / 211.0),
        "v_kmh": 60.0 + 20.0 * np.sin(t / 150.0),
        "mdot_oil_kg_s": 0.5 + 0.2 * np.sin(t / 150.0),
        "t_amb_c": 35.0 + 0.001 * t,
    })


class Recorder(Controller):
    """A predictive-looking controller that records what it is shown."""

    name = "recorder"
    sample_time_s = 10.0
    preview_s = H

    def reset(self) -> None:
        self.previews: list[tuple[float, np.ndarray]] = []

    def step(self, meas: Measurement) -> Command:
        self.previews.append((meas.t_s, np.array(meas.preview)))
        return Command(1000.0, 3000.0)


def _truth_padded(df):
    d = df[list(DISTURBANCE_NAMES)].to_numpy(float)
    return np.vstack([d, np.repeat(d[-1:], H, axis=0)])


def test_perfect_is_exactly_the_preview_the_simulator_gave_before_forecasts():
    df = _disturbances()
    truth = _truth_padded(df)
    for fc in (None, PerfectForecast()):
        rec = Recorder()
        res = simulate(rec, df, forecast=fc)
        for t_s, preview in rec.previews:
            k = int(t_s)
            assert np.array_equal(preview, truth[k:k + H])  # bit for bit, cycle end included
        assert res.summary["forecast"] == "perfect"
        assert all(res.summary[f"forecast_rmse_{c}"] == 0.0 for c in DISTURBANCE_NAMES)


def test_feedback_controllers_get_no_preview_and_no_forecast():
    from truckcool.control import PIController

    res = simulate(PIController(), _disturbances(300), forecast=NoisyForecast())
    assert res.summary["forecast"] == "none"
    assert res.summary["forecast_rmse_v_kmh"] is None


def test_hold_repeats_the_current_disturbance():
    df = _disturbances()
    rec = Recorder()
    res = simulate(rec, df, forecast=HoldForecast())
    d = df[list(DISTURBANCE_NAMES)].to_numpy(float)
    for t_s, preview in rec.previews:
        assert np.array_equal(preview, np.repeat(d[int(t_s)][None], H, axis=0))
    assert res.summary["forecast"] == "hold"
    assert res.summary["forecast_rmse_v_kmh"] > 1.0  # the speed does change over 2 min


def test_noisy_errors_start_at_zero_and_grow_with_lead_as_specified():
    settings = ForecastSettings(kind="noisy", error=0.2, ambient_error_k=1.5,
                                correlation_s=300.0, reference_lead_s=120.0)
    fc = NoisyForecast(settings)
    truth = np.tile([2000.0, 10000.0, 50.0, 0.4, 30.0], (400, 1))
    fc.reset(truth, np.random.default_rng(7), {})
    draws = np.array([fc.preview(0, H) for _ in range(4000)])
    rel = draws / truth[:H] - 1.0
    amb = draws[:, :, 4] - truth[:H, 4]
    assert np.all(rel[:, 0] == 0.0) and np.all(amb[:, 0] == 0.0)  # now is measured
    std = rel.std(axis=0)
    expected = fc.error_std(np.arange(H))
    for lead in (10, 30, 60, 119):
        assert std[lead, :4] == pytest.approx(expected[lead, :4], rel=0.06)
        assert amb[:, lead].std() == pytest.approx(expected[lead, 4], rel=0.06)
    # at the reference lead the error has its stated size; it grows monotonically
    assert fc.error_std([120.0])[0, 0] == pytest.approx(0.2)
    assert fc.error_std([120.0])[0, 4] == pytest.approx(1.5)
    assert np.all(np.diff(expected[:, 0]) > 0)
    assert np.abs(rel.mean(axis=0)[:, :4]).max() < 0.02  # unbiased
    # AR(1) along the lead: neighbouring leads are strongly correlated
    assert np.corrcoef(rel[:, 60, 1], rel[:, 61, 1])[0, 1] > 0.95


def test_noisy_runs_are_seeded():
    df = _disturbances()
    runs = []
    for seed in (3, 3, 4):
        rec = Recorder()
        simulate(rec, df, forecast=NoisyForecast(), seed=seed)
        runs.append(np.array([p for _, p in rec.previews]))
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_noisy_rmse_in_the_summary_matches_the_error_model():
    df = _disturbances(3600)
    res = simulate(Recorder(), df, forecast=NoisyForecast(ForecastSettings(kind="noisy",
                                                                           error=0.1)))
    fc = NoisyForecast(ForecastSettings(kind="noisy", error=0.1))
    # RMS over leads 0..119 of the relative std, times the (slowly varying) speed
    rel_rms = float(np.sqrt(np.mean(fc.error_std(np.arange(H))[:, 2] ** 2)))
    v = df["v_kmh"].to_numpy()
    assert res.summary["forecast_rmse_v_kmh"] == pytest.approx(rel_rms * np.sqrt(np.mean(v**2)),
                                                               rel=0.15)


def test_a_forecast_file_feeds_the_controller(tmp_path):
    df = _disturbances(600)
    truth = _truth_padded(df)
    rows = []
    for k in range(0, 600, 10):
        for lead in range(60):  # shorter than the horizon: the last lead is held
            rows.append({"t_s": k, "lead_s": lead,
                         **dict(zip(DISTURBANCE_NAMES, truth[k + lead] * 1.1, strict=True))})
    path = tmp_path / "fc.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    rec = Recorder()
    res = simulate(rec, df, forecast=make_forecast(ForecastSettings(kind="file", file=str(path))))
    for t_s, preview in rec.previews:
        k = int(t_s)
        assert np.array_equal(preview[0], truth[k])  # now is measured
        assert np.allclose(preview[1:60], truth[k + 1:k + 60] * 1.1)
        assert np.allclose(preview[60:], truth[k + 59] * 1.1)
    assert res.summary["forecast"] == "file"


def test_bad_forecast_files_are_one_line_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,lead_s,v_kmh\n0,0,50\n")
    with pytest.raises(InputError, match="lacks column.*q_loss_m_w, q_loss_aux_w, mdot_oil"):
        FileForecast(bad)
    gap = tmp_path / "gap.csv"
    cols = ",".join(DISTURBANCE_NAMES)
    gap.write_text(f"t_s,lead_s,{cols}\n0,0,1,1,1,1,1\n0,2,1,1,1,1,1\n")
    with pytest.raises(InputError, match="without gaps"):
        FileForecast(gap)
    short = tmp_path / "short.csv"
    short.write_text(f"t_s,lead_s,{cols}\n0,0,1,1,1,1,1\n")
    with pytest.raises(InputError, match="no forecast issued at t_s = 10"):
        simulate(Recorder(), _disturbances(60), forecast=FileForecast(short))
    with pytest.raises(InputError, match="needs file"):
        from truckcool.simulation import run_config_from_dict

        run_config_from_dict({"forecast": {"kind": "file"}})


def test_forecast_through_the_command_line(tmp_path, capsys):
    import json

    from truckcool.cli.main import main

    assert main(["simulate", "--controller", "pi", "--duration", "60", "--forecast", "bogus",
                 "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
    assert "choose perfect, hold, route, noisy or a" in capsys.readouterr().err
    assert main(["simulate", "--controller", "pi", "--duration", "60", "--forecast", "noisy",
                 "--forecast-error", "5", "--out", str(tmp_path / "y")]) == 2
    assert "forecast.error = 5.0" in capsys.readouterr().err
    assert main(["simulate", "--controller", "pi", "--duration", "60", "--forecast", "hold",
                 "--json", "--out", str(tmp_path / "z")]) == 0
    summary = json.loads((tmp_path / "z" / "summary.json").read_text())
    assert summary["forecast"] == "none"  # PI has no preview: nothing to forecast


@pytest.fixture(scope="module")
def selv_35():
    from truckcool.vehicle import build_disturbances

    return build_disturbances("selv-like", 35.0)


def _route(df, speed_error, ambient_error_k, seed=0):
    from truckcool.forecast.route import RouteForecast

    fc = RouteForecast(speed_error, ambient_error_k)
    fc.reset(_truth_padded(df), np.random.default_rng(seed), {"disturbances": df})
    return fc


def test_route_without_errors_is_the_true_future(selv_35):
    fc = _route(selv_35, 0.0, 0.0)
    truth = _truth_padded(selv_35)
    for k in (0, 1000, 7777, 20000):
        # the same drivetrain -> loss map -> EMS chain from the current gear and SoC
        assert np.allclose(fc.preview(k, H), truth[k:k + H], rtol=1e-12, atol=1e-9)


def test_route_speed_error_grows_with_lead_as_specified(selv_35):
    fc = _route(selv_35, 0.1, 0.0)
    fc._v_m_s = np.full_like(fc._v_m_s, 20.0)  # a constant nominal speed isolates the warp
    paths = np.array([fc.speed_path(5000, H)[0] for _ in range(3000)])
    rel = paths / 20.0 - 1.0
    assert np.all(rel[:, 0] == 0.0)
    assert rel[:, 119].std() == pytest.approx(0.1 * np.sqrt(
        (1 - fc.phi ** 238) / (1 - fc.phi ** 240)), rel=0.08)
    assert rel[:, 30].std() < rel[:, 119].std()


def test_route_errors_reach_the_loads_through_the_vehicle(selv_35):
    truth = _truth_padded(selv_35)
    fc = _route(selv_35, 0.2, 0.5, seed=3)
    k = 5000
    p = fc.preview(k, H)
    assert np.array_equal(p[0], truth[k])  # now is measured
    # speed, motor loss and oil flow all move with the forecast speed; ambient from weather
    for name in ("v_kmh", "q_loss_m_w", "mdot_oil_kg_s", "t_amb_c"):
        j = DISTURBANCE_NAMES.index(name)
        assert not np.allclose(p[1:, j], truth[k + 1:k + H, j])
    # the oil flow is the pump's at the motor speed of the forecast speed (Eq. 23 via gears)
    assert np.all(p[:, DISTURBANCE_NAMES.index("mdot_oil_kg_s")] >= 0)


def test_route_needs_the_drive_behind_the_disturbances():
    from truckcool.forecast.route import RouteForecast

    with pytest.raises(InputError, match="gear, soc are missing"):
        simulate(Recorder(), _disturbances(300), forecast=RouteForecast())
