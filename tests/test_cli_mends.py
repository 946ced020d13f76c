"""Small CLI mends (issue 14, item 8): the compile notice, ``simulate --csv``, the default
``cycles plot`` output, summaries not cut off in ``--help``, degrees Celsius in the table."""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pandas as pd
import pytest

from truckcool import codegen
from truckcool.cli import simulate_cmd
from truckcool.cli.main import main

needs_cc = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                              reason="needs a C compiler")
CYCLE = "s_m,v_kmh,grade_pct,stop_s\n0,0,0,3\n10,50,0.5,0\n1500,0,0,0\n"


def _probe(name: str) -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function(name, [x], [ca.sin(x) + 3.0 * x])


@needs_cc
def test_compile_notice_is_told_only_when_a_function_is_compiled(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    told: list[str] = []
    with codegen.compile_notice(told.append):
        codegen.compiled(_probe("notice_probe"))
    assert told == ["notice_probe"]
    codegen._in_use.clear()  # a new process: the library is on disk, not loaded
    with codegen.compile_notice(told.append):
        codegen.compiled(_probe("notice_probe"))  # cached on disk: nothing to tell
    assert told == ["notice_probe"]
    codegen.compiled(_probe("notice_probe_2"))  # outside the block: nobody is told
    assert told == ["notice_probe"]


@needs_cc
def test_simulate_prints_the_compile_notice_once(tmp_path, monkeypatch, capsys):
    cycle = tmp_path / "c.csv"
    cycle.write_text(CYCLE)
    monkeypatch.setenv("TRUCKCOOL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("TRUCKCOOL_NO_COMPILE", raising=False)
    real = simulate_cmd.run_case

    def compiling_run_case(cycle, ambient_c, controller, **kw):
        # stands for the NMPC's first build: two functions not in the (empty) cache
        codegen.compiled(_probe("nmpc_probe_a"))
        codegen.compiled(_probe("nmpc_probe_b"))
        return real(cycle, ambient_c, "rb", **kw)

    monkeypatch.setattr(simulate_cmd, "run_case", compiling_run_case)
    assert main(["simulate", "--cycle", str(cycle), "--controller", "nmpc", "--out",
                 str(tmp_path / "o"), "--no-html"]) == 0
    err = capsys.readouterr().err
    assert err.count(simulate_cmd.COMPILE_NOTICE) == 1
    assert "compiling the NMPC solver (once, about 30 s)" in err


def test_simulate_csv_and_degree_celsius(tmp_path, capsys):
    cycle = tmp_path / "c.csv"
    cycle.write_text(CYCLE)
    out = tmp_path / "o"
    assert main(["simulate", "--cycle", str(cycle), "--controller", "rb", "--out", str(out),
                 "--no-html", "--csv"]) == 0
    table = capsys.readouterr().out
    assert "degC" not in table and "\N{DEGREE SIGN}C" in table.split("T_cl1 mean / max")[1]
    pq = pd.read_parquet(out / "timeseries.parquet")
    csv = pd.read_csv(out / "timeseries.csv")
    assert list(csv.columns) == list(pq.columns)
    np.testing.assert_allclose(csv.to_numpy(float), pq.to_numpy(float), rtol=1e-9, atol=1e-9)
    # a rerun without --csv does not leave the old CSV behind
    assert main(["simulate", "--cycle", str(cycle), "--controller", "rb", "--out", str(out),
                 "--no-html"]) == 0
    assert not (out / "timeseries.csv").exists()


def test_cycles_plot_default_output(tmp_path, monkeypatch, capsys):
    cycle = tmp_path / "hill.csv"
    cycle.write_text(CYCLE)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["cycles", "plot", str(cycle)]) == 0
    assert (work / "hill.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote hill.png" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--help"], ["study", "--help"], ["cycles", "--help"],
                                  ["cache", "--help"]])
def test_help_summaries_are_not_cut_off(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    commands = out.split("Commands:")[1].strip().splitlines()
    assert commands, out
    for line in commands:
        assert not line.rstrip().endswith("..."), line

