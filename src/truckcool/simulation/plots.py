"""Figures of one closed-loop run: T_cl1 against its reference, actuator speeds, cooling power.

Figures are :class:`matplotlib.figure.Figure` objects, not pyplot's: no global figure state and
no backend chosen at import, so a user's interactive backend is left alone.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from truckcool.fileio import save_figure
from truckcool.thermal.circuit import INPUT_INDEX, STATE_INDEX


def _save(fig, path: Path) -> Path:
    return save_figure(fig, path, dpi=120, bbox_inches="tight")


def plot_result(result, out_dir, *, t_ref_c: float = 48.0) -> list[Path]:
    """Write ``t_cl1.png``, ``actuators.png`` and ``cooling_power.png`` to ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_h = result.t_s / 3600.0
    title = f"{result.cycle}, {result.ambient_c:g} degC, {result.controller.upper()}"
    paths = []

    x, u = result.states_c, result.inputs
    fig = Figure(figsize=(10, 4))
    ax = fig.subplots()
    ax.plot(t_h, x[:, STATE_INDEX["t_cl1_c"]], lw=0.8, label="T_cl1")
    ax.plot(t_h, x[:, STATE_INDEX["t_cl2_c"]], lw=0.6, alpha=0.7, label="T_cl2")
    ax.axhline(t_ref_c, color="k", ls="--", lw=0.8, label=f"reference {t_ref_c:g} degC")
    ax.axhline(60.0, color="r", ls=":", lw=0.8, label="limit 60 degC")
    ax.set(xlabel="time / h", ylabel="temperature / degC", title=title)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "t_cl1.png"))

    fig = Figure(figsize=(10, 5))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    a1.plot(t_h, u[:, INPUT_INDEX["n_fan_rpm"]], lw=0.7, color="tab:blue")
    a1.set(ylabel="n_fan / rpm", title=title)
    a2.plot(t_h, u[:, INPUT_INDEX["n_pump_rpm"]], lw=0.7, color="tab:green")
    a2.set(ylabel="n_pump / rpm", xlabel="time / h")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    paths.append(_save(fig, out / "actuators.png"))

    fig = Figure(figsize=(10, 4))
    ax = fig.subplots()
    ax.plot(t_h, result.flows["q_rad_w"] / 1e3, lw=0.7, label="radiator Q_rad")
    load_w = 2 * u[:, INPUT_INDEX["q_loss_m_w"]] + u[:, INPUT_INDEX["q_loss_aux_w"]]
    ax.plot(t_h, load_w / 1e3, lw=0.7, alpha=0.7,
            label="heat load 2 Q_loss_M + Q_loss_aux")
    ax.plot(t_h, (result.p_fan_w + result.p_pump_w) / 1e3, lw=0.7, label="fan + pump power")
    ax.set(xlabel="time / h", ylabel="power / kW", title=title)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "cooling_power.png"))
    return paths
