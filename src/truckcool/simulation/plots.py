"""Figures of one closed-loop run: T_cl1 against its guides with the vehicle speed, actuator
speeds, cooling power.

Figures are :class:`matplotlib.figure.Figure` objects, not pyplot's: no global figure state and
no backend chosen at import, so a user's interactive backend is left alone. Names, units, the
time unit and the guide lines come from :mod:`truckcool.simulation.style`.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from truckcool.fileio import save_figure
from truckcool.thermal.circuit import INPUT_INDEX, STATE_INDEX


def _save(fig, path: Path) -> Path:
    return save_figure(fig, path, dpi=120)


def plot_result(result, out_dir, *, config=None) -> list[Path]:
    """Write ``t_cl1.png``, ``actuators.png`` and ``cooling_power.png`` to ``out_dir``.

    ``config`` (the run's :class:`~truckcool.simulation.config.RunConfig`, default the
    package defaults) sets the T_cl1 guides: the reference of NMPC and PI, the fan switch
    points of the rule-based controller, and the 60 degC limit.

    Parameters
    ----------
    result : SimulationResult
        The run.
    out_dir : str or pathlib.Path
        Output folder.
    config : RunConfig, optional
        The run's configuration (sets the guides).

    Returns
    -------
    list of pathlib.Path
        The written figures.
    """
    from truckcool.simulation.style import (
        DEG_C,
        HEAT_LOAD_LABEL,
        controller_style,
        draw_guides_mpl,
        heat_load_w,
        t_cl1_guides,
        time_scale,
    )

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scale, unit = time_scale(result.duration_s)
    t = (result.t_s - result.t_s[0]) / scale
    xlabel = f"time ({unit})"
    title = f"{result.cycle}, {result.ambient_c:g} {DEG_C}, " \
            f"{controller_style(result.controller).name}"
    paths = []

    x, u = result.states_c, result.inputs
    fig = Figure(figsize=(10, 5.6), layout="constrained")
    ax, av = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    ax.plot(t, x[:, STATE_INDEX["t_cl1_c"]], lw=1.0, color="tab:blue", label="T_cl1", zorder=3)
    ax.plot(t, x[:, STATE_INDEX["t_cl2_c"]], lw=0.8, ls="--", color="tab:cyan", alpha=0.8,
            label="T_cl2", zorder=2)
    draw_guides_mpl(ax, t_cl1_guides([result.controller], config))
    ax.set(ylabel=f"coolant temperature ({DEG_C})", title=title)
    ax.legend(loc="lower right", fontsize=8)
    av.plot(t, u[:, INPUT_INDEX["v_kmh"]], lw=0.7, color="0.3")
    av.set(ylabel="vehicle speed (km/h)", xlabel=xlabel)
    for a in (ax, av):
        a.grid(alpha=0.3)
    paths.append(_save(fig, out / "t_cl1.png"))

    fig = Figure(figsize=(10, 5), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    a1.plot(t, u[:, INPUT_INDEX["n_fan_rpm"]], lw=0.7, color="tab:blue")
    a1.set(ylabel="fan speed (rpm)", title=title)
    a2.plot(t, u[:, INPUT_INDEX["n_pump_rpm"]], lw=0.7, color="tab:green")
    a2.set(ylabel="pump speed (rpm)", xlabel=xlabel)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    paths.append(_save(fig, out / "actuators.png"))

    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    load_w = heat_load_w(u[:, INPUT_INDEX["q_loss_m_w"]], u[:, INPUT_INDEX["q_loss_aux_w"]])
    ax.plot(t, load_w / 1e3, lw=0.7, color="0.55", label=HEAT_LOAD_LABEL)
    ax.plot(t, result.flows["q_rad_w"] / 1e3, lw=0.8, color="tab:red", label="radiator Q_rad")
    ax.plot(t, (result.p_fan_w + result.p_pump_w) / 1e3, lw=0.9, color="tab:blue",
            label="fan + pump power")
    ax.set(xlabel=xlabel, ylabel="power (kW)", title=title)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "cooling_power.png"))
    return paths
