"""Time-varying ambient (a cycle's t_amb_c column, a weather file) and runs on logged
disturbances (``simulate --disturbances``) (issue 14, items 6 and 7)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.control import Command, Controller
from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.cycles import read_cycle_file
from truckcool.cycles.weather import read_weather
from truckcool.errors import InputError
from truckcool.forecast import PerfectForecast
from truckcool.provenance import file_sha256
from truckcool.simulation import run_case
from truckcool.simulation.loop import simulate
from truckcool.vehicle import build_disturbances

AMB = DISTURBANCE_NAMES.index("t_amb_c")
# a 3 km distance-based cycle: stand 5 s, drive at 60 km/h, stop
CYCLE = "s_m,v_kmh,grade_pct,stop_s\n0,0,0,5\n10,60,0.5,0\n3000,0,0,0\n"


@pytest.fixture
def cycle_file(tmp_path):
    p = tmp_path / "road.csv"
    p.write_text(CYCLE)
    return p


def test_cycle_t_amb_column_drives_the_ambient_over_distance(tmp_path):
    p = tmp_path / "warming.csv"
    p.write_text("s_m,v_kmh,grade_pct,stop_s,t_amb_c\n0,0,0,5,10\n10,60,0.5,0,10\n"
                 "3000,0,0,0,40\n")
    cyc = read_cycle_file(p)
    np.testing.assert_array_equal(cyc.t_amb_c, [10, 10, 40])
    d = build_disturbances(cyc, 25.0)  # the cycle's own ambient takes precedence
    expected = np.interp(d["s_m"], [0, 10, 3000], [10, 10, 40])
    np.testing.assert_allclose(d["t_amb_c"], expected, rtol=0, atol=1e-12)
    assert d["t_amb_c"].iloc[0] == 10 and d["t_amb_c"].iloc[-1] == pytest.approx(40, abs=0.2)
    assert d.attrs["ambient_c"] == pytest.approx(float(np.mean(expected)))


def test_cycle_ambient_limits_apply_per_row(tmp_path):
    p = tmp_path / "hot.csv"
    p.write_text("t_s,v_kmh,grade_pct,t_amb_c\n0,0,0,30\n1,10,0,61\n2,10,0,30\n")
    with pytest.raises(InputError, match=r"hot.csv:3: column 't_amb_c': 61 degC is outside"):
        read_cycle_file(p)
    q = tmp_path / "kelvin.csv"
    q.write_text("t_s,v_kmh,grade_pct,t_amb_k\n0,0,0,300\n1,10,0,301\n2,10,0,302\n")
    np.testing.assert_allclose(read_cycle_file(q).t_amb_c, [26.85, 27.85, 28.85])


def test_weather_file_over_time_and_distance(tmp_path, cycle_file):
    w = tmp_path / "w_t.csv"
    w.write_text("t_s;t_amb_c\n0;5,0\n100;25,0\n10000;25,0\n")  # German Excel dialect too
    d = build_disturbances(read_cycle_file(cycle_file), None, weather=read_weather(w))
    np.testing.assert_allclose(d["t_amb_c"], np.interp(d["t_s"], [0, 100, 1e4], [5, 25, 25]))
    ws = tmp_path / "w_s.csv"
    ws.write_text("s_km,t_amb_c\n0,0\n3,30\n")
    d2 = build_disturbances(read_cycle_file(cycle_file), None, weather=read_weather(ws))
    np.testing.assert_allclose(d2["t_amb_c"], d2["s_m"] / 100.0, atol=1e-9)


@pytest.mark.parametrize("text, words", [
    ("t_s,t_amb_c\n0,20\n10,20\n", "extend the file over the whole run"),
    ("t_s,t_amb_c\n0,20\n5,20\n5,21\n", "w.csv:4: column 't_s' is not increasing"),
    ("t_s,t_amb_c\n0,20\n1e5,-41\n", "w.csv:3: column 't_amb_c': -41 degC is outside"),
    ("t_s,s_m,t_amb_c\n0,0,20\n1e5,3000,20\n", "not both"),
    ("x,y\n0,20\n", "missing columns t_amb_c (ambient temperature, degC); t_s"),
])
def test_bad_weather_files_are_one_line_errors(tmp_path, cycle_file, text, words):
    w = tmp_path / "w.csv"
    w.write_text(text)
    with pytest.raises(InputError) as err:
        run_case(str(cycle_file), None, "rb", weather=w)
    assert words in str(err.value) and "\n" not in str(err.value)


class _Recorder(Controller):
    """Records the ambient the controller's preview holds."""

    name = "recorder"
    sample_time_s = 10.0
    preview_s = 60

    def reset(self) -> None:
        self.previews: list[tuple[float, np.ndarray]] = []

    def step(self, meas) -> Command:
        self.previews.append((meas.t_s, np.array(meas.preview)[:, AMB]))
        return Command(1000.0, 3000.0)


def test_the_preview_sees_the_varying_ambient(tmp_path, cycle_file):
    w = tmp_path / "w.csv"
    w.write_text("t_s,t_amb_c\n0,10\n1000,50\n")
    d = build_disturbances(read_cycle_file(cycle_file), None, weather=read_weather(w))
    rec = _Recorder()
    simulate(rec, d, forecast=PerfectForecast())
    t, preview = rec.previews[3]
    np.testing.assert_allclose(preview, 10 + 0.04 * (t + np.arange(60)), atol=1e-9)


def test_simulate_cli_weather(tmp_path, cycle_file, capsys):
    w = tmp_path / "w.csv"
    w.write_text("t_s,t_amb_c\n0,10\n1000,50\n")
    out = tmp_path / "o"
    assert main(["simulate", "--cycle", str(cycle_file), "--weather", str(w), "--controller",
                 "rb", "--out", str(out), "--no-html"]) == 0
    ts = pd.read_parquet(out / "timeseries.parquet")
    np.testing.assert_allclose(ts["t_amb_c"], 10 + 0.04 * ts["t_s"], atol=1e-9)
    assert "(mean)" in capsys.readouterr().out
    identity = json.loads((out / "run.json").read_text())["identity"]
    assert identity["weather_sha256"] == file_sha256(w)
    assert main(["simulate", "--cycle", str(cycle_file), "--weather", str(w), "--ambient", "30",
                 "--controller", "rb", "--out", str(tmp_path / "o2")]) == 2
    assert "not both" in capsys.readouterr().err


# --- logged disturbances -----------------------------------------------------------------

def test_round_trip_disturbances_then_simulate(tmp_path, capsys):
    d = tmp_path / "d.parquet"
    assert main(["disturbances", "--cycle", "selv-like", "--ambient", "33", "-o", str(d)]) == 0
    capsys.readouterr()
    common = ["--controller", "pi", "--duration", "900", "--no-html", "--json"]
    assert main(["simulate", "--cycle", "selv-like", "--ambient", "33", "--out",
                 str(tmp_path / "a"), *common]) == 0
    by_cycle = json.loads(capsys.readouterr().out)
    assert main(["simulate", "--disturbances", str(d), "--out", str(tmp_path / "b"),
                 *common]) == 0
    by_file = json.loads(capsys.readouterr().out)
    assert by_file["energy_kwh"] == pytest.approx(by_cycle["energy_kwh"], rel=1e-9)
    assert by_file["energy_kwh"] > 0 and by_file["ambient_c"] == 33
    identity = json.loads((tmp_path / "b" / "run.json").read_text())["identity"]
    assert identity["disturbances_sha256"] == file_sha256(d)
    assert identity["cycle_sha256"] is None
    # the same log as a German Excel CSV
    csv = tmp_path / "d.csv"
    pd.read_parquet(d).to_csv(csv, index=False, sep=";", decimal=",")
    assert main(["simulate", "--disturbances", str(csv), "--out", str(tmp_path / "c"),
                 *common]) == 0
    by_csv = json.loads(capsys.readouterr().out)
    assert by_csv["energy_kwh"] == pytest.approx(by_cycle["energy_kwh"], rel=1e-9)


@pytest.mark.parametrize("frame_edit, words", [
    (lambda f: f.drop(columns=["q_loss_m_w", "v_kmh"]), "missing column(s) q_loss_m_w, v_kmh"),
    (lambda f: f.assign(t_s=f["t_s"] * 2), "t_s must run 0, 1, 2"),
    (lambda f: f.assign(v_kmh=f["v_kmh"].astype(object).where(f.index != 3, "schnell")),
     "column 'v_kmh': value 'schnell' is not a finite number (line 5)"),
    (lambda f: f.assign(t_amb_c=f["t_amb_c"].where(f.index != 2, 70.0)),
     "column 't_amb_c': 70 degC is outside"),
])
def test_bad_disturbance_files_are_one_line_errors(tmp_path, capsys, frame_edit, words):
    t = np.arange(20.0)
    f = pd.DataFrame({"t_s": t, "q_loss_m_w": 3000.0, "q_loss_aux_w": 1.5e4, "v_kmh": 40.0,
                      "mdot_oil_kg_s": 0.3, "t_amb_c": 25.0})
    p = tmp_path / "bad.csv"
    frame_edit(f).to_csv(p, index=False)
    out = tmp_path / "o"
    assert main(["simulate", "--disturbances", str(p), "--controller", "rb", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {p}") and err.count("\n") == 1 and words in err, err
    assert not (out / "summary.json").exists()
    assert main(["simulate", "--disturbances", str(tmp_path / "nope.parquet"), "--out",
                 str(out)]) == 2
    assert "not found" in capsys.readouterr().err


def test_disturbances_excludes_cycle_options(tmp_path, capsys, cycle_file):
    t = np.arange(10.0)
    p = tmp_path / "log.csv"
    pd.DataFrame({"t_s": t, "q_loss_m_w": 3000.0, "q_loss_aux_w": 1.5e4, "v_kmh": 40.0,
                  "mdot_oil_kg_s": 0.3}).to_csv(p, index=False)
    assert main(["simulate", "--disturbances", str(p), "--cycle", str(cycle_file), "--out",
                 str(tmp_path / "o")]) == 2
    assert "not to --disturbances" in capsys.readouterr().err
    # no t_amb_c in the log: the ambient must be given, and then fills the column
    assert main(["simulate", "--disturbances", str(p), "--controller", "rb", "--out",
                 str(tmp_path / "o")]) == 2
    assert "no t_amb_c column" in capsys.readouterr().err
    assert main(["simulate", "--disturbances", str(p), "--ambient", "12", "--controller", "rb",
                 "--out", str(tmp_path / "o"), "--no-html"]) == 0
    assert (pd.read_parquet(tmp_path / "o" / "timeseries.parquet")["t_amb_c"] == 12).all()


def test_weather_must_cover_only_the_simulated_part(tmp_path, cycle_file):
    w = tmp_path / "w.csv"
    w.write_text("t_s,t_amb_c\n0,20\n60,26\n")
    case = run_case(str(cycle_file), None, "rb", weather=w, duration_s=50, keep_timeseries=True)
    np.testing.assert_allclose(case.timeseries["t_amb_c"], 20 + 0.1 * case.timeseries["t_s"])
    with pytest.raises(InputError, match="extend the file over the whole run"):
        run_case(str(cycle_file), None, "rb", weather=w, duration_s=100)


def test_simulate_cli_cycle_with_its_own_ambient(tmp_path, capsys):
    p = tmp_path / "warming.csv"
    p.write_text("s_m,v_kmh,grade_pct,stop_s,t_amb_c\n0,0,0,5,10\n10,60,0.5,0,10\n"
                 "3000,0,0,0,40\n")
    assert main(["simulate", "--cycle", str(p), "--controller", "rb", "--ambient", "30",
                 "--out", str(tmp_path / "o")]) == 2
    assert "own t_amb_c column: drop --ambient" in capsys.readouterr().err
    assert main(["simulate", "--cycle", str(p), "--controller", "rb", "--no-html",
                 "--json", "--out", str(tmp_path / "o")]) == 0
    summary = json.loads(capsys.readouterr().out)
    ts = pd.read_parquet(tmp_path / "o" / "timeseries.parquet")
    assert ts["t_amb_c"].iloc[0] == 10 and ts["t_amb_c"].max() > 39
    assert summary["ambient_c"] == pytest.approx(ts["t_amb_c"].mean())
