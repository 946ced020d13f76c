"""The Pareto study's table and figure: E_CS against the temperature penalty, per family."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from truckcool.fileio import save_figure
from truckcool.report.tables import fmt, md_table
from truckcool.simulation.style import controller_style
from truckcool.studies.pareto import K1_REF, Front, front_points, savings

AXES = (("penalty", f"temperature penalty K1 sum eps_T^2 (K1 = {K1_REF:g})"),
        ("above_ref_s", "seconds with T_cl1 above T_ref"))


def pareto_markdown(df: pd.DataFrame) -> str:
    """Every point of every front, then the savings at the paper's settings and at equal
    penalty on both penalty axes.

    Parameters
    ----------
    df : pandas.DataFrame
        The Pareto study's results frame.

    Returns
    -------
    str
        Markdown.
    """
    pts = front_points(df)
    if pts.empty:
        return "# Savings at equal temperature\n\nNo scenario has finished yet.\n"
    rows = [[controller_style(r["family"]).name, r["label"], fmt(r["energy_kwh"], 3),
             fmt(r["penalty"], 1), fmt(r["above_ref_s"], 0),
             "yes" if r["paper_setting"] else ""] for r in pts.to_dict("records")]
    out = ["# Savings at equal temperature", "",
           f"Penalty: the K1 term of Eq. 35 at K1 = {K1_REF:g} whatever the run's own K1 "
           "(the 10 s samples), and the seconds above T_ref. Equal-penalty saving: the "
           "baseline's E_CS interpolated on its front (non-dominated points joined linearly) "
           "at the controller's penalty; `-` where the front does not reach it.", "",
           md_table(["Family", "Setting", "E_CS (kWh)", "penalty", "s above T_ref",
                     "paper setting"], rows), ""]
    for axis, label in AXES:
        sav = savings(pts, axis)
        if sav.empty:
            continue
        srows = [[controller_style(r["controller"]).name, controller_style(r["baseline"]).name,
                  fmt(r["energy_kwh"], 3), fmt(r[axis], 1), fmt(r["saving_paper_pct"]),
                  fmt(r["baseline_energy_at_equal_kwh"], 3), fmt(r["saving_equal_pct"])]
                 for r in sav.to_dict("records")]
        out += [f"## Saving at the paper's settings, equal {label}", "",
                md_table(["Controller", "against", "E_CS (kWh)", axis, "paper-style saving (%)",
                          "baseline E_CS at equal penalty", "saving at equal penalty (%)"],
                         srows), ""]
    return "\n".join(out)


def pareto_figure(df: pd.DataFrame, path: Path) -> Path | None:
    """E_CS against both penalties, one front per family, the paper's settings ringed.

    Parameters
    ----------
    df : pandas.DataFrame
        The Pareto study's results frame.
    path : pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path or None
        The written file, None when no scenario has finished.
    """
    pts = front_points(df)
    if pts.empty:
        return None
    fig = Figure(figsize=(10, 4), layout="constrained")
    for ax, (axis, label) in zip(fig.subplots(1, 2), AXES, strict=True):
        for fam, group in pts.groupby("family"):
            st = controller_style(str(fam))
            ax.scatter(group[axis], group["energy_kwh"], color=st.color, s=18)
            front = Front.of(group, axis)
            ax.plot(front.penalty, front.energy_kwh, color=st.color, linestyle=st.mpl_dash,
                    label=st.name)
            paper = group[group["paper_setting"]]
            ax.scatter(paper[axis], paper["energy_kwh"], facecolors="none",
                       edgecolors=st.color, s=90)
        ax.set_xlabel(label)
        ax.set_ylabel("E_CS (kWh)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Energy against temperature penalty (rings: the paper's settings)",
                 fontsize=10)
    return save_figure(fig, path, dpi=120, format="png")


def gap_markdown(df: pd.DataFrame) -> str:
    """Gap to the optimum against compute, per NMPC configuration (rows) and cycle.

    Parameters
    ----------
    df : pandas.DataFrame
        The gap study's results frame.

    Returns
    -------
    str
        Markdown.
    """
    from truckcool.studies.pareto import gap_frame

    gaps = gap_frame(df)
    if gaps.empty:
        return "# NMPC gap to the optimum\n\nNo NMPC run has finished yet.\n"
    cycles = list(dict.fromkeys(gaps["cycle"]))
    rows = []
    for cfg, group in gaps.groupby("config", sort=False):
        by_cycle = {r["cycle"]: r for r in group.to_dict("records")}
        cells = [fmt(by_cycle[c]["gap_pct"]) if c in by_cycle else "-" for c in cycles]
        rows.append([cfg, *cells, fmt(group["gap_pct"].max()),
                     fmt(group["solve_ms_p50"].median(), 2)])
    return "\n".join([
        "# NMPC gap to the whole-cycle optimum against compute", "",
        "Gap = 100 (J_NMPC - J_opt) / J_opt, J of Eq. 35 over the run on the 10 s grid. "
        "p50: median solve time of the closed-loop run, ms (over the cycles).", "",
        md_table(["configuration", *[f"gap {c} (%)" for c in cycles], "worst gap (%)",
                  "p50 solve (ms)"], rows), ""])


def gap_figure(df: pd.DataFrame, path: Path) -> Path | None:
    """Fig. 11's companion: the gap to the optimum against the p50 solve time.

    Parameters
    ----------
    df : pandas.DataFrame
        The gap study's results frame.
    path : pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path or None
        The written file, None when no NMPC run has finished.
    """
    from truckcool.studies.pareto import gap_frame

    gaps = gap_frame(df)
    if gaps.empty:
        return None
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    for cycle, group in gaps.groupby("cycle"):
        ax.plot(group["solve_ms_p50"], group["gap_pct"], marker="o", linestyle="none",
                label=str(cycle))  # configurations, not a sequence: no lines
        for r in group.to_dict("records"):
            ax.annotate(r["config"], (r["solve_ms_p50"], r["gap_pct"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.axhline(1.0, color="gray", linestyle=":", label="1 % goal")
    ax.set_xlabel("NMPC p50 solve time (ms)")
    ax.set_ylabel("gap to the optimum's J (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path, dpi=120, format="png")
