"""The closed-loop simulator: energy bookkeeping, metrics, sampling, clipping, robustness."""

import json

import numpy as np
import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.control import Command, Controller, PIController, RuleBasedController
from truckcool.errors import InputError
from truckcool.simulation import SUMMARY_KEYS, load_run_config, simulate
from truckcool.thermal import Plant


def synthetic(n_s=3600, ambient_c=35.0, aux_w=15000.0, motor_w=2500.0, v_kmh=70.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n_s, dtype=float)
    v = np.clip(v_kmh + 15 * np.sin(t / 400) + rng.normal(0, 2, n_s), 0, None)
    df = pd.DataFrame({
        "t_s": t,
        "q_loss_m_w": motor_w * (1 + 0.5 * np.sin(t / 250)),
        "q_loss_aux_w": np.full(n_s, aux_w),
        "v_kmh": v,
        "mdot_oil_kg_s": v / 90 * 0.6,
        "t_amb_c": np.full(n_s, ambient_c),
    })
    df["s_m"] = np.concatenate([[0.0], np.cumsum(v[:-1] / 3.6)])
    df.attrs["cycle"] = "synthetic"
    return df


def fan_w_by_hand(n_rpm):
    n = n_rpm * 100 / 2570
    return 2 * (4e-4 * n**3 - 1.04e-2 * n**2 + 0.791 * n)


def pump_w_by_hand(n_rpm):
    return 0.18405 * n_rpm + 4.4946e-9 * n_rpm**3


@pytest.fixture(scope="module")
def pi_run():
    return simulate(PIController(), synthetic())


def test_energy_is_integral_of_logged_power(pi_run):
    ts = pi_run.to_pandas()
    dt = np.diff(ts["t_s"].to_numpy())
    e_fan = np.sum(fan_w_by_hand(ts["n_fan_rpm"].to_numpy()[:-1]) * dt) / 3.6e6
    e_pump = np.sum(pump_w_by_hand(ts["n_pump_rpm"].to_numpy()[:-1]) * dt) / 3.6e6
    s = pi_run.summary
    assert s["energy_fan_kwh"] == pytest.approx(e_fan, rel=1e-9)
    assert s["energy_pump_kwh"] == pytest.approx(e_pump, rel=1e-9)
    assert s["energy_kwh"] == pytest.approx(e_fan + e_pump, rel=1e-12)
    assert s["e_cs_kwh_per_km"] == pytest.approx((e_fan + e_pump) / (ts["s_m"].iloc[-1] / 1e3))


def test_summary_agrees_with_timeseries(pi_run):
    s, ts = pi_run.summary, pi_run.to_pandas()
    assert list(s)[: len(SUMMARY_KEYS)] == list(SUMMARY_KEYS)
    for key in ("t_cl1", "t_aux", "t_cl2", "t_m", "t_oil"):
        assert s[f"{key}_mean_c"] == pytest.approx(ts[f"{key}_c"].mean())
        assert s[f"{key}_max_c"] == pytest.approx(ts[f"{key}_c"].max())
    assert s["duration_s"] == ts["t_s"].iloc[-1]
    assert s["limits_ok"] == (ts["t_cl1_c"].max() <= 60 and ts["t_aux_c"].max() < 85
                              and ts["t_cl2_c"].max() < 60 and ts["t_m_c"].max() < 110
                              and ts["t_oil_c"].max() < 90)
    json.dumps(s)  # JSON-safe


def test_closed_loop_states_match_open_loop_replay(pi_run):
    ts = pi_run.to_pandas()
    replay = Plant().simulate(pi_run.states_c[0], pi_run.inputs[:-1], 1.0)
    np.testing.assert_allclose(replay, pi_run.states_c, atol=1e-9)
    assert ts["n_pump_rpm"].between(1400, 5600).all() and ts["n_fan_rpm"].between(0, 2570).all()


def test_pi_holds_reference_when_cooling_suffices():
    res = simulate(PIController(), synthetic(ambient_c=35.0, aux_w=15000.0, motor_w=2500.0),
                   x0=[50.0, 50.0, 55.0, 50.0, 49.0])
    last_half = res.states_c[1800:, 3]
    assert abs(last_half.mean() - 48.0) < 0.3  # the PI loops chatter tightly around 48 degC
    assert last_half.max() < 49.0


class Recorder(Controller):
    """A 10 s controller that asks for out-of-range speeds, to test sampling and clipping."""

    name = "recorder"
    sample_time_s = 10.0
    preview_s = 30

    def __init__(self):
        self.calls = []

    def reset(self):
        self.calls.clear()

    def step(self, meas):
        self.calls.append((meas.t_s, meas.preview.copy(), meas.last_command))
        k = len(self.calls)
        return Command(5000.0 if k % 2 else -100.0, 9000.0 if k % 2 else 0.0)


def test_sample_time_zero_order_hold_preview_and_clipping():
    df = synthetic(n_s=101)
    rec = Recorder()
    res = simulate(rec, df)
    assert [c[0] for c in rec.calls] == [float(t) for t in range(0, 100, 10)]
    d = df[["q_loss_m_w", "q_loss_aux_w", "v_kmh", "mdot_oil_kg_s", "t_amb_c"]].to_numpy()
    np.testing.assert_array_equal(rec.calls[0][1], d[0:30])
    last = rec.calls[-1][1]  # preview past the end repeats the last row
    np.testing.assert_array_equal(last[:11], d[90:101])
    np.testing.assert_array_equal(last[11:], np.repeat(d[-1:], 19, axis=0))
    assert rec.calls[1][2] == Command(2570.0, 5600.0)  # clipped command is what was applied
    fan = res.inputs[:, 5]
    for k in range(0, 100, 10):
        assert np.all(fan[k:k + 10] == fan[k])
    assert set(np.unique(fan)) == {0.0, 2570.0}
    assert set(np.unique(res.inputs[:, 6])) == {1400.0, 5600.0}


@pytest.mark.parametrize("case", ["standstill", "hot", "cold"])
def test_edge_days_run_cleanly(case):
    if case == "standstill":
        df = synthetic(n_s=1800, v_kmh=0.0, motor_w=0.0, aux_w=3000.0)
        df["v_kmh"] = 0.0
        df["mdot_oil_kg_s"] = 0.0
        df["s_m"] = 0.0
    elif case == "hot":
        df = synthetic(n_s=1800, ambient_c=45.0, aux_w=25000.0, motor_w=6000.0)
    else:
        df = synthetic(n_s=1800, ambient_c=0.0)
    for ctrl in (RuleBasedController(), PIController()):
        res = simulate(ctrl, df)
        assert np.all(np.isfinite(res.states_c))
        s = res.summary
        assert np.isfinite(s["energy_kwh"]) and s["energy_kwh"] > 0
        # heat only flows in from the loads: nothing may fall below ambient
        assert res.states_c.min() >= df["t_amb_c"].min() - 1e-6
    if case == "standstill":
        assert np.isnan(s["e_cs_kwh_per_km"])  # no distance: e_CS undefined, not infinite
    if case == "hot":
        assert s["t_cl1_max_c"] > 48.0


def test_config_typo_refused(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text("[circuit]\nm_m_kgg = 900.0\n")
    with pytest.raises(InputError) as err:
        load_run_config(cfg)
    msg = str(err.value)
    assert "\n" not in msg and str(cfg) in msg and "m_m_kgg" in msg and "m_m_kg" in msg
    cfg.write_text("[simulaton]\n")
    with pytest.raises(InputError, match="unknown section"):
        load_run_config(cfg)


def test_cli_config_typo_exits_2_without_traceback(tmp_path, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text("[circuit]\nr_aux_cl_k_per_w = -1.0\n")
    out = tmp_path / "out"
    assert main(["simulate", "--config", str(cfg), "--out", str(out), "--duration", "60"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "r_aux_cl_k_per_w" in err
    assert "Traceback" not in err and not out.exists()


def test_bad_disturbances_refused():
    df = synthetic(n_s=20).drop(columns=["t_amb_c"])
    with pytest.raises(InputError, match="t_amb_c"):
        simulate(PIController(), df)
    df = synthetic(n_s=20)
    df.loc[5, "v_kmh"] = np.nan
    with pytest.raises(InputError, match="row 5"):
        simulate(PIController(), df)


def test_vehicle_section_sets_the_heat_loads(tmp_path):
    from truckcool.simulation import run_case

    light = tmp_path / "light.toml"
    light.write_text("[vehicle]\nm_payload_kg = 5000.0\n")
    full = run_case("selv-like", 35.0, "rb", duration_s=1800)
    empty = run_case("selv-like", 35.0, "rb", duration_s=1800, params_file=light)
    q_full = full.result.inputs[:, 0].mean()
    q_light = empty.result.inputs[:, 0].mean()
    assert q_light < 0.9 * q_full  # a lighter truck loses less in its motors
    assert empty.summary["t_m_mean_c"] < full.summary["t_m_mean_c"]
    light.write_text("[vehicle]\nm_payload_kgg = 5000.0\n")
    with pytest.raises(InputError, match="m_payload_kg"):
        load_run_config(light)
    light.write_text("[vehicle]\nm_payload_kg = -1.0\n")
    with pytest.raises(InputError, match="vehicle.m_payload_kg"):
        load_run_config(light)


def test_summary_json_is_strict_for_a_run_without_distance(tmp_path, capsys):
    cycle = tmp_path / "standstill.csv"
    cycle.write_text("t_s,v_kmh,grade_pct\n" + "".join(f"{t},0,0\n" for t in range(121)))
    out = tmp_path / "out"
    assert main(["simulate", "--cycle", str(cycle), "--controller", "rb", "--ambient", "30",
                 "--out", str(out), "--json"]) == 0
    printed = capsys.readouterr().out

    def refuse(token):
        raise ValueError(f"non-standard JSON constant {token}")

    for text in (printed, (out / "summary.json").read_text()):
        summary = json.loads(text, parse_constant=refuse)  # no NaN / Infinity anywhere
        assert summary["distance_km"] == 0.0 and summary["e_cs_kwh_per_km"] is None
        assert summary["energy_kwh"] > 0
