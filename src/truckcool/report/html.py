"""One self-contained HTML report (``DIR/report.html``) of any output folder.

:func:`build_html_report` looks at what the folder holds and writes one page that opens
without a network (plotly.js is embedded once):

* ``simulate`` (``summary.json``): the run's summary with the paper's values beside ours, its
  time series (T_cl1 with its labelled guides and the 60 degC limit, fan and pump speeds,
  cooling power, vehicle speed, heat load, cumulative E_CS) and its energy bars;
* a study (``study.json``: ``compare``, ``horizons``, ``weights``): the tables of
  ``tables.md`` (:mod:`truckcool.report.tables`: the paper's numbers are not repeated here),
  one overlay of all controllers per cycle and ambient, the energy bars per controller;
* ``identify`` (``parameters.json``): the parameters with their 95 % intervals, the validation
  metrics beside the paper's Table 5, measured vs simulated (``validation.csv``);
* every kind: the provenance (``run.json``).

Figures are :mod:`plotly.graph_objects` figures; every figure sits in a
``<div class="tc-figure" data-figure="NAME">`` and every table has ``data-table="NAME"``, so a
browser test can check that each one rendered.
"""

from __future__ import annotations

import html
import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from truckcool.errors import InputError
from truckcool.fileio import json_text, write_text
from truckcool.provenance import RUN_JSON, read_run_json, recorded_config
from truckcool.report import paper
from truckcool.simulation.style import (
    DEG_C,
    GUIDE_PLOTLY,
    HEAT_LOAD_LABEL,
    LineStyle,
    controller_style,
    heat_load_w,
    line_styles,
    t_cl1_guides,
    time_scale,
)

REPORT_NAME = "report.html"

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:1.5em auto;
max-width:1200px;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{font-size:1.25em;border-bottom:1px solid #ddd;padding-bottom:.2em;
margin-top:1.6em}h3{font-size:1.05em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
blockquote{border-left:4px solid #e0b000;margin:.5em 0;padding:.2em .8em;background:#fffbe6}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.8em;max-height:30em}
.note{color:#555;font-size:.9em}
"""


# ------------------------------------------------------------------ page pieces

def _esc(text: Any) -> str:
    return html.escape(str(text).replace("degC", DEG_C))


def _table(name: str, headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows)
    return (f'<table data-table="{html.escape(name)}"><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table>")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def markdown_html(md: str, name: str) -> str:
    """The Markdown of :mod:`truckcool.report.tables` as HTML (headings, notes, pipe tables).

    Tables are named ``<name>-1``, ``<name>-2``, ... in order (``data-table``).

    Parameters
    ----------
    md : str
        The Markdown.
    name : str
        Prefix of the tables' names.

    Returns
    -------
    str
        HTML.
    """
    out, lines, n_tables, i = [], md.splitlines(), 0, 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("|"):
            block = []
            while i < len(lines) and lines[i].startswith("|"):
                block.append(lines[i])
                i += 1
            n_tables += 1
            body = [_cells(r) for r in block[2:]] if len(block) > 1 else []
            out.append(_table(f"{name}-{n_tables}", _cells(block[0]), body))
            continue
        m = re.match(r"(#{1,4}) (.*)", line)
        if m:
            level = min(len(m.group(1)) + 1, 4)  # the page has its own h1
            out.append(f"<h{level}>{_esc(m.group(2))}</h{level}>")
        elif line.startswith(">"):
            out.append(f"<blockquote>{_esc(line.lstrip('> '))}</blockquote>")
        elif line.strip():
            out.append(f"<p>{_esc(line)}</p>")
        i += 1
    return "\n".join(out)


def _figure(fig, name: str) -> str:
    div = fig.to_html(full_html=False, include_plotlyjs=False, div_id=f"fig-{name}",
                      config={"responsive": True, "displaylogo": False})
    return f'<div class="tc-figure" data-figure="{html.escape(name)}">{div}</div>'


def _page(title: str, sections: Sequence[tuple[str, str]]) -> str:
    from plotly.offline import get_plotlyjs

    body = "\n".join(f"<section><h2>{_esc(h)}</h2>\n{content}</section>"
                     for h, content in sections)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_esc(title)}</title><style>{_CSS}</style>"
            f'<script type="text/javascript">{get_plotlyjs()}</script></head>'
            f"<body><h1>{_esc(title)}</h1>\n{body}\n</body></html>\n")


def _provenance_section(out: Path) -> tuple[str, str]:
    rec = read_run_json(out)
    if rec is None:
        return ("Provenance", f'<p class="note">No {RUN_JSON} in this folder (made by an '
                              "older truckcool): its inputs are not recorded.</p>")
    plat = rec.get("platform", {})
    rows = [("command", " ".join(rec.get("command", []))),
            ("truckcool", rec.get("truckcool", {}).get("version", "?")),
            ("source SHA-256", rec.get("truckcool", {}).get("source_sha256", "?")),
            ("identity SHA-256", rec.get("identity_sha256", "?")),
            ("created (UTC)", rec.get("created_utc", "?")),
            ("platform", ", ".join(f"{k} {v}" for k, v in plat.items()))]
    cycles = rec.get("identity", {}).get("cycle_sha256")
    if isinstance(cycles, str):
        rows.append(("cycle SHA-256", cycles))
    elif isinstance(cycles, dict):
        rows += [(f"cycle {c} SHA-256", v) for c, v in cycles.items()]
    text = html.escape(json_text(rec, indent=1))
    return ("Provenance", _table("provenance", ("", "value"), rows)
            + f"<details><summary>{RUN_JSON}</summary><pre>{text}</pre></details>")


# ------------------------------------------------------------------ figures

def _f64(values) -> np.ndarray:
    return np.asarray(values, dtype=float)


_ROWS = (("t_cl1", f"T_cl1 ({DEG_C})"), ("fan", "fan speed (rpm)"), ("pump", "pump speed (rpm)"),
         ("power", "fan + pump power (kW)"), ("speed", "vehicle speed (km/h)"),
         ("load", "heat load (kW)"), ("energy", "cumulative E_CS (kWh)"))


def timeseries_figure(lines: Sequence[tuple[LineStyle, pd.DataFrame]], guides, title: str):
    """Overlay of runs on one cycle: T_cl1 with guides, fan, pump, power, speed, load, E_CS.

    ``lines`` are (style, time series) pairs; the disturbances (vehicle speed, heat load) are
    the same for every run of one cycle and ambient and are drawn once, from the first.

    Parameters
    ----------
    lines : sequence of (LineStyle, pandas.DataFrame)
        The runs and their styles.
    guides : sequence of Guide
        T_cl1 guide lines.
    title : str
        Figure title.

    Returns
    -------
    plotly.graph_objects.Figure
        The stacked panels.
    """
    from plotly.subplots import make_subplots

    duration = max(float(ts["t_s"].iloc[-1] - ts["t_s"].iloc[0]) for _, ts in lines)
    scale, unit = time_scale(duration)
    fig = make_subplots(rows=len(_ROWS), cols=1, shared_xaxes=True, vertical_spacing=0.025,
                        row_heights=[2.2] + [1.0] * (len(_ROWS) - 1))
    rows = {key: i + 1 for i, (key, _) in enumerate(_ROWS)}
    for k, (st, ts) in enumerate(lines):
        t = _f64(ts["t_s"] - ts["t_s"].iloc[0]) / scale
        common = dict(mode="lines", legendgroup=st.name, opacity=1.0 if k == 0 else 0.85,
                      line=dict(color=st.color, dash=st.plotly_dash, width=st.width))

        def add(key, y, t=t, st=st, common=common, **kw):
            fig.add_scatter(x=t, y=_f64(y), name=st.name, row=rows[key], col=1,
                            showlegend=(key == "t_cl1"), **{**common, **kw})

        add("t_cl1", ts["t_cl1_c"], hovertemplate=f"%{{y:.2f}} {DEG_C}")
        for key, col in (("fan", "n_fan_rpm"), ("pump", "n_pump_rpm")):
            if col in ts:
                add(key, ts[col], hovertemplate="%{y:.0f} rpm")
        if "p_fan_w" in ts and "p_pump_w" in ts:
            add("power", (ts["p_fan_w"] + ts["p_pump_w"]) / 1e3, hovertemplate="%{y:.3f} kW")
        if "e_cs_cum_kwh" in ts:
            add("energy", ts["e_cs_cum_kwh"], hovertemplate="%{y:.3f} kWh")
        if k == 0:
            grey = dict(mode="lines", line=dict(color="#555", width=1), showlegend=False)
            if "v_kmh" in ts:
                fig.add_scatter(x=t, y=_f64(ts["v_kmh"]), name="vehicle speed", row=rows["speed"],
                                col=1, hovertemplate="%{y:.1f} km/h", **grey)
            if "q_loss_m_w" in ts and "q_loss_aux_w" in ts:
                fig.add_scatter(x=t, y=_f64(heat_load_w(ts["q_loss_m_w"], ts["q_loss_aux_w"]))
                                / 1e3, name=HEAT_LOAD_LABEL, row=rows["load"], col=1,
                                hovertemplate="%{y:.2f} kW", **grey)
    for g in guides:
        # labels at the left, where a warm-up starts below them (as in the PNGs)
        fig.add_hline(y=g.value_c, line=GUIDE_PLOTLY[g.kind], row=1, col=1,
                      annotation_text=g.label,
                      annotation_position="bottom left" if g.kind == "limit" else "top left",
                      annotation_font=dict(size=10, color=GUIDE_PLOTLY[g.kind]["color"]))
    for key, label in _ROWS:
        fig.update_yaxes(title_text=label, title_font=dict(size=11), row=rows[key], col=1)
    fig.update_xaxes(title_text=f"time ({unit})", row=len(_ROWS), col=1)
    fig.update_layout(title=dict(text=title, x=0.01), height=1350, hovermode="x unified",
                      template="plotly_white", margin=dict(l=70, r=30, t=60, b=50),
                      legend=dict(orientation="h", y=1.02, x=1, xanchor="right",
                                  yanchor="bottom"))
    return fig


def energy_figure(rows: Sequence[dict[str, Any]], title: str):
    """Bars of E_fan and E_pump (stacked to E_CS) per run; ``rows`` carry ``group`` (the
    cycle and ambient), ``name`` (the legend name), ``energy_fan_kwh``, ``energy_pump_kwh``.

    Parameters
    ----------
    rows : sequence of dict
        One per run, with the keys above.
    title : str
        Figure title.

    Returns
    -------
    plotly.graph_objects.Figure
        The bar chart.
    """
    import plotly.graph_objects as go

    x = [[r["group"] for r in rows], [r["name"] for r in rows]]
    fig = go.Figure()
    for key, label, color in (("energy_fan_kwh", "fan", "#1f77b4"),
                              ("energy_pump_kwh", "pump", "#2ca02c")):
        fig.add_bar(x=x, y=[r[key] for r in rows], name=f"E_{label}", marker_color=color,
                    hovertemplate="%{y:.3f} kWh")
    totals = [r["energy_fan_kwh"] + r["energy_pump_kwh"] for r in rows]
    fig.add_scatter(x=x, y=totals, mode="text", text=[f"{v:.3f}" for v in totals],
                    textposition="top center", showlegend=False, hoverinfo="skip")
    fig.update_layout(barmode="stack", title=dict(text=title, x=0.01), template="plotly_white",
                      yaxis_title="energy (kWh)", height=420,
                      margin=dict(l=70, r=30, t=60, b=80))
    return fig


# ------------------------------------------------------------------ simulate

def _summary_rows(s: dict[str, Any]) -> list[tuple[str, str]]:
    def num(key, fmt, unit=""):
        v = s.get(key)
        return "-" if v is None else f"{v:{fmt}}{unit}"

    rows = [("cycle", s["cycle"]), ("ambient", f"{s['ambient_c']:g} {DEG_C}"),
            ("controller", controller_style(s["controller"]).name),
            ("distance", num("distance_km", ".2f", " km")),
            ("duration", num("duration_s", ".0f", " s")),
            ("E_fan / E_pump", f"{num('energy_fan_kwh', '.4f')} / "
                               f"{num('energy_pump_kwh', '.4f')} kWh"),
            ("E_CS", num("energy_kwh", ".4f", " kWh")),
            ("e_CS", num("e_cs_kwh_per_km", ".5f", " kWh/km"))]
    for key, label in (("t_cl1", "T_cl1"), ("t_cl2", "T_cl2"), ("t_aux", "T_aux"),
                       ("t_m", "T_M"), ("t_oil", "T_oil")):
        rows.append((f"{label} mean / max", f"{num(f'{key}_mean_c', '.2f')} / "
                                            f"{num(f'{key}_max_c', '.2f')} {DEG_C}"))
    rows.append(("limits", "held" if s.get("limits_ok") else
                 "VIOLATED: " + ", ".join(s.get("limits_violated", []))))
    if "j_total" in s:
        rows.append(("cost J (Eq. 35) total / temperature / energy",
                     f"{num('j_total', '.4g')} / {num('j_temp', '.4g')} / "
                     f"{num('j_energy', '.4g')}"))
    if "nmpc_solve_ms_p50" in s:
        rows.append(("NMPC solve p50 / p99 / max", f"{num('nmpc_solve_ms_p50', '.2f')} / "
                     f"{num('nmpc_solve_ms_p99', '.2f')} / {num('nmpc_solve_ms_max', '.2f')} ms"))
    rows.append(("wall time", num("wall_s", ".1f", " s")))
    return rows


def _simulate_report(out: Path) -> tuple[str, list[tuple[str, str]]]:
    from truckcool.report.tables import component_table, energy_table, results_frame
    from truckcool.studies.task import decimate

    s = json.loads((out / "summary.json").read_text())
    rec = read_run_json(out) or {}
    duration_limit = rec.get("identity", {}).get("duration_s")
    cycle, amb, ctrl = s["cycle"], float(s["ambient_c"]), s["controller"]
    # the run as a one-scenario study, so the paper's tables are built by the one code path
    df = results_frame([{"scenario_id": "run", "status": "ok", "summary": s,
                         "fingerprint": rec.get("identity_sha256", ""),
                         "spec": {"cycle": cycle, "ambient_c": amb, "controller": ctrl,
                                  "duration_s": duration_limit}}])
    et = paper.PAPER_ENERGY_TABLE.get(cycle, "no paper table for this cycle")
    ct = paper.PAPER_COMPONENT_TABLE.get(cycle, "no paper table for this cycle")
    note = (f"<blockquote>Cycle truncated to {duration_limit:g} s: the paper's values are for "
            "whole cycles and are shown for orientation only.</blockquote>"
            if duration_limit else "")
    summary_html = (_table("summary", ("metric", "value"), _summary_rows(s))
                    + f"<h3>Beside the paper ({_esc(et)})</h3>" + note
                    + markdown_html(energy_table(df, cycle, [amb], [ctrl]), "paper-energy")
                    + f"<h3>Component temperatures, {DEG_C} (cf. {_esc(ct)})</h3>"
                    + markdown_html(component_table(df, cycle, [amb], [ctrl]), "paper-components"))
    ts = decimate(pd.read_parquet(out / "timeseries.parquet"))
    guides = t_cl1_guides([ctrl], recorded_config(out))
    name = controller_style(ctrl).name
    title = f"{cycle}, {amb:g} {DEG_C}, {name}"
    fig = timeseries_figure([(controller_style(ctrl), ts)], guides, title)
    bars = energy_figure([{"group": f"{cycle} {amb:g} {DEG_C}", "name": name, **s}],
                         "Cooling-system energy")
    return (f"truckcool simulate: {title}",
            [("Summary", summary_html), ("Time series", _figure(fig, "timeseries")),
             ("Energy", _figure(bars, "energy"))])


# ------------------------------------------------------------------ studies

def _study_report(out: Path) -> tuple[str, list[tuple[str, str]]]:
    from truckcool.report.build import build_report
    from truckcool.studies.store import StudyStore

    store = StudyStore(out)
    manifest = store.read_manifest()
    kind = manifest.get("kind", "study")
    tables_md = out / "tables.md"
    if not tables_md.exists():
        build_report(out, figures=False)
    sections = [("Tables", markdown_html(tables_md.read_text(), "tables"))]
    records = [store.read_record(s["scenario_id"]) for s in manifest["scenarios"]]
    labels = {s["scenario_id"]: s.get("label", "") for s in manifest["scenarios"]}
    ok = [r for r in records if r is not None and r.get("status") == "ok"]
    config = recorded_config(out)
    groups: dict[tuple[str, float], list[dict]] = {}
    for r in ok:
        groups.setdefault((r["spec"]["cycle"], float(r["spec"]["ambient_c"])), []).append(r)
    figs, bar_rows = [], []
    for n, ((cycle, amb), recs) in enumerate(groups.items(), start=1):
        keys = [(r["spec"]["controller"], labels.get(r["scenario_id"], "")) for r in recs]
        styles = line_styles(keys)
        lines = []
        for r, key in zip(recs, keys, strict=True):
            ts = store.read_timeseries(r)
            if ts is not None and not ts.empty:
                lines.append((styles[key], ts))
            bar_rows.append({"group": f"{cycle} {amb:g} {DEG_C}", "name": styles[key].name,
                             **r["summary"]})
        if lines:
            guides = t_cl1_guides(list(dict.fromkeys(k[0] for k in keys)), config)
            title = f"{paper.PAPER_CYCLE_NAMES.get(cycle, cycle)} ({cycle}), {amb:g} {DEG_C}"
            figs.append(_figure(timeseries_figure(lines, guides, title), f"overlay-{n}"))
    if figs:
        sections.append(("Time series per cycle and ambient", "\n".join(figs)))
    if bar_rows:
        sections.append(("Energy per controller",
                         _figure(energy_figure(bar_rows, "Cooling-system energy"), "energy")))
    missing = len(records) - len(ok)
    if missing:
        sections.insert(0, ("Status", f'<p class="note">{missing} of {len(records)} scenarios '
                                      "not run or failed (see the tables).</p>"))
    title = {"compare": "controller comparison", "horizons": "NMPC horizon study (Table 6)",
             "weights": "NMPC weight study (Table 7)"}.get(kind, f"study '{kind}'")
    return f"truckcool {title}: {out.name}", sections


# ------------------------------------------------------------------ identify

_SIGNAL_NAMES = {"t_cl1": "T_cl1 (coolant)", "t_m": "T_M (motor winding)", "t_oil": "T_oil"}


def validation_figure(val: pd.DataFrame):
    """Measured vs simulated T_cl1, T_M, T_oil over time, the validation window shaded.

    Parameters
    ----------
    val : pandas.DataFrame
        The validation table (:func:`truckcool.identification.pipeline.validation_frame`).

    Returns
    -------
    plotly.graph_objects.Figure
        One panel per signal.
    """
    from plotly.subplots import make_subplots

    t_rel = _f64(val["t_s"] - val["t_s"].iloc[0])
    scale, unit = time_scale(float(t_rel[-1]))
    t = t_rel / scale
    split = t[int(np.argmax(val["window"].to_numpy() == "validation"))]
    signals = [s for s in _SIGNAL_NAMES if f"{s}_measured_c" in val]
    fig = make_subplots(rows=len(signals), cols=1, shared_xaxes=True, vertical_spacing=0.05)
    for i, sig in enumerate(signals, start=1):
        fig.add_scatter(x=t, y=_f64(val[f"{sig}_measured_c"]), mode="lines", name="measured",
                        line=dict(color="#888", width=1), legendgroup="measured",
                        showlegend=i == 1, row=i, col=1)
        fig.add_scatter(x=t, y=_f64(val[f"{sig}_simulated_c"]), mode="lines", name="simulated",
                        line=dict(color="#d62728", width=2, dash="dash"),
                        legendgroup="simulated", showlegend=i == 1, row=i, col=1)
        fig.add_vrect(x0=split, x1=t[-1], fillcolor="#1f77b4", opacity=0.07, line_width=0,
                      row=i, col=1)
        fig.update_yaxes(title_text=f"{_SIGNAL_NAMES[sig]} ({DEG_C})",
                         title_font=dict(size=11), row=i, col=1)
    fig.add_vline(x=split, line=dict(color="#1f77b4", dash="dash", width=1),
                  annotation_text="validation \u2192", annotation_position="top right")
    fig.update_xaxes(title_text=f"time ({unit})", row=len(signals), col=1)
    fig.update_layout(title=dict(text="Measured vs simulated (free run from the start)", x=0.01),
                      height=800, template="plotly_white", hovermode="x unified",
                      margin=dict(l=70, r=30, t=60, b=50))
    return fig


def _bound(v, missing: str) -> str:
    """An interval end; JSON null is an unbounded (infinite) one."""
    return missing if v is None else f"{v:.4g}"


def _identify_report(out: Path) -> tuple[str, list[tuple[str, str]]]:
    pj = json.loads((out / "parameters.json").read_text())
    params, prov = pj["parameters"], pj.get("provenance", {})
    truth = prov.get("true_parameters", {})
    headers = ["parameter", "unit", "initial", "final", "std", "95 % interval", "identifiable",
               "why"] + (["true"] if truth else [])
    rows = []
    for name, p in params.items():
        lo, hi = p.get("ci95") or (None, None)
        row = [name, p.get("unit", ""), f"{p['initial']:.5g}", f"{p['final']:.5g}",
               "-" if p.get("std") is None else f"{p['std']:.3g}",
               "-" if lo is None and hi is None else
               f"{_bound(lo, '-inf')} .. {_bound(hi, 'inf')}",
               "yes" if p.get("identifiable") else "no", p.get("reason", "")]
        if truth:
            row.append(f"{truth[name]:.5g}" if name in truth else "-")
        rows.append(row)
    sections = [("Parameters (paper Table 4)", _table("parameters", headers, rows))]
    metrics_path = out / "metrics.json"
    if metrics_path.exists():
        metrics = json.loads(metrics_path.read_text())
        mrows = []
        for sig, windows in metrics.items():
            ref = paper.VALIDATION_TABLE.get(sig)
            for w, m in windows.items():
                pref = ([f"{ref.r2:.2f}", f"{ref.nrmse_pct:.2f}"] if ref and w == "validation"
                        else ["-", "-"])
                mrows.append([_SIGNAL_NAMES.get(sig, sig), w, f"{m['r2']:.3f}",
                              f"{m['rmse_k']:.3f}", f"{m['nrmse_pct']:.2f}", *pref])
        sections.append(("Validation metrics", _table(
            "metrics", ["signal", "window", "R\u00b2", "RMSE (K)", "NRMSE (%)",
                        "paper R\u00b2 (Table 5)", "paper NRMSE (%)"], mrows)))
    val_path = out / "validation.csv"
    if val_path.exists():
        sections.append(("Measured vs simulated",
                         _figure(validation_figure(pd.read_csv(val_path)), "validation")))
    else:
        sections.append(("Measured vs simulated", '<p class="note">No validation.csv (made by '
                                                  "an older truckcool): see validation.png."
                                                  "</p>"))
    labels = {"data": "data", "note": "note", "samples": "samples", "nfev": "evaluations",
              "final_cost": "final cost (K\u00b2)", "rms_residual_c": "RMS residual (K)",
              "message": "solver message"}
    fit_rows = [(label, f"{prov[k]:.4g}" if isinstance(prov[k], float) else prov[k])
                for k, label in labels.items() if k in prov]
    sections.append(("Fit", _table("fit", ("", "value"), fit_rows)))
    source = Path(str(prov.get("data", out.name))).name
    return f"truckcool identify: {source}", sections


# ------------------------------------------------------------------ entry point

def report_kind(out_dir: str | Path) -> str:
    """``simulate``, ``study`` or ``identify``: what the folder holds.

    Raises
    ------
    InputError
        The folder holds none of ``summary.json``, ``study.json``, ``parameters.json``.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        An output folder.

    Returns
    -------
    str
        The kind.
    """
    out = Path(out_dir)
    if (out / "study.json").exists():
        return "study"
    if (out / "parameters.json").exists():
        return "identify"
    if (out / "summary.json").exists() and (out / "timeseries.parquet").exists():
        return "simulate"
    raise InputError("not an output folder of simulate, compare, study or identify (no "
                     "summary.json with timeseries.parquet, study.json or parameters.json); "
                     "pass the --out folder of one of those commands", path=out)


def build_html_report(out_dir: str | Path) -> Path:
    """Write ``DIR/report.html`` for the output folder ``DIR`` (see the module docstring).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        A ``simulate``, study or ``identify`` output folder.

    Returns
    -------
    Path
        The written report (atomically: a killed run leaves no half page).
    """
    out = Path(out_dir)
    kind = report_kind(out)
    title, sections = {"simulate": _simulate_report, "study": _study_report,
                       "identify": _identify_report}[kind](out)
    sections = [*sections, _provenance_section(out)]
    return write_text(out / REPORT_NAME, _page(title, sections))
