"""``truckcool cycles list|show|plot`` and ``truckcool disturbances``."""

from __future__ import annotations

from pathlib import Path

import click

from truckcool.cli.options import (
    cycle_map_option,
    cycles_dir_option,
    dialect_options,
    force_option,
    reading,
    weather_option,
)
from truckcool.errors import InputError
from truckcool.fileio import atomic_path, json_text, save_figure


@click.group("cycles", short_help="List, show and plot driving cycles.")
def cycles_group() -> None:
    """Driving cycles: list the named ones, show their statistics, plot them."""


@cycles_group.command("list")
def list_cmd() -> None:
    """The named cycles."""
    from truckcool.cycles.library import CYCLE_NAMES, VECTO_FILES

    for name in CYCLE_NAMES:
        origin = f"VECTO file {VECTO_FILES[name]}" if name in VECTO_FILES else \
            "generated from the SeLv cycle's published statistics"
        click.echo(f"{name:26s} {origin}")


def _stats(name: str, cycles_dir, force: bool, read: dict):
    from truckcool.cycles import load_cycle
    from truckcool.cycles.stats import cycle_statistics
    from truckcool.vehicle import drive

    dialect, mapping = reading(**read)
    cycle = load_cycle(name, cycles_dir, allow_implausible=force, dialect=dialect,
                       mapping=mapping)
    trace = drive(cycle)
    return cycle, trace, cycle_statistics(trace)


@cycles_group.command("show", short_help="Statistics of a cycle as driven at 1 Hz.")
@click.argument("cycle")
@click.option("--json", "as_json", is_flag=True, help="Print the statistics as JSON.")
@cycles_dir_option
@force_option
@dialect_options
@cycle_map_option
def show_cmd(cycle: str, as_json: bool, cycles_dir, force: bool, **read) -> None:
    """Statistics of CYCLE (a name or a .vdri/.csv path), as driven at 1 Hz."""
    _, _, st = _stats(cycle, cycles_dir, force, read)
    d = st.to_dict()
    if as_json:
        click.echo(json_text(d))
        return
    click.echo(f"cycle              {st.name}")
    click.echo(f"distance           {st.distance_km:.2f} km")
    click.echo(f"duration           {st.duration_s:.0f} s ({st.duration_s / 3600:.2f} h)")
    click.echo(f"mean speed         {st.mean_speed_kmh:.1f} km/h (max {st.max_speed_kmh:.1f})")
    click.echo(f"stops              {st.stops} (standstill {st.standstill_s:.0f} s)")
    click.echo(f"grade              {st.grade_min_pct:.2f} .. {st.grade_max_pct:.2f} %")
    click.echo(f"longest climb > 2% {st.climb_longest_s:.0f} s, mean {st.climb_mean_grade_pct:.2f} %,"
               f" max {st.climb_max_grade_pct:.2f} %")
    click.echo(f"acceleration events {st.acc_events}: 95th percentile {st.acc_event_p95_s:.0f} s, "
               f"longest {st.acc_event_longest_s:.0f} s")


@cycles_group.command("plot", short_help="Speed and grade over distance (PNG).")
@click.argument("cycle")
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False),
              help="PNG file to write [default: <cycle>.png in the current folder].")
@cycles_dir_option
@force_option
@dialect_options
@cycle_map_option
def plot_cmd(cycle: str, output: Path | None, cycles_dir, force: bool, **read) -> None:
    """Speed and grade of CYCLE over distance (like the paper's Fig. 10)."""
    from matplotlib.figure import Figure

    output = output or Path(f"{Path(cycle).stem}.png")
    if output.suffix.lower() != ".png":
        raise InputError("the plot is written as PNG: give an output file ending in .png",
                         path=output)
    cyc, trace, st = _stats(cycle, cycles_dir, force, read)
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    ax = fig.subplots()
    km = trace.s_m / 1000.0
    ax.plot(km, trace.v_kmh, lw=0.7, color="tab:blue", label="speed")
    ax.set_xlabel("distance (km)")
    ax.set_ylabel("speed (km/h)", color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(km, trace.grade_pct, lw=0.6, color="tab:orange", label="grade")
    ax2.set_ylabel("grade (%)", color="tab:orange")
    ax.set_title(f"{st.name}: {st.distance_km:.0f} km, {st.duration_s / 3600:.2f} h")
    save_figure(fig, output, format="png", dpi=120)
    click.echo(f"wrote {output}")


@click.command("disturbances", short_help="The 1 Hz disturbances of a cycle (Parquet).")
@click.option("--cycle", "cycle", required=True, help="Cycle name or .vdri/.csv path.")
@click.option("--ambient", "ambient_c", type=float,
              help="Constant ambient temperature, degC (required unless --weather or a cycle "
                   "file with a t_amb_c column gives it).")
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False), required=True,
              help="Parquet file to write.")
@cycles_dir_option
@force_option
@dialect_options
@cycle_map_option
@weather_option
def disturbances_cmd(cycle: str, ambient_c: float | None, output: Path, cycles_dir,
                     force: bool, weather: Path | None, **read) -> None:
    """The 1 Hz disturbances of a cycle at an ambient (Parquet)."""
    from truckcool.cycles import load_cycle
    from truckcool.cycles.weather import read_weather
    from truckcool.params import check_ambient_c
    from truckcool.vehicle import build_disturbances

    if ambient_c is not None:
        check_ambient_c(ambient_c, what="--ambient")
        if weather is not None:
            raise InputError("give --ambient (constant) or --weather (varying), not both")
    dialect, mapping = reading(**read)
    cyc = load_cycle(cycle, cycles_dir, allow_implausible=force, dialect=dialect,
                     mapping=mapping)
    if ambient_c is not None and cyc.t_amb_c is not None:
        raise InputError("the cycle file has its own t_amb_c column: drop --ambient",
                         path=cyc.source)
    df = build_disturbances(cyc, ambient_c,
                            weather=read_weather(weather, dialect) if weather else None)
    meta = {k: v for k, v in df.attrs.items() if k != "energy_kwh"}
    out = df.copy()
    out.attrs = {"truckcool": json_text({**meta, "energy_kwh": df.attrs["energy_kwh"]},
                                        indent=None)}
    with atomic_path(output) as tmp:
        out.to_parquet(tmp, index=False)
    click.echo(f"wrote {output}: {len(df)} s, {df.attrs['distance_km']:.1f} km, "
               f"mean Q_loss_aux {df['q_loss_aux_w'].mean() / 1e3:.2f} kW, "
               f"mean 2 Q_loss_M {2 * df['q_loss_m_w'].mean() / 1e3:.2f} kW")


def register(cli: click.Group) -> None:
    """Add the commands of this module to the top-level group.

    Parameters
    ----------
    cli : click.Group
        The ``truckcool`` group.
    """
    cli.add_command(cycles_group)
    cli.add_command(disturbances_cmd)
