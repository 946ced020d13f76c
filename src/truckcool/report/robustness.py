"""Tables and figure of the robustness study (:mod:`truckcool.studies.robustness`).

Saving of the NMPC against a baseline under a condition: ``1 - E_CS,NMPC / E_CS,baseline``,
the baseline taken under the same condition where the condition can affect it (a model error
for the model-tuned PI, the EKF for every controller) and from its nominal run otherwise (a
forecast reaches only the NMPC). Every saving is shown with the temperatures it was bought
with: the NMPC's T_cl1 maximum and its seconds above the 48 degC reference beside the
baseline's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from truckcool.fileio import save_figure
from truckcool.report.figures import CONTROLLER_STYLE
from truckcool.report.tables import fmt, md_table
from truckcool.studies.robustness import OFFSET_FREE

BASELINES = ("pi", "pi-tuned", "rb")


def robustness_frame(df: pd.DataFrame) -> pd.DataFrame:
    """One row per cycle and condition: the NMPC's figures and its saving against each baseline.

    ``df`` is the study's results frame (``label`` = condition); conditions keep the study's
    order. Columns: ``cycle``, ``condition``, ``energy_kwh_nmpc``, ``t_cl1_max_c_nmpc``,
    ``above_ref_s_nmpc``, and per baseline ``energy_kwh_<b>``, ``saving_pct_<b>``,
    ``above_ref_s_<b>``.

    Parameters
    ----------
    df : pandas.DataFrame
        The robustness study's results frame.

    Returns
    -------
    pandas.DataFrame
        One row per cycle and condition.
    """
    ok = df[df["status"] == "ok"]
    rows = []
    for cycle in dict.fromkeys(df["cycle"]):
        sub = ok[ok["cycle"] == cycle]
        nominal = {r["controller"]: r for r in sub[sub["label"] == "nominal"].to_dict("records")}
        for cond in dict.fromkeys(df[df["cycle"] == cycle]["label"]):
            here = {r["controller"]: r for r in sub[sub["label"] == cond].to_dict("records")}
            if cond.endswith(OFFSET_FREE):  # a mitigation: the baselines of its model error
                base_cond = cond.removesuffix(OFFSET_FREE)
                base = {r["controller"]: r for r in
                        sub[sub["label"] == base_cond].to_dict("records")}
                here = {**{k: v for k, v in base.items() if k != "nmpc"}, **here}
            nmpc = here.get("nmpc")
            row = {"cycle": cycle, "condition": cond,
                   "energy_kwh_nmpc": nmpc["energy_kwh"] if nmpc else np.nan,
                   "t_cl1_max_c_nmpc": nmpc["t_cl1_max_c"] if nmpc else np.nan,
                   "above_ref_s_nmpc": nmpc.get("t_cl1_above_ref_s", np.nan) if nmpc else np.nan}
            for b in BASELINES:
                base = here.get(b) or nominal.get(b)
                e_b = base["energy_kwh"] if base else np.nan
                row[f"energy_kwh_{b}"] = e_b
                row[f"saving_pct_{b}"] = 100.0 * (1.0 - row["energy_kwh_nmpc"] / e_b)
                row[f"above_ref_s_{b}"] = base.get("t_cl1_above_ref_s", np.nan) if base else np.nan
                row[f"t_cl1_max_c_{b}"] = base["t_cl1_max_c"] if base else np.nan
            rows.append(row)
    return pd.DataFrame(rows)


def robustness_markdown(df: pd.DataFrame) -> str:
    """The study's tables, one per cycle.

    Parameters
    ----------
    df : pandas.DataFrame
        The robustness study's results frame.

    Returns
    -------
    str
        Markdown.
    """
    frame = robustness_frame(df)
    names = {b: CONTROLLER_STYLE.get(b, (b, None))[0] for b in BASELINES}
    parts = ["# Robustness: the NMPC's saving under imperfect forecasts, models and sensors\n",
             "Saving = 1 - E_CS(NMPC) / E_CS(baseline), the baseline under the same condition "
             "where it can affect it, else its nominal run. T_cl1 max and the seconds above "
             "48 degC show what each saving was bought with (NMPC / baseline). Rows ending "
             "in '+ offset-free' run the offset-free NMPC under that model error (the "
             "mitigation), against the baselines under the same error.\n"]
    for cycle in dict.fromkeys(frame["cycle"]):
        sub = frame[frame["cycle"] == cycle]
        headers = ["condition", "E_CS NMPC (kWh)",
                   *(f"saving vs {names[b]} (%)" for b in BASELINES),
                   "T_cl1 max NMPC (degC)", "s > 48 degC NMPC",
                   *(f"s > 48 degC {names[b]}" for b in BASELINES)]
        rows = [[r["condition"], fmt(r["energy_kwh_nmpc"], 3),
                 *(fmt(r[f"saving_pct_{b}"], 1) for b in BASELINES),
                 fmt(r["t_cl1_max_c_nmpc"], 2), fmt(r["above_ref_s_nmpc"], 0),
                 *(fmt(r[f"above_ref_s_{b}"], 0) for b in BASELINES)]
                for r in sub.to_dict("records")]
        parts.append(f"## {cycle}\n\n" + md_table(headers, rows))
    return "\n".join(parts) + "\n"


def robustness_figure(df: pd.DataFrame, path: Path) -> Path | None:
    """Savings against each baseline and seconds above 48 degC per condition, one row per cycle.

    Parameters
    ----------
    df : pandas.DataFrame
        The robustness study's results frame.
    path : pathlib.Path
        PNG file to write.

    Returns
    -------
    pathlib.Path or None
        The written file, None when there is nothing to draw.
    """
    frame = robustness_frame(df)
    if frame.empty:
        return None
    cycles = list(dict.fromkeys(frame["cycle"]))
    n_cond = int(frame.groupby("cycle").size().max())
    fig = Figure(figsize=(12, 0.32 * n_cond * len(cycles) + 1.5), layout="constrained")
    axes = fig.subplots(len(cycles), 2, squeeze=False, sharey="row")
    width = 0.8 / len(BASELINES)
    for (ax_s, ax_t), cycle in zip(axes, cycles, strict=True):
        sub = frame[frame["cycle"] == cycle].reset_index(drop=True)
        y = np.arange(len(sub))
        for i, b in enumerate(BASELINES):
            name, color = CONTROLLER_STYLE.get(b, (b, None))
            ax_s.barh(y + (i - 1) * width, sub[f"saving_pct_{b}"], height=width, color=color,
                      label=f"vs {name}")
        ax_t.barh(y - width / 2, sub["above_ref_s_nmpc"] / 60.0, height=width,
                  color=CONTROLLER_STYLE["nmpc"][1], label="NMPC")
        ax_t.barh(y + width / 2, sub["above_ref_s_pi-tuned"] / 60.0, height=width,
                  color=CONTROLLER_STYLE["pi-tuned"][1], label="PI (tuned)")
        ax_s.set_yticks(y, sub["condition"], fontsize=8)
        ax_s.invert_yaxis()
        ax_s.axvline(0.0, color="k", lw=0.8)
        ax_s.set_title(f"{cycle}: NMPC energy saving", fontsize=9, pad=18 if ax_s is axes[0][0]
                       else 6)
        ax_t.set_title(f"{cycle}: time with T_cl1 above 48 °C", fontsize=9,
                       pad=18 if ax_t is axes[0][1] else 6)
        ax_s.set_xlabel("saving (%)")
        ax_t.set_xlabel("time above 48 °C (min)")
        for ax in (ax_s, ax_t):
            ax.grid(axis="x", alpha=0.3)
    # legends above the first row, clear of the bars
    axes[0][0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.04), ncol=3,
                      frameon=False)
    axes[0][1].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.04), ncol=2,
                      frameon=False)
    return save_figure(fig, path, dpi=110)
