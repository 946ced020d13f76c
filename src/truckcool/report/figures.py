"""Figures of the studies, drawn from stored scenario files only.

* :func:`tcl1_over_distance` - Figs. 12-14: T_cl1 over distance for one cycle, one panel per
  ambient temperature, one line per controller;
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

T_REF_C = 48.0
"""NMPC / PI target of T_cl1 (paper 3.11), drawn as a guide."""

CONTROLLER_STYLE = {"nmpc": ("NMPC", "tab:blue"), "pi": ("PI (paper)", "tab:orange"),
                    "pi-tuned": ("PI (tuned)", "tab:purple"),
                    "rb": ("RB", "tab:green")}


def _save(fig, path: Path) -> Path:
    """Save through a temporary name so a killed run leaves no truncated image."""
    return save_figure(fig, path, dpi=120, format=path.suffix.lstrip("."))


def tcl1_over_distance(records: Sequence[dict[str, Any]], cycle: str,
                       ambients_c: Sequence[float], controllers: Sequence[str],
                       load: Callable[[dict[str, Any]], pd.DataFrame | None], path: Path
                       ) -> Path | None:
    """Draw T_cl1 over distance for ``cycle`` (like the paper's Figs. 12-14).

    ``load(record)`` returns the stored time series (columns ``s_m``, ``t_cl1_c``). Returns the
    written path, or ``None`` when no scenario of the cycle has a time series.
    """
    fig = Figure(figsize=(4.2 * len(ambients_c), 3.4))
    axes = fig.subplots(1, len(ambients_c), sharey=True, squeeze=False)
    drawn = False
    for ax, amb in zip(axes[0], ambients_c, strict=True):
        for ctrl in controllers:
            rec = next((r for r in records if r and r["status"] == "ok"
                        and r["spec"]["cycle"] == cycle and r["spec"]["ambient_c"] == amb
                        and r["spec"]["controller"] == ctrl), None)
            ts = load(rec) if rec else None
            if ts is None or ts.empty:
                continue
            name, color = CONTROLLER_STYLE.get(ctrl, (ctrl, None))
            ax.plot(ts["s_m"] / 1000.0, ts["t_cl1_c"], lw=0.8, color=color, label=name)
            drawn = True
        ax.axhline(T_REF_C, color="k", ls=":", lw=0.8)
        ax.set_title(f"T_amb = {amb:g} degC")
        ax.set_xlabel("distance (km)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("T_cl1 (degC)")
    if not drawn:
        return None
    axes[0][-1].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"Coolant temperature T_cl1, {paper.PAPER_CYCLE_NAMES.get(cycle, cycle)} "
                 f"({cycle})", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def energy_vs_compute(df: pd.DataFrame, path: Path) -> Path | None:
    """Fig. 11: E_CS over wall time per Table 6 configuration, ours beside the paper's."""
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return None
    fig = Figure(figsize=(9, 3.6))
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
    fig.tight_layout()
    return _save(fig, path)
