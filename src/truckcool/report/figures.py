"""Figures of the studies, drawn from stored scenario files only.

* :func:`tcl1_over_distance` - Figs. 12-14: T_cl1 over time and distance and the vehicle speed
  for one cycle, one column per ambient temperature, one line per controller;
* :func:`energy_vs_compute` - Fig. 11: E_CS against wall time per horizon configuration.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure  # no pyplot: no global state, no backend switched

from truckcool.fileio import save_figure
from truckcool.report import paper
from truckcool.simulation.style import (
    CONTROLLER_STYLE,
    DEG_C,
    controller_style,
    draw_guides_mpl,
    t_cl1_guides,
    time_scale,
)

__all__ = ["CONTROLLER_STYLE", "T_REF_C", "energy_vs_compute", "tcl1_over_distance"]

T_REF_C = 48.0
"""NMPC / PI target of T_cl1 (paper 3.11), the default reference guide."""


def _save(fig, path: Path) -> Path:
    """Save through a temporary name so a killed run leaves no truncated image."""
    return save_figure(fig, path, dpi=120, format=path.suffix.lstrip("."))


def _ok_record(records, cycle: str, amb: float, ctrl: str) -> dict[str, Any] | None:
    return next((r for r in records if r and r["status"] == "ok"
                 and r["spec"]["cycle"] == cycle and r["spec"]["ambient_c"] == amb
                 and r["spec"]["controller"] == ctrl), None)


def tcl1_over_distance(records: Sequence[dict[str, Any]], cycle: str,
                       ambients_c: Sequence[float], controllers: Sequence[str],
                       load: Callable[[dict[str, Any]], pd.DataFrame | None], path: Path,
                       config=None) -> Path | None:
    """Draw T_cl1 over time and over distance, and the vehicle speed, for ``cycle``.

    One column per ambient temperature; rows: T_cl1 over time (with each controller's
    labelled reference or switch points and the 60 degC limit), the vehicle speed over time
    (standstills, which show as vertical jumps over distance) and T_cl1 over distance (like
    the paper's Figs. 12-14). ``load(record)`` returns the stored time series (columns
    ``t_s``, ``s_m``, ``t_cl1_c``, and ``v_kmh`` when stored); ``config`` (a
    :class:`~truckcool.simulation.config.RunConfig`) sets the guide lines. Returns the written
    path, or ``None`` when no scenario of the cycle has a time series.

    Parameters
    ----------
    records : sequence of dict
        The study's scenario records.
    cycle : str
        The cycle drawn.
    ambients_c : sequence of float
        Ambient temperatures (columns), degC.
    controllers : sequence of str
        Controllers drawn.
    load : callable
        ``load(record)``: the record's stored time series, or None.
    path : pathlib.Path
        PNG file to write.
    config : RunConfig, optional
        Sets the guide lines.

    Returns
    -------
    pathlib.Path or None
        The written file.
    """
    series = {}
    for amb in ambients_c:
        for ctrl in controllers:
            rec = _ok_record(records, cycle, amb, ctrl)
            ts = load(rec) if rec else None
            if ts is not None and not ts.empty:
                series[(amb, ctrl)] = ts
    if not series:
        return None
    scale, unit = time_scale(max(float(ts["t_s"].iloc[-1] - ts["t_s"].iloc[0])
                                 for ts in series.values()))
    guides = t_cl1_guides([c for c in controllers if any(k[1] == c for k in series)], config)
    fig = Figure(figsize=(4.8 * len(ambients_c) + 0.6, 8.2), layout="constrained")
    axes = fig.subplots(3, len(ambients_c), squeeze=False, sharey="row")
    for j, amb in enumerate(ambients_c):
        ax_t, ax_v, ax_s = axes[0][j], axes[1][j], axes[2][j]
        speed_drawn = False
        for ctrl in controllers:
            ts = series.get((amb, ctrl))
            if ts is None:
                continue
            st = controller_style(ctrl)
            kw = dict(color=st.color, ls=st.mpl_dash, lw=st.width * 0.55, zorder=st.zorder,
                      alpha=0.95, label=st.name)
            t = (ts["t_s"] - ts["t_s"].iloc[0]) / scale
            ax_t.plot(t, ts["t_cl1_c"], **kw)
            ax_s.plot(ts["s_m"] / 1000.0, ts["t_cl1_c"], **kw)
            if not speed_drawn and "v_kmh" in ts:  # the same cycle for every controller
                ax_v.plot(t, ts["v_kmh"], color="0.3", lw=0.7)
                speed_drawn = True
        draw_guides_mpl(ax_t, guides)
        ax_t.set_title(f"T_amb = {amb:g} {DEG_C}", fontsize=10)
        ax_t.set_xlabel(f"time ({unit})")
        ax_v.set_xlabel(f"time ({unit})")
        ax_s.set_xlabel("distance (km)")
        if not speed_drawn:
            ax_v.text(0.5, 0.5, "no speed stored (older study)", ha="center",
                      transform=ax_v.transAxes, fontsize=8, color="0.4")
        for ax in (ax_t, ax_v, ax_s):
            ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"T_cl1 ({DEG_C})")
    axes[1][0].set_ylabel("vehicle speed (km/h)")
    axes[2][0].set_ylabel(f"T_cl1 ({DEG_C})")
    handles, names = axes[0][0].get_legend_handles_labels()
    for ax in axes[0][1:]:  # a controller may have run at some ambients only
        for h, n in zip(*ax.get_legend_handles_labels(), strict=True):
            if n not in names:
                handles.append(h)
                names.append(n)
    fig.legend(handles, names, loc="outside lower center", ncols=len(names), fontsize=9)
    fig.suptitle(f"Coolant temperature T_cl1: {paper.PAPER_CYCLE_NAMES.get(cycle, cycle)}",
                 fontsize=11, wrap=True)
    return _save(fig, path)


def energy_vs_compute(df: pd.DataFrame, path: Path) -> Path | None:
    """Fig. 11: E_CS over wall time per Table 6 configuration, ours beside the paper's.

    Parameters
    ----------
    df : pandas.DataFrame
        The horizon study's results frame.
    path : pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path or None
        The written file, None when there is nothing to draw.
    """
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return None
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    ax1.scatter(ok["wall_s"], ok["energy_kwh"], color="tab:blue")
    for r in ok.to_dict("records"):
        ax1.annotate(r["label"], (r["wall_s"], r["energy_kwh"]), textcoords="offset points",
                     xytext=(4, 4), fontsize=8)
    ax1.set_title("this toolkit")
    refs = paper.HORIZON_TABLE
    ax2.scatter([v.t_wc_s for v in refs.values()], [v.e_cs_kwh for v in refs.values()],
                color="tab:gray", marker="s")
    for name, v in refs.items():
        ax2.annotate(name, (v.t_wc_s, v.e_cs_kwh), textcoords="offset points", xytext=(4, 4),
                     fontsize=8)
    ax2.set_title("paper Table 6 (MATLAB, i7-11800H)")
    for ax in (ax1, ax2):
        ax.set_xlabel("wall time of the run t_WC (s)")
        ax.set_ylabel("E_CS (kWh)")
        ax.grid(alpha=0.3)
    fig.suptitle("Cooling-system energy vs computational effort (Fig. 11)", fontsize=10)
    return _save(fig, path)
