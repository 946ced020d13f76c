"""Figures and the HTML report without a browser: guides, units, time axes, stored columns."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.report import figures as study_figures
from truckcool.simulation import plots, run_case
from truckcool.simulation.config import RunConfig, run_config_from_dict
from truckcool.simulation.style import DEG_C, line_styles, t_cl1_guides, time_scale
from truckcool.studies.task import TIMESERIES_COLUMNS, decimate


@pytest.fixture(scope="module")
def rb_case():
    """Ten minutes of the rule-based controller on the selv-like cycle at 40 degC."""
    return run_case("selv-like", 40.0, "rb", duration_s=600, keep_timeseries=True)


def test_decimated_series_keep_the_report_columns_and_the_run_energy(rb_case):
    ts = rb_case.timeseries
    small = decimate(ts, max_rows=37)
    assert len(small) < 50 and set(TIMESERIES_COLUMNS) == set(small.columns)
    e = small["e_cs_cum_kwh"].to_numpy()
    # integrated at 1 Hz before decimation: the last kept value is the run's E_CS
    assert e[0] == 0.0 and np.all(np.diff(e) >= 0)
    assert e[-1] == pytest.approx(rb_case.summary["energy_kwh"], rel=1e-6)
    # and the kept rows are rows of the full series (same instants, same values)
    full = ts.set_index("t_s").loc[small["t_s"].to_numpy(), "v_kmh"].to_numpy()
    np.testing.assert_allclose(small["v_kmh"], full, rtol=1e-6)


def test_guides_follow_each_controller_and_its_config():
    rb = t_cl1_guides(["rb"])
    assert [g.label for g in rb] == [f"fan on 45 {DEG_C}", f"fan off 40 {DEG_C}",
                                     f"limit 60 {DEG_C}"]
    both = t_cl1_guides(["nmpc", "pi", "rb"])
    assert both[0].label == f"reference 48 {DEG_C} (NMPC, PI (paper))"
    assert {g.label for g in both} >= {f"RB fan on 45 {DEG_C}", f"RB fan off 40 {DEG_C}"}
    cfg = run_config_from_dict({"pi": {"t_ref_c": 50.0}})
    assert t_cl1_guides(["pi"], cfg)[0].value_c == 50.0


def test_time_axis_unit_follows_the_run_length():
    assert time_scale(600) == (1.0, "s")
    assert time_scale(1800) == (60.0, "min")
    assert time_scale(9.7 * 3600) == (3600.0, "h")


def test_overlaid_lines_are_told_apart():
    styles = line_styles([("nmpc", ""), ("pi", ""), ("pi-tuned", ""), ("rb", "")])
    assert [s.name for s in styles.values()] == ["NMPC", "PI (paper)", "PI (tuned)", "RB"]
    assert len({s.mpl_dash for s in styles.values()}) == 4
    assert len({s.plotly_dash for s in styles.values()}) == 4
    variants = line_styles([("nmpc", "T1"), ("nmpc", "T3"), ("pi", "")])
    assert [s.name for s in variants.values()] == ["NMPC T1", "NMPC T3", "PI (paper)"]
    assert variants[("nmpc", "T1")].plotly_dash != variants[("nmpc", "T3")].plotly_dash


def _capture(monkeypatch, module) -> list:
    figs = []
    monkeypatch.setattr(module, "_save", lambda fig, path: figs.append(fig) or path)
    return figs


def _texts(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def test_rb_figure_draws_its_switch_points_not_the_reference(rb_case, tmp_path, monkeypatch):
    figs = _capture(monkeypatch, plots)
    plots.plot_result(rb_case.result, tmp_path, config=RunConfig())
    t_fig = figs[0]
    assert f"fan on 45 {DEG_C}" in _texts(t_fig) and f"limit 60 {DEG_C}" in _texts(t_fig)
    assert not any("48" in t for t in _texts(t_fig))
    ax_t, ax_v = t_fig.axes
    assert ax_t.get_ylabel().endswith(f"({DEG_C})") and ax_v.get_ylabel() == \
        "vehicle speed (km/h)"
    assert ax_v.get_xlabel() == "time (s)" and ax_t.get_title() == f"selv-like, 40 {DEG_C}, RB"
    assert all("degC" not in a.get_ylabel() + a.get_title() for f in figs for a in f.axes)


def _fake_series(n: int, offset: float) -> pd.DataFrame:
    t = np.arange(n, dtype=float) * 10.0
    return pd.DataFrame({"t_s": t, "s_m": t * 20.0, "t_cl1_c": 40.0 + offset + t / t[-1] * 8,
                         "v_kmh": np.full(n, 72.0)})


def test_compare_figure_shows_time_speed_and_distance_with_a_fitting_title(monkeypatch,
                                                                           tmp_path):
    figs = _capture(monkeypatch, study_figures)
    records, series = [], {}
    for i, ctrl in enumerate(("nmpc", "pi", "rb")):
        rec = {"status": "ok", "scenario_id": ctrl,
               "spec": {"cycle": "vecto-long-haul", "ambient_c": 40.0, "controller": ctrl}}
        records.append(rec)
        series[ctrl] = _fake_series(3600, 0.1 * i)  # 10 h
    study_figures.tcl1_over_distance(records, "vecto-long-haul", [40.0], ["nmpc", "pi", "rb"],
                                     lambda r: series[r["scenario_id"]], tmp_path / "x.png")
    fig = figs[0]
    ax_t, ax_v, ax_s = fig.axes
    assert ax_t.get_xlabel() == "time (h)" and ax_s.get_xlabel() == "distance (km)"
    assert ax_v.get_ylabel() == "vehicle speed (km/h)" and len(ax_v.lines) == 1
    nmpc, pi, rb = ax_t.lines[:3]
    assert nmpc.get_linestyle() != pi.get_linestyle() and pi.get_zorder() > nmpc.get_zorder()
    legend = fig.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == ["NMPC", "PI (paper)", "RB"]
    labels = _texts(fig)
    assert f"reference 48 {DEG_C} (NMPC, PI (paper))" in labels
    assert f"RB fan on 45 {DEG_C}" in labels
    # the title is whole and inside the image (it was cut off before)
    fig.canvas.draw()
    title = fig._suptitle
    box = title.get_window_extent()
    assert "VECTO Long Haul" in title.get_text()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width and box.y1 <= fig.bbox.height


def test_simulate_writes_an_html_report_with_the_paper_beside_ours(tmp_path):
    out = tmp_path / "rb"
    assert main(["simulate", "--controller", "rb", "--duration", "120", "--out", str(out)]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert re.search(r"<script[^>]*\bsrc=", page) is None  # plotly.js inline: opens offline
    assert "Plotly.newPlot" in page
    body = page[page.index("</head>"):]
    for marker in ('data-figure="timeseries"', 'data-figure="energy"', 'data-table="summary"',
                   'data-table="paper-energy-1"', 'data-table="provenance"'):
        assert marker in body
    assert "0.03532" in body  # Table 12, 40 degC, RB: the paper's e_CS beside ours
    def in_figure(label: str) -> bool:  # plotly's JSON escapes the degree sign
        return json.dumps(label)[1:-1] in body

    assert in_figure(f"fan on 45 {DEG_C}") and not in_figure(f"reference 48 {DEG_C}")
    assert "degC" not in body and "Cycle truncated to 120 s" in body


def test_no_html_and_the_report_command(tmp_path, capsys):
    out = tmp_path / "rb"
    assert main(["simulate", "--controller", "rb", "--duration", "60", "--out", str(out),
                 "--no-html"]) == 0
    assert not (out / "report.html").exists()
    assert main(["report", str(out)]) == 0 and (out / "report.html").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    capsys.readouterr()
    assert main(["report", str(empty)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {empty}: not an output folder") and "\n" not in err
