"""Implausible inputs are refused before any simulation, with file, line and the likely cause.

Hard limits (always): speeds above 150 km/h, ambient outside -40..60 degC, a duration beyond
the cycle, negative or decreasing distance / time, absurd cycle lengths. Warnings (refused
unless ``allow_implausible`` / ``--force``): speeds that look like m/s under a km/h header.
None of the shipped or generated cycles trips any of them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from truckcool import params as tc_params
from truckcool.cli.main import main
from truckcool.cycles import load_cycle, read_cycle_file, readers
from truckcool.cycles.selv import selv_like_cycle
from truckcool.errors import InputError
from truckcool.vehicle import drive

VECTO = ("vecto-long-haul", "vecto-regional-delivery", "vecto-urban-delivery")


def write_cycle(path, cycle, factor=1.0, speed_column="v_kmh"):
    """A distance-based CSV of ``cycle`` with its speeds multiplied by ``factor``."""
    pd.DataFrame({"s_m": cycle.s_m, speed_column: cycle.v_kmh * factor,
                  "grade_pct": cycle.grade_pct, "stop_s": cycle.stop_s}).to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def selv():
    return selv_like_cycle()


def run(argv, capsys):
    status = main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


# --- speeds above what a truck can drive --------------------------------------------------

@pytest.mark.parametrize("speed", [500.0, 100_000.0, 150.5])
def test_speed_above_150_kmh_is_refused_with_line_and_cause(tmp_path, speed):
    p = tmp_path / "fast.csv"
    p.write_text(f"s_m,v_kmh,grade_pct\n0,80,0\n1000,80,0\n2000,{speed:g},0\n3000,{speed:g},0\n")
    with pytest.raises(InputError) as err:
        read_cycle_file(p)
    msg = str(err.value)
    assert f"{p}:4:" in msg  # the first offending row
    assert f"{speed:g} km/h" in msg and "150 km/h" in msg and "mph" in msg
    assert "\n" not in msg


def test_speed_limit_is_not_lifted_by_allow_implausible(tmp_path):
    p = tmp_path / "fast.vdri"
    p.write_text("<s>,<v>,<grad>,<stop>\n0,0,0,2\n10,300,0,0\n5000,300,0,0\n")
    with pytest.raises(InputError, match="above 150 km/h"):
        read_cycle_file(p, allow_implausible=True)


def test_km_h_under_an_m_s_header_is_refused(tmp_path, selv):
    # km/h values in a v_m_s column become x 3.6: the first 80 km/h row reads as 288 km/h
    p = write_cycle(tmp_path / "double.csv", selv, speed_column="v_m_s")
    with pytest.raises(InputError, match=r"double.csv:3: speed 288 km/h is above 150 km/h.*3\.6 twice"):
        read_cycle_file(p)


def test_time_based_speed_limit(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("t_s,v_kmh,grade_pct\n0,0,0\n10,90,0\n20,160,0\n")
    with pytest.raises(InputError, match=r"t\.csv:4: speed 160 km/h"):
        read_cycle_file(p)


# --- speeds that look like m/s ------------------------------------------------------------

def test_m_s_under_a_km_h_header_is_a_refusing_warning(tmp_path, selv):
    p = write_cycle(tmp_path / "ms.csv", selv, factor=1 / 3.6)
    with pytest.raises(InputError) as err:
        load_cycle(str(p))
    msg = str(err.value)
    assert "look like m/s" in msg and "--force" in msg and "\n" not in msg
    assert msg.startswith(f"{p}:")
    forced = load_cycle(str(p), allow_implausible=True)
    assert forced.v_kmh.max() == pytest.approx(85 / 3.6)


def test_time_based_m_s_cycle_is_warned_about(tmp_path):
    t = np.arange(0.0, 3600.0, 1.0)
    v_m_s = 22.0 * np.clip(t / 60.0, 0, 1)  # 22 m/s (79 km/h) for an hour, written as km/h
    p = tmp_path / "whvc_ms.csv"
    pd.DataFrame({"t_s": t, "v_kmh": v_m_s, "grade_pct": 0.0}).to_csv(p, index=False)
    with pytest.raises(InputError, match="look like m/s"):
        read_cycle_file(p)
    assert read_cycle_file(p, allow_implausible=True).kind == "time"


def test_short_slow_cycle_passes(tmp_path):
    # a 2 km yard manoeuvre at 20 km/h is slow but plausible
    p = tmp_path / "yard.csv"
    p.write_text("s_m,v_kmh,grade_pct,stop_s\n0,0,0,10\n1,20,0,0\n2000,0,0,0\n")
    assert read_cycle_file(p).v_kmh.max() == 20


def test_speeds_that_do_not_fit_distance_and_time_are_warned_about(tmp_path, selv):
    trace = drive(selv).to_frame().iloc[:4000]
    good = tmp_path / "trace.csv"
    trace.to_csv(good, index=False)  # a driven trace: t_s, s_m and v_kmh agree
    assert read_cycle_file(good).kind == "distance"
    bad = tmp_path / "trace_ms.csv"
    trace.assign(v_kmh=trace["v_kmh"] / 3.6).to_csv(bad, index=False)
    with pytest.raises(InputError, match=r"trace_ms\.csv:1: the speeds do not fit.*ratio 0\.27"):
        read_cycle_file(bad)
    assert read_cycle_file(bad, allow_implausible=True).kind == "distance"


def test_generated_cycle_trips_nothing(selv):
    assert load_cycle("selv-like").v_kmh.max() == selv.v_kmh.max()
    from truckcool.cycles.selv import SelvLikeParams

    for seed in range(3):  # other seeds of the generator too
        readers.check_plausible(selv_like_cycle(SelvLikeParams(seed=seed)))


@pytest.mark.parametrize("name", VECTO)
def test_vecto_cycles_trip_nothing(vecto_dir, name):
    c = load_cycle(name, vecto_dir)
    assert 0 < c.v_kmh.max() <= readers.V_MAX_KMH


# --- distance and time columns ------------------------------------------------------------

@pytest.mark.parametrize("text, words", [
    ("t_s,v_kmh,grade_pct\n-5,0,0\n0,10,0\n10,20,0\n", ":2: negative time"),
    ("t_s,v_kmh,grade_pct\n0,0,0\n10,10,0\n5,20,0\n", ":4: time not increasing"),
    ("s_m,v_kmh,grade_pct\n-5,10,0\n0,10,0\n10,20,0\n", ":2: negative distance"),
    ("s_m,v_kmh,grade_pct\n0,10,0\n10,10,0\n5,20,0\n", ":4: decreasing distance"),
    ("s_m,v_kmh,grade_pct\n0,10,0\n10,10,0\n1e12,20,0\n", ":4: cycle longer than 5000 km"),
    ("s_m,v_kmh,grade_pct,stop_s\n0,10,0,1e9\n10,10,0,0\n", ":2: stop times add up"),
    ("t_s,v_kmh,grade_pct\n0,10,0\n1e9,10,0\n", ":3: cycle longer than 604800 s"),
    ("s_m,v_kmh,grade_pct\n0,10,0\n10,10,31\n", ":3: grade beyond +-30 %"),
])
def test_bad_columns_name_the_line(tmp_path, text, words):
    p = tmp_path / "c.csv"
    p.write_text(text)
    with pytest.raises(InputError) as err:
        read_cycle_file(p)
    assert words in str(err.value)


# --- ambient ------------------------------------------------------------------------------

def test_ambient_range_is_one_constant_checked_everywhere():
    lo, hi = tc_params.AMBIENT_RANGE_C
    assert tc_params.check_ambient_c(lo) == lo and tc_params.check_ambient_c(hi) == hi
    for bad in (lo - 0.1, hi + 0.1, float("nan"), 200.0):
        with pytest.raises(InputError, match="outside -40..60 degC"):
            tc_params.check_ambient_c(bad)
    from truckcool.studies import scenario

    assert not hasattr(scenario, "AMBIENT_RANGE_C")  # owned by truckcool.params only


@pytest.mark.parametrize("ambient", ["200", "-41", "nan"])
def test_simulate_refuses_ambient_before_running(tmp_path, capsys, ambient):
    out = tmp_path / "run"
    status, _, err = run(["simulate", f"--ambient={ambient}", "--controller", "rb",
                          "--duration", "10", "--out", str(out)], capsys)
    assert status == 2
    assert err.startswith("error: ") and err.count("\n") == 1
    assert "outside -40..60 degC" in err
    assert not out.exists()


def test_campaign_ambient_outside_the_model_range_is_refused(tmp_path):
    from truckcool.identification import BenchSettings, SensorNoise, read_campaign, run_bench

    frame = run_bench(settings=BenchSettings(duration_h=0.05), noise=SensorNoise.none(),
                      seed=1).to_frame()
    frame.loc[7, "t_amb_c"] = 75.0  # inside the -40..200 of other sensors, not an ambient
    p = tmp_path / "bench.csv"
    frame.to_csv(p, index=False)
    with pytest.raises(InputError, match=r"t_amb_c': 75 degC is outside -40..60 degC \(line 9\)"):
        read_campaign(p)


# --- duration and --force through run_case and the CLI ------------------------------------

@pytest.fixture
def short_cycle(tmp_path):
    p = tmp_path / "short.csv"
    p.write_text("s_m,v_kmh,grade_pct,stop_s\n0,0,0,5\n1,60,0,0\n3000,60,0,0\n3100,0,0,0\n")
    return p


def test_duration_beyond_the_cycle_names_both_numbers(short_cycle):
    from truckcool.simulation import run_case

    length_s = float(drive(read_cycle_file(short_cycle)).duration_s)
    with pytest.raises(InputError) as err:
        run_case(str(short_cycle), 30.0, "rb", duration_s=5000.0)
    msg = str(err.value)
    assert "duration 5000 s" in msg and f"{length_s:g} s" in msg
    case = run_case(str(short_cycle), 30.0, "rb", duration_s=length_s)
    assert case.summary["duration_s"] == pytest.approx(length_s, abs=1)


def test_simulate_force_lets_an_m_s_cycle_run(tmp_path, capsys, selv):
    p = write_cycle(tmp_path / "ms.csv", selv, factor=1 / 3.6)
    out = tmp_path / "run"
    argv = ["simulate", "--cycle", str(p), "--controller", "rb", "--duration", "20",
            "--out", str(out), "--json"]
    status, _, err = run(argv, capsys)
    assert status == 2 and "look like m/s" in err and err.count("\n") == 1
    assert not out.exists()
    status, _, _ = run([*argv, "--force"], capsys)
    assert status == 0 and (out / "summary.json").is_file()


@pytest.mark.parametrize("command", [["cycles", "show"], ["cycles", "plot", "-o", "PLOT"],
                                     ["disturbances", "--ambient", "30", "-o", "D.parquet",
                                      "--cycle"]])
def test_cycle_commands_take_force(tmp_path, capsys, command):
    c = tmp_path / "slow.csv"
    # 6 km at 25 km/h: looks like m/s; --force lets it through
    c.write_text("s_m,v_kmh,grade_pct,stop_s\n0,0,0,5\n1,25,0,0\n6000,25,0,0\n6100,0,0,0\n")
    argv = [a.replace("PLOT", str(tmp_path / "p.png")).replace("D.parquet",
                                                              str(tmp_path / "d.parquet"))
            for a in command] + [str(c)]
    status, _, err = run(argv, capsys)
    assert status == 2 and "look like m/s" in err
    assert not any(p.suffix in (".png", ".parquet") for p in tmp_path.iterdir())
    status, _, _ = run([*argv, "--force"], capsys)
    assert status == 0


def test_study_refuses_an_implausible_cycle_file_before_any_run(tmp_path, capsys):
    c = tmp_path / "fast.csv"
    c.write_text("s_m,v_kmh,grade_pct\n0,80,0\n1000,200,0\n2000,200,0\n")
    out = tmp_path / "study"
    status, _, err = run(["compare", "--cycles", str(c), "--ambients", "30", "--controllers",
                          "rb", "--duration", "10", "--jobs", "1", "--out", str(out)], capsys)
    assert status == 2 and "fast.csv:3: speed 200 km/h" in err
    assert not (out / "results.csv").exists()


# --- ambiguous columns --------------------------------------------------------------------

@pytest.mark.parametrize("header, words", [
    ("s_m,S_M,v_kmh,grade_pct", "column 'S_M' appears twice"),
    ("s_m,v_kmh,<v>,grade_pct", "columns 'v_kmh' and '<v>' both give speed"),
    ("s_m,v_kmh,v_m_s,grade_pct", "columns 'v_kmh' and 'v_m_s' both give speed"),
])
def test_repeated_or_ambiguous_columns_are_refused(tmp_path, header, words):
    # before: one of the two was used silently
    p = tmp_path / "c.csv"
    p.write_text(f"{header}\n0,0,10,0\n100,100,10,0\n")
    with pytest.raises(InputError, match=f"c.csv:1: {words}"):
        read_cycle_file(p)
