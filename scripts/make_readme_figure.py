"""The README's figure: NMPC vs PI vs rule-based on the first 30 min of ``selv-like`` at 40 degC.

Runs the three controllers through :func:`truckcool.simulation.run_case` (the same code path as
``truckcool simulate``) and draws T_cl1 and the cooling-system power of each. The docs build
executes :func:`comparison_figure` on the getting-started page, so the figure there is always
the current code's; ``python scripts/make_readme_figure.py`` writes the committed copy the
README shows, ``docs/_static/readme-figure.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from matplotlib.figure import Figure

CYCLE = "selv-like"
AMBIENT_C = 40.0
DURATION_S = 1800.0
CONTROLLERS = ("rb", "pi", "nmpc")
LABELS = {"rb": "rule-based (Table 10)", "pi": "PI (Table 11)", "nmpc": "NMPC (Eqs. 35-36)"}
TARGET = Path(__file__).resolve().parents[1] / "docs" / "_static" / "readme-figure.png"


def run_controllers(duration_s: float = DURATION_S) -> dict:
    """Run every controller of :data:`CONTROLLERS` on the same cycle and ambient.

    Parameters
    ----------
    duration_s : float
        Length of the run from the cycle's start, s.

    Returns
    -------
    dict
        ``{controller: CaseResult}`` with the 1 Hz time series kept.
    """
    from truckcool.simulation import run_case

    return {c: run_case(CYCLE, AMBIENT_C, c, duration_s=duration_s, keep_timeseries=True)
            for c in CONTROLLERS}


def comparison_figure(cases: dict) -> Figure:
    """T_cl1 (top) and fan + pump electrical power (bottom) of each controller.

    Parameters
    ----------
    cases : dict
        ``{controller: CaseResult}`` as :func:`run_controllers` returns.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (no pyplot state is touched).
    """
    fig = Figure(figsize=(8, 4.6), layout="constrained")
    ax_t, ax_p = fig.subplots(2, 1, sharex=True)
    for kind, case in cases.items():
        ts = case.timeseries
        t_min = ts["t_s"] / 60.0
        s = case.summary
        label = f"{LABELS[kind]}: E_CS {s['energy_kwh']:.3f} kWh"
        ax_t.plot(t_min, ts["t_cl1_c"], label=label, lw=1.2)
        ax_p.plot(t_min, (ts["p_fan_w"] + ts["p_pump_w"]) / 1e3, lw=1.0)
    ax_t.axhline(60.0, color="k", ls=":", lw=1, label="T_cl1 limit 60 °C")
    ax_t.set_ylabel("T_cl1 (°C)")
    ax_p.set_ylabel("fan + pump power (kW)")
    ax_p.set_xlabel("time (min)")
    ax_t.legend(fontsize=8, loc="lower right")
    ax_t.set_title(f"{CYCLE}, first {DURATION_S / 60:.0f} min, ambient {AMBIENT_C:.0f} °C",
                   fontsize=10)
    return fig


def main() -> int:
    """Write :data:`TARGET` from fresh runs; returns the exit status."""
    fig = comparison_figure(run_controllers())
    TARGET.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(TARGET, dpi=110)
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
