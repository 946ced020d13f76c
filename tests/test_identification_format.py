"""Campaign files: the documented format is read, converted and mapped; bad files refused.

Every malformed file goes through the real CLI (``truckcool identify --data``): exit status 2,
one line on stderr naming the file, the column and the row, nothing written.
"""

from __future__ import annotations

import numpy as np
import pytest

from truckcool.cli.main import main
from truckcool.errors import InputError
from truckcool.identification import (
    BenchSettings,
    SensorNoise,
    load_mapping,
    parse_mapping,
    read_campaign,
    run_bench,
    write_campaign,
)
from truckcool.identification.dataformat import parse_column_name


@pytest.fixture(scope="module")
def campaign():
    # 12 min record: enough rows for every check, cheap.
    return run_bench(settings=BenchSettings(duration_h=0.2), noise=SensorNoise(), seed=5)


@pytest.fixture
def frame(campaign):
    return campaign.to_frame()


def write_csv(tmp_path, frame, name="bench.csv", comment=None):
    path = tmp_path / name
    with path.open("w") as fh:
        if comment:
            fh.write(comment)
        frame.to_csv(fh, index=False)
    return path


def test_round_trip_csv_and_parquet(tmp_path, campaign):
    for name in ("c.csv", "c.parquet"):
        path = write_campaign(campaign, tmp_path / name, comment="provenance line\nsecond")
        back = read_campaign(path)
        np.testing.assert_allclose(back.measured(), campaign.measured(), atol=1e-9)
        np.testing.assert_allclose(back.inputs(), campaign.inputs(), rtol=1e-9, atol=1e-12)
        assert back.dt_s == 1.0 and back.t_aux_c is None
    assert not list(tmp_path.glob("*.part"))


def test_units_in_names_are_converted(tmp_path, frame, campaign):
    f = frame.rename(columns={"t_s": "t_min", "t_cl1_c": "t_cl1_k", "q_loss_aux_w": "q_loss_aux_kw",
                              "v_kmh": "v_ms"})
    f["t_min"] = frame["t_s"] / 60
    f["t_cl1_k"] = frame["t_cl1_c"] + 273.15
    f["q_loss_aux_kw"] = frame["q_loss_aux_w"] / 1000
    f["v_ms"] = frame["v_kmh"] / 3.6
    back = read_campaign(write_csv(tmp_path, f))
    np.testing.assert_allclose(back.t_s, campaign.t_s, atol=1e-9)
    np.testing.assert_allclose(back.t_cl1_c, campaign.t_cl1_c, atol=1e-9)
    np.testing.assert_allclose(back.q_loss_aux_w, campaign.q_loss_aux_w, rtol=1e-12)
    np.testing.assert_allclose(back.v_kmh, campaign.v_kmh, rtol=1e-12)


def test_motor_speed_gives_the_oil_flow_of_eq23(tmp_path, frame):
    f = frame.drop(columns=["mdot_oil_kg_s"]).assign(n_m_rpm=3500.0)
    back = read_campaign(write_csv(tmp_path, f))
    # Eq. 23: 60 L/min at 3500 rpm, 848 kg/m3 -> 0.848 kg/s
    np.testing.assert_allclose(back.mdot_oil_kg_s, 0.848, rtol=1e-12)


def test_mapping_from_option_and_toml(tmp_path, frame, campaign):
    f = frame.rename(columns={"t_cl1_c": "Coolant T", "t_m_c": "Winding [K]"})
    f["Winding [K]"] = f["Winding [K]"] + 273.15
    path = write_csv(tmp_path, f)
    mapping = parse_mapping(["Coolant T=t_cl1_c", "Winding [K]=t_m_k"])
    back = read_campaign(path, mapping)
    np.testing.assert_allclose(back.t_m_c, campaign.t_m_c, atol=1e-9)
    toml = tmp_path / "map.toml"
    toml.write_text('[columns]\n"Coolant T" = "t_cl1_c"\n"Winding [K]" = "t_m_k"\n')
    assert load_mapping(toml) == mapping
    with pytest.raises(InputError, match="not a campaign column"):
        parse_mapping(["Coolant T=coolant"])
    with pytest.raises(InputError, match="'Nope' is not in the file"):
        read_campaign(path, {"Nope": "t_cl1_c"})


def test_short_missing_runs_are_filled_linearly(tmp_path, frame):
    f = frame.astype(object)
    f.loc[100:102, "t_m_c"] = ""  # three missing samples: the longest run that is filled
    back = read_campaign(write_csv(tmp_path, f))
    expect = np.interp([100, 101, 102], [99, 103], frame["t_m_c"].to_numpy()[[99, 103]])
    np.testing.assert_allclose(back.t_m_c[100:103], expect)


def test_unrelated_columns_are_ignored(tmp_path, frame):
    f = frame.assign(t_coolant_inlet_c=1.0, comment="x")
    assert read_campaign(write_csv(tmp_path, f)).n_samples == len(frame)
    assert parse_column_name("t_coolant_inlet_c") is None
    assert parse_column_name("mdot_oil_kg_s") == ("mdot_oil", "kg_s")


def _bad(frame, kind):
    f = frame.astype(object).copy()
    if kind == "missing":
        return f.drop(columns=["t_oil_c"]), ["t_oil_c", "missing"]
    if kind == "missing oil flow":
        return f.drop(columns=["mdot_oil_kg_s"]), ["n_m_rpm", "missing"]
    if kind == "non-numeric":
        f.loc[41, "n_pump_rpm"] = "abc"
        return f, ["n_pump_rpm", "'abc'", "line 43"]
    if kind == "nan run":
        f.loc[200:203, "t_cl1_c"] = "nan"
        return f, ["t_cl1_c", "4 missing", "line 202"]
    if kind == "nan at start":
        f.loc[0, "t_amb_c"] = ""
        return f, ["t_amb_c", "at the start", "line 2"]
    if kind == "non-increasing":
        f.loc[300, "t_s"] = f.loc[299, "t_s"]
        return f, ["t_s", "not increasing", "line 302"]
    if kind == "gap":
        f.loc[400:, "t_s"] = f.loc[400:, "t_s"] + 5
        return f, ["t_s", "gap", "line 402"]
    if kind == "unit":
        return f.rename(columns={"t_cl1_c": "t_cl1_f"}), ["t_cl1_f", "unit 'f'", "c, k"]
    if kind == "temperature range":
        f.loc[500, "t_m_c"] = 250.0
        return f, ["t_m_c", "outside -40..200", "line 502"]
    if kind == "negative":
        f.loc[10, "n_fan_rpm"] = -5.0
        return f, ["n_fan_rpm", "negative", "line 12"]
    if kind == "duplicate":
        return f.assign(t_cl1_k=f["t_cl1_c"]), ["t_cl1_c", "t_cl1_k", "both"]
    raise AssertionError(kind)


BAD_KINDS = ["missing", "missing oil flow", "non-numeric", "nan run", "nan at start",
             "non-increasing", "gap", "unit", "temperature range", "negative", "duplicate"]


@pytest.mark.parametrize("kind", BAD_KINDS)
def test_bad_file_is_refused_by_the_cli(tmp_path, frame, kind, capsys):
    bad, words = _bad(frame, kind)
    path = write_csv(tmp_path, bad)
    out = tmp_path / "out"
    status = main(["identify", "--data", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert len(err.splitlines()) == 1 and err.startswith("error: ")
    assert str(path) in err
    for w in words:
        assert w in err, (w, err)
    assert not out.exists()


def test_comment_lines_shift_the_reported_line(tmp_path, frame):
    bad, _ = _bad(frame, "non-numeric")
    path = write_csv(tmp_path, bad, comment="# bench A\n# 2026-06-01\n")
    with pytest.raises(InputError, match=r"line 45"):
        read_campaign(path)


def test_parquet_errors_name_the_row(tmp_path, frame):
    f = frame.copy()
    f.loc[7, "t_oil_c"] = np.nan
    f.loc[8, "t_oil_c"] = np.nan
    f.loc[9:12, "t_oil_c"] = np.nan
    path = tmp_path / "c.parquet"
    f.to_parquet(path, index=False)
    with pytest.raises(InputError, match=r"t_oil_c.*6 missing.*row 8"):
        read_campaign(path)


def test_cli_needs_exactly_one_source(tmp_path, capsys):
    assert main(["identify", "--out", str(tmp_path / "o")]) == 2
    assert "exactly one of --data" in capsys.readouterr().err
    missing = tmp_path / "nope.csv"
    assert main(["identify", "--data", str(missing), "--out", str(tmp_path / "o")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_too_short_and_unreadable(tmp_path, frame):
    with pytest.raises(InputError, match="at least two rows"):
        read_campaign(write_csv(tmp_path, frame.iloc[:1]))
    p = tmp_path / "x.parquet"
    p.write_bytes(b"not parquet")
    with pytest.raises(InputError, match="Parquet"):
        read_campaign(p)


def test_heat_loads_from_their_sources(tmp_path, frame):
    from truckcool.vehicle import ComponentData, VehicleParams

    comp, vp = ComponentData.load(), VehicleParams()
    n = np.linspace(0, 3000, len(frame))
    m = np.linspace(-800, 1500, len(frame))
    p_fc = np.linspace(0, 160_000, len(frame))
    f = frame.drop(columns=["q_loss_m_w", "q_loss_aux_w", "mdot_oil_kg_s"]).assign(
        n_m_rpm=n, m_m_nm=m, p_fc_kw=p_fc / 1000)
    back = read_campaign(write_csv(tmp_path, f))
    np.testing.assert_allclose(back.q_loss_m_w, comp.motor_loss(n, m), rtol=1e-9)
    expect_aux = vp.n_motors * comp.inverter_loss(n, m) + vp.n_fc * comp.fc_aux_heat(p_fc / vp.n_fc)
    np.testing.assert_allclose(back.q_loss_aux_w, expect_aux, rtol=1e-9)
    # given shares are summed as they are
    g = frame.drop(columns=["q_loss_aux_w"]).assign(q_loss_inv_w=1000.0, q_loss_fc_aux_w=2500.0)
    np.testing.assert_allclose(read_campaign(write_csv(tmp_path, g)).q_loss_aux_w, 3500.0)
    with pytest.raises(InputError, match="'q_loss_m_w'.*n_m_rpm.*m_m_nm"):
        read_campaign(write_csv(tmp_path, frame.drop(columns=["q_loss_m_w"])))
    with pytest.raises(InputError, match="fuel-cell share"):
        read_campaign(write_csv(tmp_path, frame.drop(columns=["q_loss_aux_w"]).assign(
            q_loss_inv_w=1.0)))


def test_cli_reads_a_mapped_user_file(tmp_path, capsys):
    import json

    rec = run_bench(settings=BenchSettings(duration_h=0.5), noise=SensorNoise(), seed=8)
    f = rec.to_frame().rename(columns={"t_cl1_c": "Coolant T", "t_m_c": "Winding"})
    f["Winding"] = f["Winding"] + 273.15
    path = write_csv(tmp_path, f, name="log.csv")
    cols = tmp_path / "cols.toml"
    cols.write_text('[columns]\n"Winding" = "t_m_k"\n')
    out = tmp_path / "res"
    argv = ["identify", "--data", str(path), "--map", "Coolant T=t_cl1_c", "--map-file",
            str(cols), "--split-min", "20", "--out", str(out), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    prov = json.loads((out / "parameters.json").read_text())["provenance"]
    assert prov["data"] == str(path) and prov["identification_window_s"] == [0.0, 1200.0]
    assert prov["final_cost"] < prov["initial_cost"]
    for windows in summary["metrics"].values():
        assert windows["identification"]["r2"] > 0.9
