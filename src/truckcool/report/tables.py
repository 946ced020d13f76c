"""Study results as a table (``results.csv``) and as the paper's tables (``tables.md``).

Everything here is a pure function of the stored scenario records, so the tables can be
rebuilt at any time from a study directory (``truckcool study report DIR``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import pandas as pd

from truckcool.report import paper

COMPONENTS = (("t_aux", "T_aux", 85.0), ("t_cl2", "T_cl2", 60.0), ("t_m", "T_M", 110.0),
              ("t_oil", "T_oil", 90.0))
"""(summary key prefix, label, limit degC) of Tables 13/15/17; all limits strict (SPEC 7)."""

T_CL1_MAX_LIMIT_C = 60.0
"""T_cl1 max <= 60 degC (SPEC 7; Table 7's constraint)."""

SPEC_COLUMNS = ("scenario_id", "label", "status", "error", "cycle", "ambient_c", "controller")


def results_frame(records: Sequence[dict[str, Any] | None]) -> pd.DataFrame:
    """One row per record: identity, status, NMPC overrides, then every summary key.

    The spec's ``cycle``/``ambient_c``/``controller`` are authoritative (they also exist for
    failed runs); list-valued summary entries are joined with ``;``.

    Parameters
    ----------
    records : sequence of dict or None
        Scenario records (``scenarios/<id>.json``); None entries are skipped.

    Returns
    -------
    pandas.DataFrame
        The results table (``results.csv``).
    """
    rows = []
    for rec in records:
        if rec is None:
            continue
        spec = rec["spec"]
        row: dict[str, Any] = {"scenario_id": rec["scenario_id"], "label": rec.get("label", ""),
                               "status": rec["status"], "error": rec.get("error") or "",
                               "cycle": spec["cycle"], "ambient_c": spec["ambient_c"],
                               "controller": spec["controller"],
                               "duration_limit_s": spec.get("duration_s")}
        for k, v in (spec.get("nmpc") or {}).items():
            row[f"nmpc_{k}"] = v
        for k, v in (spec.get("params") or {}).items():
            row[f"param_{k}"] = v
        for k, v in (rec.get("summary") or {}).items():
            if k in row:
                continue
            row[k] = ";".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v) \
                if isinstance(v, list) else v
        row.update({"fingerprint": rec["fingerprint"], "worker": rec.get("worker"),
                    "finished_utc": rec.get("finished_utc")})
        rows.append(row)
    return pd.DataFrame(rows)


def _name(controller: str) -> str:
    """The readable controller name of the figures' legends (NMPC, PI (paper), RB...)."""
    from truckcool.simulation.style import controller_style

    return controller_style(controller).name


def _num(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(v) else v


def fmt(x: Any, digits: int = 2) -> str:
    """A number with ``digits`` decimals, ``-`` for missing.

    Parameters
    ----------
    x : object
        A number, or None/NaN/text for missing.
    digits : int
        Decimals.

    Returns
    -------
    str
        The formatted number.
    """
    v = _num(x)
    return "-" if v is None else f"{v:.{digits}f}"


def md_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown pipe table.

    Parameters
    ----------
    headers : sequence of str
        Column titles.
    rows : sequence of sequence of str
        Cells, row by row.

    Returns
    -------
    str
        Markdown.
    """
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _lookup(df: pd.DataFrame, **match: Any) -> dict[str, Any] | None:
    sel = df
    for k, v in match.items():
        if k not in sel.columns:
            return None
        sel = sel[sel[k] == v]
    return None if sel.empty else sel.iloc[0].to_dict()


def _ok(row: dict[str, Any] | None) -> bool:
    return row is not None and row.get("status") == "ok"


def _truncation_note(df: pd.DataFrame) -> str:
    limits = df["duration_limit_s"].dropna().unique() if "duration_limit_s" in df else []
    if len(limits) == 0:
        return ""
    return (f"\n> Cycles truncated to {', '.join(f'{v:g}' for v in limits)} s: the paper's "
            "values are for whole cycles and are shown for orientation only.\n")


def has_optimum(df: pd.DataFrame) -> bool:
    """Whether the study ran the whole-cycle optimum (then its tables get J and gap columns).

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame.

    Returns
    -------
    bool
    """
    return "controller" in df and bool((df["controller"] == "optimum").any())


def gap_pct(row: dict[str, Any] | None, optimum: dict[str, Any] | None) -> str:
    """``100 (J - J_opt) / J_opt`` of a run against the optimum of its scenario, or ``-``.

    Parameters
    ----------
    row, optimum : dict or None
        The run's and the optimum's result rows.

    Returns
    -------
    str
        The gap in %, formatted, or ``-`` when either is missing or failed.
    """
    if not (_ok(row) and _ok(optimum)):
        return "-"
    j, j_opt = _num(row.get("j_total")), _num(optimum.get("j_total"))
    if j is None or not j_opt:
        return "-"
    return fmt(100.0 * (j - j_opt) / j_opt)


def _j_cells(row: dict[str, Any] | None, optimum: dict[str, Any] | None) -> list[str]:
    """The J and gap-to-optimum cells of a row."""
    return [fmt(row.get("j_total"), 0) if _ok(row) else "-", gap_pct(row, optimum)]


J_HEADERS = ["J (Eq. 35)", "gap to optimum (%)"]


def energy_table(df: pd.DataFrame, cycle: str, ambients_c: Sequence[float],
                 controllers: Sequence[str]) -> str:
    """Tables 12/14/16: e_CS, reduction of NMPC against each baseline, mean/max T_cl1; with
    the optimum in the study, J and the gap to the optimum of the same cycle and ambient.

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame (:func:`results_frame`).
    cycle : str
        The cycle of the table.
    ambients_c : sequence of float
        Ambient temperatures (rows), degC.
    controllers : sequence of str
        Controllers (rows), in table order.

    Returns
    -------
    str
        Markdown.
    """
    ref = paper.ENERGY_TABLES.get(cycle, {})
    with_j = has_optimum(df)
    headers = ["T_amb (degC)", "Controller", "e_CS (kWh/km)", "NMPC red. (%)",
               "mean T_cl1 (degC)", "max T_cl1 (degC)", *(J_HEADERS if with_j else []),
               "paper e_CS", "paper red. (%)", "paper mean/max T_cl1"]
    rows = []
    for amb in ambients_c:
        nmpc = _lookup(df, cycle=cycle, ambient_c=amb, controller="nmpc")
        opt = _lookup(df, cycle=cycle, ambient_c=amb, controller="optimum")
        for ctrl in controllers:
            r = _lookup(df, cycle=cycle, ambient_c=amb, controller=ctrl)
            p = ref.get((amb, ctrl))
            red = p_red = "-"
            if ctrl != "nmpc" and _ok(r) and _ok(nmpc) and _num(r["e_cs_kwh_per_km"]):
                red = fmt(paper.reduction_pct(r["e_cs_kwh_per_km"], nmpc["e_cs_kwh_per_km"]))
            if p and p.reduction_pct is not None:
                p_red = fmt(p.reduction_pct)  # as printed (see truckcool.report.paper)
            pref = [fmt(p.e_cs_kwh_per_km, 5), p_red,
                    f"{p.t_cl1_mean_c:.2f} / {p.t_cl1_max_c:.2f}"] if p else ["-", "-", "-"]
            if not _ok(r):
                what = "not run" if r is None else f"FAILED: {r['error']}"
                rows.append([f"{amb:g}", _name(ctrl), what, "-", "-", "-",
                             *(["-", "-"] if with_j else []), *pref])
                continue
            tmax = fmt(r["t_cl1_max_c"]) + (" !" if r["t_cl1_max_c"] > T_CL1_MAX_LIMIT_C else "")
            rows.append([f"{amb:g}", _name(ctrl), fmt(r["e_cs_kwh_per_km"], 5), red,
                         fmt(r["t_cl1_mean_c"]), tmax,
                         *(_j_cells(r, opt) if with_j else []), *pref])
    return md_table(headers, rows)


def component_table(df: pd.DataFrame, cycle: str, ambients_c: Sequence[float],
                    controllers: Sequence[str]) -> str:
    """Tables 13/15/17: component mean/max against their limits (`!` marks a violation).

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame (:func:`results_frame`).
    cycle : str
        The cycle of the table.
    ambients_c : sequence of float
        Ambient temperatures (rows), degC.
    controllers : sequence of str
        Controllers (rows), in table order.

    Returns
    -------
    str
        Markdown.
    """
    headers = ["Controller", "T_amb (degC)"]
    for _, label, _ in COMPONENTS:
        headers += [f"{label} mean", f"{label} max"]
    rows = []
    for ctrl in controllers:
        for amb in ambients_c:
            r = _lookup(df, cycle=cycle, ambient_c=amb, controller=ctrl)
            if not _ok(r):
                rows.append([_name(ctrl), f"{amb:g}"] + ["-"] * (2 * len(COMPONENTS)))
                continue
            cells = [_name(ctrl), f"{amb:g}"]
            for key, _, limit in COMPONENTS:
                vmax = r[f"{key}_max_c"]
                cells += [fmt(r[f"{key}_mean_c"], 1),
                          fmt(vmax, 1) + (" !" if vmax >= limit else "")]
            rows.append(cells)
    rows.append(["Limit", ""] + [c for _, _, lim in COMPONENTS for c in ("", f"<{lim:g}")])
    return md_table(headers, rows)


def compare_markdown(df: pd.DataFrame, cycles: Sequence[str], ambients_c: Sequence[float],
                     controllers: Sequence[str]) -> str:
    """The whole ``tables.md`` of a comparison study.

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame (:func:`results_frame`).
    cycles : sequence of str
        Cycles, one section each.
    ambients_c : sequence of float
        Ambient temperatures, degC.
    controllers : sequence of str
        Controllers, in table order.

    Returns
    -------
    str
        Markdown.
    """
    out = ["# Controller comparison (paper sections 4.2-4.4)", _truncation_note(df),
           "NMPC red. = 100 (e_CS,baseline - e_CS,NMPC) / e_CS,baseline, in the baseline's "
           "row. `!` marks a limit violation (T_cl1 max <= 60 degC; components strict).", ""]
    for cycle in cycles:
        name = paper.PAPER_CYCLE_NAMES.get(cycle, cycle)
        et = paper.PAPER_ENERGY_TABLE.get(cycle, "no paper table")
        ct = paper.PAPER_COMPONENT_TABLE.get(cycle, "no paper table")
        out += [f"## {cycle} (paper: {name})", "", f"### Energy (cf. {et})", "",
                energy_table(df, cycle, ambients_c, controllers), "",
                f"### Component temperatures, degC (cf. {ct})", "",
                component_table(df, cycle, ambients_c, controllers), ""]
    return "\n".join(out)


def horizons_markdown(df: pd.DataFrame) -> str:
    """Table 6 beside ours: E_CS and wall time per (Ts, p, c).

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame (:func:`results_frame`).

    Returns
    -------
    str
        Markdown.
    """
    with_j = has_optimum(df)
    headers = ["Test", "Ts (s)", "p", "c", "t_WC (s)", "E_CS (kWh)", "e_CS (kWh/km)",
               "solve mean / p99 (ms)", "RTF", *(J_HEADERS if with_j else []),
               "paper t_WC (s)", "paper E_CS (kWh)"]
    opt = _lookup(df, controller="optimum")
    opt_ts = _num(opt.get("nmpc_ts_s")) if opt else None
    rows = []
    for r in df.to_dict("records"):
        p = paper.HORIZON_TABLE.get(r["label"])
        if r["controller"] == "optimum":
            head = ["optimum", fmt(r.get("nmpc_ts_s"), 0) if opt_ts else "10", "whole cycle",
                    "whole cycle"]
        else:
            head = [r["label"], fmt(r.get("nmpc_ts_s"), 0),
                    fmt(r.get("nmpc_prediction_horizon"), 0), fmt(r.get("nmpc_control_horizon"), 0)]
        pref = [f"{p.t_wc_s:g}", f"{p.e_cs_kwh:.2f}"] if p else ["-", "-"]
        if r["status"] != "ok":
            rows.append(head + [f"FAILED: {r['error']}", "-", "-", "-", "-",
                                *(["-", "-"] if with_j else []), *pref])
            continue
        solve = f"{fmt(r.get('nmpc_solve_ms_mean'), 1)} / {fmt(r.get('nmpc_solve_ms_p99'), 1)}"
        if r["controller"] == "optimum":
            solve = f"{fmt(r.get('optimum_solve_s'), 1)} s (one solve)"
        # J sums a stage every T_s: comparable with the optimum's only on its grid
        same_grid = (_num(r.get("nmpc_ts_s")) or 10.0) == (opt_ts or 10.0)
        j_cells = _j_cells(r, opt) if same_grid else [fmt(r.get("j_total"), 0), "- (other T_s)"]
        rows.append(head + [fmt(r["wall_s"], 1), fmt(r["energy_kwh"], 3),
                            fmt(r["e_cs_kwh_per_km"], 5), solve, fmt(r.get("rtf"), 4),
                            *(j_cells if with_j else []), *pref])
    ok = df[(df["status"] == "ok") & (df["controller"] != "optimum")]
    best = ("" if ok.empty else
            f"\nLowest E_CS here: {ok.loc[ok['energy_kwh'].idxmin(), 'label']}; "
            "in the paper: T3 (Ts 10 s, p 12), also the fastest.\n")
    return "\n".join(["# NMPC horizon study (paper Table 6, Fig. 11)", _truncation_note(df),
                      "t_WC: wall time of the whole closed-loop run (plant + controller), "
                      "measured inside its worker; runs that shared the cores with other runs "
                      "(--jobs > 1) are slower, so time Table 6 with --jobs 1. The paper's is "
                      "MATLAB/Simulink on an i7-11800H.", "",
                      md_table(headers, rows), best])


def weights_markdown(df: pd.DataFrame) -> str:
    """Table 7 beside ours: mean/max T_cl1, E_CS, e_CS and which violate 60 degC.

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame (:func:`results_frame`).

    Returns
    -------
    str
        Markdown.
    """
    headers = ["K1", "K2", "mean T_cl1", "max T_cl1", "E_CS (kWh)", "e_CS (kWh/km)",
               "> 60 degC", "paper mean / max T_cl1", "paper E_CS", "paper e_CS", "paper > 60"]
    rows, base_rows = [], []
    for r in df.to_dict("records"):
        if r["controller"] != "nmpc":
            e_ref = paper.WEIGHT_BASELINES_KWH_PER_KM.get(r["controller"])
            ours = fmt(r.get("e_cs_kwh_per_km"), 5) if r["status"] == "ok" else "FAILED"
            base_rows.append([_name(r["controller"]), ours, fmt(e_ref, 5)])
            continue
        k1, k2 = r.get("nmpc_k1"), r.get("nmpc_k2")
        p = paper.WEIGHT_TABLE.get((_num(k1), _num(k2)))
        pref = ([f"{p.t_cl1_mean_c:.2f} / {p.t_cl1_max_c:.2f}", f"{p.e_cs_kwh:.2f}",
                 f"{p.e_cs_kwh_per_km:.5f}", "yes" if p.t_cl1_max_c > T_CL1_MAX_LIMIT_C else "no"]
                if p else ["-"] * 4)
        head = [f"{_num(k1):g}" if _num(k1) is not None else "-",
                f"{_num(k2):g}" if _num(k2) is not None else "-"]
        if r["status"] != "ok":
            rows.append(head + [f"FAILED: {r['error']}", "-", "-", "-", "-", *pref])
            continue
        viol = "yes" if r["t_cl1_max_c"] > T_CL1_MAX_LIMIT_C else "no"
        rows.append(head + [fmt(r["t_cl1_mean_c"]), fmt(r["t_cl1_max_c"]),
                            fmt(r["energy_kwh"], 3), fmt(r["e_cs_kwh_per_km"], 5), viol, *pref])
    out = ["# NMPC weight study (paper Table 7)", _truncation_note(df), md_table(headers, rows)]
    if base_rows:
        out += ["", "Baselines (paper section 3.12):", "",
                md_table(["Controller", "e_CS (kWh/km)", "paper e_CS"], base_rows)]
    return "\n".join(out) + "\n"


def scenarios_markdown(df: pd.DataFrame, title: str) -> str:
    """Any other study (e.g. a parameter sweep built with the Python API): one row per run.

    Parameters
    ----------
    df : pandas.DataFrame
        The study's results frame (:func:`results_frame`).
    title : str
        Heading of the table.

    Returns
    -------
    str
        Markdown.
    """
    with_j = has_optimum(df)
    headers = ["Scenario", "Cycle", "T_amb (degC)", "Controller", "E_CS (kWh)", "e_CS (kWh/km)",
               "mean / max T_cl1", "max T_aux / T_M / T_oil", "limits",
               *(J_HEADERS if with_j else [])]
    rows = []
    for r in df.to_dict("records"):
        head = [r["label"] or r["scenario_id"], r["cycle"], f"{r['ambient_c']:g}",
                _name(r["controller"])]
        if r["status"] != "ok":
            rows.append(head + [f"FAILED: {r['error']}", "-", "-", "-", "-",
                                *(["-", "-"] if with_j else [])])
            continue
        if with_j:
            opt = _lookup(df, cycle=r["cycle"], ambient_c=r["ambient_c"], controller="optimum")
            j_cells = _j_cells(r, opt)
        rows.append(head + [fmt(r["energy_kwh"], 3), fmt(r["e_cs_kwh_per_km"], 5),
                            f"{fmt(r['t_cl1_mean_c'])} / {fmt(r['t_cl1_max_c'])}",
                            " / ".join(fmt(r[f"{k}_max_c"], 1) for k in ("t_aux", "t_m", "t_oil")),
                            "held" if r["limits_ok"] else "VIOLATED",
                            *(j_cells if with_j else [])])
    return "\n".join([f"# {title}", _truncation_note(df), md_table(headers, rows)]) + "\n"
