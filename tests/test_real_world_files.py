"""Files as they come from German Excel and test benches: dialects, ISO time, unit suffixes,
every missing column at once, column mappings (issue 14, item 5)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.cycles import read_cycle_file
from truckcool.errors import InputError
from truckcool.forecast import FileForecast
from truckcool.identification import parse_mapping, read_campaign
from truckcool.simulation.disturbance_file import read_disturbances
from truckcool.tabular import Dialect, parse_column_name, sniff_dialect, to_canonical

CYCLE_ROWS = [(0.0, 0.0, 0.0, 5.0), (100.0, 50.5, 1.25, 0.0), (2500.0, 80.0, -0.5, 0.0),
              (6000.0, 0.0, 0.0, 0.0)]


def _cycle_text(sep: str, decimal: str, header=("s_m", "v_kmh", "grade_pct", "stop_s")) -> str:
    def num(x: float) -> str:
        return f"{x:g}".replace(".", decimal)
    return "\n".join([sep.join(header)] + [sep.join(num(x) for x in row) for row in CYCLE_ROWS])


def _same_cycle(a, b) -> None:
    for field in ("s_m", "v_kmh", "grade_pct", "stop_s"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-12)


@pytest.fixture
def reference_cycle(tmp_path):
    p = tmp_path / "ref.csv"
    p.write_text(_cycle_text(",", "."), encoding="utf-8")
    return read_cycle_file(p)


def test_german_excel_cycle_reads_like_the_plain_one(tmp_path, reference_cycle):
    # Excel "CSV (Trennzeichen-getrennt)": semicolons, decimal commas, cp1252 with a degree sign
    text = "# Strecke Ulm–Stuttgart, Außentemperatur in °C nicht gemessen\n" + _cycle_text(";", ",")
    p = tmp_path / "excel.csv"
    p.write_bytes(text.encode("cp1252"))
    _same_cycle(read_cycle_file(p), reference_cycle)
    q = tmp_path / "tabs.csv"
    q.write_text(_cycle_text("\t", "."), encoding="utf-8-sig")
    _same_cycle(read_cycle_file(q), reference_cycle)


def test_dialect_sniffing_rules():
    assert sniff_dialect("a;b;c\n1,5;2;3\n") == Dialect(";", ",", "utf-8")
    assert sniff_dialect("a;b;c\n1.5;2;3\n") == Dialect(";", ".", "utf-8")
    assert sniff_dialect("a,b,c\n1,5,2\n") == Dialect(",", ".", "utf-8")
    assert sniff_dialect("a\tb\n1,5\t2\n") == Dialect("\t", ",", "utf-8")
    assert sniff_dialect("a;b\n1,5;2\n", Dialect(sep=";", decimal=".")).decimal == "."


def test_a_wrong_dialect_names_the_likely_one(tmp_path):
    p = tmp_path / "excel.csv"
    p.write_bytes(_cycle_text(";", ",").encode("cp1252"))
    with pytest.raises(InputError) as err:
        read_cycle_file(p, dialect=Dialect(sep=","))
    msg = str(err.value)
    assert "\n" not in msg
    assert "looks like semicolon-separated with decimal commas: pass --sep ';' --decimal ','" in msg


def test_cli_dialect_options_on_cycle_commands(tmp_path, capsys):
    p = tmp_path / "excel.csv"
    p.write_bytes(_cycle_text(";", ",").encode("cp1252"))
    assert main(["cycles", "show", str(p), "--json"]) == 0  # detected
    detected = capsys.readouterr().out
    assert main(["cycles", "show", str(p), "--json", "--sep", ";", "--decimal", ",",
                 "--encoding", "cp1252"]) == 0
    assert capsys.readouterr().out == detected
    assert main(["cycles", "show", str(p), "--sep", ","]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pass --sep ';' --decimal ','" in err


def test_iso_timestamps_are_time_in_seconds(tmp_path):
    p = tmp_path / "logged.csv"
    p.write_text("timestamp,v_kmh,grade_pct\n2026-07-01T08:00:00,0,0\n2026-07-01T08:00:01,3.6,0\n"
                 "2026-07-01 08:00:02,7.2,0\n2026-07-01T08:00:04,7.2,0\n")
    c = read_cycle_file(p)
    assert c.kind == "time"
    np.testing.assert_array_equal(c.t_s, [0.0, 1.0, 2.0, 4.0])
    bad = tmp_path / "bad.csv"
    bad.write_text("time,v_kmh,grade_pct\n2026-07-01T08:00:00,0,0\nsoon,3.6,0\n")
    with pytest.raises(InputError, match=r"bad.csv:3: column 'time': 'soon' is not an ISO 8601"):
        read_cycle_file(bad)


def test_every_missing_cycle_column_in_one_message(tmp_path):
    p = tmp_path / "few.csv"
    p.write_text("x_m,y\n0,1\n1,2\n")
    with pytest.raises(InputError) as err:
        read_cycle_file(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}:1: missing columns speed")
    assert "grade (expected" in msg and "distance or time (expected" in msg


def test_one_set_of_unit_suffixes(tmp_path, reference_cycle):
    # cycles: v_ms (the bench's spelling) and v_m_s both m/s, s_km kilometres
    for header, scale in ((("s_km", "v_ms", "grade_pct", "stop_s"), (1e-3, 1 / 3.6)),
                          (("s_m", "v_m_s", "grade_pct", "stop_s"), (1.0, 1 / 3.6))):
        rows = [(r[0] * scale[0], r[1] * scale[1], r[2], r[3]) for r in CYCLE_ROWS]
        p = tmp_path / f"{header[1]}.csv"
        p.write_text("\n".join([",".join(header)] + [",".join(repr(x) for x in r) for r in rows]))
        c = read_cycle_file(p)
        np.testing.assert_allclose(c.v_kmh, reference_cycle.v_kmh, rtol=1e-12)
        np.testing.assert_allclose(c.s_m, reference_cycle.s_m, rtol=1e-12)
    assert parse_column_name("v_m_s") == ("v", "m_s") and parse_column_name("v_ms") == ("v", "ms")
    assert to_canonical(np.array([10.0]), "v", "m_s")[0] == pytest.approx(36.0)
    assert to_canonical(np.array([300.0]), "t_amb", "k")[0] == pytest.approx(26.85)


def test_cycle_map_option(tmp_path, capsys, reference_cycle):
    p = tmp_path / "named.csv"
    p.write_text(_cycle_text(",", ".", header=("Weg [m]", "Geschwindigkeit", "Steigung", "Halt")))
    assert main(["cycles", "show", str(p), "--json", "--map", "Weg [m]=s_m", "--map",
                 "Geschwindigkeit=v_kmh", "--map", "Steigung=grade_pct", "--map",
                 "Halt=stop_s"]) == 0
    mapped = capsys.readouterr().out
    ref = tmp_path / "ref2.csv"
    ref.write_text(_cycle_text(",", "."))
    assert main(["cycles", "show", str(ref), "--json"]) == 0
    assert capsys.readouterr().out.replace("ref2", "named") == mapped
    assert main(["cycles", "show", str(p), "--map", "Geschwindigkeit=speed_furlongs"]) == 2
    assert "is not a cycle column" in capsys.readouterr().err


# --- bench campaigns ------------------------------------------------------------------

@pytest.fixture(scope="module")
def campaign_frame() -> pd.DataFrame:
    n = 40
    t = np.arange(n, dtype=float)
    return pd.DataFrame({
        "t_s": t, "t_cl1_c": 40 + 0.1 * t, "t_m_c": 60 + 0.05 * t, "t_oil_c": 55 + 0.02 * t,
        "q_loss_m_w": np.full(n, 3000.0), "q_loss_aux_w": np.full(n, 15000.0),
        "v_kmh": np.full(n, 72.0), "mdot_oil_kg_s": np.full(n, 0.4),
        "t_amb_c": np.full(n, 25.0), "n_fan_rpm": np.full(n, 1500.0),
        "n_pump_rpm": np.full(n, 3000.0)})


def test_german_excel_bench_file_with_degree_sign_and_mapping(tmp_path, campaign_frame):
    ref = tmp_path / "ref.csv"
    campaign_frame.to_csv(ref, index=False)
    excel = campaign_frame.rename(columns={"t_cl1_c": "Kühlmittel T1 [°C]"})
    excel = excel.assign(**{"v_m_s": excel["v_kmh"] / 3.6}).drop(columns=["v_kmh"])
    p = tmp_path / "pruefstand.csv"
    p.write_bytes(excel.to_csv(index=False, sep=";", decimal=",").encode("cp1252"))
    mapping = {"Kühlmittel T1 [°C]": "t_cl1_c"}
    a, b = read_campaign(ref), read_campaign(p, mapping)
    for name in ("t_s", "t_cl1_c", "v_kmh", "t_m_c", "q_loss_aux_w"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-12)


def test_bench_iso_time_and_all_missing_columns(tmp_path, campaign_frame):
    stamps = pd.Timestamp("2026-03-02T09:00:00") + pd.to_timedelta(campaign_frame["t_s"], "s")
    f = campaign_frame.drop(columns=["t_s"]).assign(time=stamps.dt.strftime("%Y-%m-%dT%H:%M:%S"))
    p = tmp_path / "iso.csv"
    f.to_csv(p, index=False)
    np.testing.assert_array_equal(read_campaign(p).t_s, campaign_frame["t_s"])
    q = tmp_path / "few.csv"
    campaign_frame.drop(columns=["t_oil_c", "n_pump_rpm", "mdot_oil_kg_s"]).to_csv(q, index=False)
    with pytest.raises(InputError) as err:
        read_campaign(q)
    msg = str(err.value)
    assert "'t_oil_c'" in msg and "'n_pump_rpm'" in msg and "'n_m_rpm' (motor speed)" in msg


# --- disturbance and forecast files --------------------------------------------------

def _dist_frame(n: int = 30) -> pd.DataFrame:
    t = np.arange(n, dtype=float)
    return pd.DataFrame({"t_s": t, "q_loss_m_w": 3000 + 10 * t, "q_loss_aux_w": 15000 + t,
                         "v_kmh": np.full(n, 50.0), "mdot_oil_kg_s": np.full(n, 0.3),
                         "t_amb_c": 20 + 0.5 * t})


def test_disturbance_file_units_and_dialect(tmp_path):
    ref = _dist_frame()
    p = tmp_path / "log.csv"
    other = ref.assign(q_loss_aux_kw=ref["q_loss_aux_w"] / 1000, t_amb_k=ref["t_amb_c"] + 273.15,
                       v_m_s=ref["v_kmh"] / 3.6).drop(columns=["q_loss_aux_w", "t_amb_c",
                                                               "v_kmh"])
    p.write_bytes(other.to_csv(index=False, sep=";", decimal=",").encode("cp1252"))
    got = read_disturbances(p)
    for col in ref.columns:
        np.testing.assert_allclose(got[col], ref[col], rtol=1e-12, err_msg=col)


def test_disturbance_ambient_is_checked_per_sample_with_its_line(tmp_path):
    f = _dist_frame()
    f.loc[7, "t_amb_c"] = 61.0
    p = tmp_path / "hot.csv"
    f.to_csv(p, index=False)
    with pytest.raises(InputError, match=r"hot.csv:9: column 't_amb_c': 61 degC is outside"):
        read_disturbances(p)


def test_forecast_file_in_excel_dialect(tmp_path):
    rows = [{"t_s": t, "lead_s": lead, "q_loss_m_w": 1.5, "q_loss_aux_w": 2.5, "v_kmh": 3.5,
             "mdot_oil_kg_s": 0.25, "t_amb_c": 30.5} for t in (0, 1) for lead in range(3)]
    p = tmp_path / "fc.csv"
    p.write_bytes(pd.DataFrame(rows).to_csv(index=False, sep=";", decimal=",").encode("cp1252"))
    fc = FileForecast(p)
    np.testing.assert_allclose(fc._by_issue[1][2], [1.5, 2.5, 3.5, 0.25, 30.5])


def test_component_map_names_every_missing_column(tmp_path):
    from truckcool.vehicle.maps import read_loss_map

    p = tmp_path / "loss.csv"
    p.write_text("n_m_rpm,torque\n0,1\n100,2\n")
    with pytest.raises(InputError, match=r"loss.csv:1: missing columns m_m_nm; p_loss_w"):
        read_loss_map(p)


def test_rows_in_another_dialect_than_the_header_are_named(tmp_path):
    p = tmp_path / "mixed.csv"
    p.write_text("s_m,v_kmh,grade_pct,stop_s\n0;0;0;5\n100;50,5;1,25;0\n2500;80;0;0\n")
    with pytest.raises(InputError) as err:
        read_cycle_file(p)
    assert ("looks like semicolon-separated with decimal commas: pass --sep ';' --decimal ','"
            in str(err.value))


def test_identify_takes_the_dialect_options(tmp_path, capsys, campaign_frame):
    p = tmp_path / "excel.csv"
    p.write_bytes(campaign_frame.to_csv(index=False, sep=";", decimal=",").encode("cp1252"))
    assert main(["identify", "--data", str(p), "--sep", ",", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pass --sep ';' --decimal ','" in err, err
    assert main(["identify", "--data", str(p), "--sep", "|", "--out", str(tmp_path / "o")]) == 2
    assert "--sep '|': choose one of" in capsys.readouterr().err


def test_excel_unicode_text_utf16_tab_separated(tmp_path, reference_cycle):
    p = tmp_path / "unicode.txt"
    p.write_bytes(_cycle_text("\t", ",").encode("utf-16"))  # with its byte-order mark
    _same_cycle(read_cycle_file(p), reference_cycle)


def test_a_mapped_timestamp_column(tmp_path, campaign_frame):
    stamps = pd.Timestamp("2026-03-02T09:00:00") + pd.to_timedelta(campaign_frame["t_s"], "s")
    f = campaign_frame.drop(columns=["t_s"]).assign(
        Zeitstempel=stamps.dt.strftime("%Y-%m-%d %H:%M:%S"))
    p = tmp_path / "zeit.csv"
    f.to_csv(p, index=False, sep=";", decimal=",")
    c = read_campaign(p, parse_mapping(["Zeitstempel=time"]))
    np.testing.assert_array_equal(c.t_s, campaign_frame["t_s"])
