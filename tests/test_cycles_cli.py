"""``truckcool cycles ...`` and ``truckcool disturbances`` through the real entry point."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.vehicle import COLUMNS


def run(argv, capsys):
    status = main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


def test_list(capsys):
    status, out, _ = run(["cycles", "list"], capsys)
    assert status == 0
    for name in ("selv-like", "vecto-long-haul", "vecto-regional-delivery", "vecto-urban-delivery"):
        assert name in out


def test_show_json_and_text(capsys, cycles_dir):
    status, out, _ = run(["cycles", "show", "vecto-long-haul", "--json", "--cycles-dir",
                          str(cycles_dir)], capsys)
    assert status == 0
    d = json.loads(out)
    assert d["distance_km"] == pytest.approx(100.185, rel=0.005)
    assert d["stops"] == 5
    assert d["grade_min_pct"] == pytest.approx(-6.877, abs=0.01)
    for key in ("climb_longest_s", "climb_mean_grade_pct", "climb_max_grade_pct",
                "acc_event_p95_s", "acc_event_longest_s", "mean_speed_kmh", "duration_s"):
        assert key in d
    status, out, _ = run(["cycles", "show", "vecto-urban-delivery", "--cycles-dir",
                          str(cycles_dir)], capsys)
    assert status == 0 and "longest climb" in out and "95th percentile" in out


def test_plot_writes_png(tmp_path, capsys, cycles_dir):
    out_png = tmp_path / "lh.png"
    status, _, _ = run(["cycles", "plot", "vecto-long-haul", "-o", str(out_png),
                        "--cycles-dir", str(cycles_dir)], capsys)
    assert status == 0
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [out_png]


def test_disturbances_parquet(tmp_path, capsys, cycles_dir):
    out = tmp_path / "d.parquet"
    status, msg, _ = run(["disturbances", "--cycle", "vecto-urban-delivery", "--ambient", "35",
                          "-o", str(out), "--cycles-dir", str(cycles_dir)], capsys)
    assert status == 0, msg
    df = pd.read_parquet(out)
    assert tuple(df.columns) == COLUMNS
    assert np.all(df["t_amb_c"] == 35.0)
    assert np.array_equal(df["t_s"], np.arange(len(df)))


@pytest.mark.parametrize("text, words", [
    ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,-5,0,0\n", ":3: negative speed"),
    ("<s>,<v>,<stop>\n0,0,1\n", ":1: missing column grade"),
    ("", ": empty file"),
])
def test_bad_cycle_file_exit_2_one_line(tmp_path, capsys, text, words):
    bad = tmp_path / "bad.vdri"
    bad.write_text(text)
    out = tmp_path / "d.parquet"
    status, _, err = run(["disturbances", "--cycle", str(bad), "--ambient", "30", "-o", str(out)],
                         capsys)
    assert status == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and words in err
    assert "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]  # nothing half written
    status, _, err = run(["cycles", "show", str(bad)], capsys)
    assert status == 2 and words in err


def test_missing_cycles_dir_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("TRUCKCOOL_CYCLES_DIR", raising=False)
    status, _, err = run(["cycles", "show", "vecto-long-haul"], capsys)
    assert status == 2 and "--cycles-dir" in err and "TRUCKCOOL_CYCLES_DIR" in err
    status, _, err = run(["cycles", "show", "vecto-long-haul", "--cycles-dir",
                          str(tmp_path / "none")], capsys)
    assert status == 2 and str(tmp_path / "none") in err
