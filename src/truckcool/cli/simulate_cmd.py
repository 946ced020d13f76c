"""``truckcool simulate``: one closed-loop run, files and a summary out."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from truckcool.cli.options import (
    cycle_map_option,
    cycles_dir_option,
    dialect_options,
    force_option,
    given,
    reading,
    weather_option,
)
from truckcool.cli.outputs import (
    finish_simulate,
    no_html_option,
    overwrite_option,
    prepare_simulate,
    write_html,
)
from truckcool.errors import InputError
from truckcool.estimation import ESTIMATOR_KINDS
from truckcool.fileio import atomic_path, json_text
from truckcool.provenance import RUN_JSON
from truckcool.simulation import CONTROLLER_KINDS, load_run_config, run_case
from truckcool.simulation.cases import with_forecast


def _write_atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp:
        write(tmp)


def _print_summary(summary: dict, out: Path, written: list[str], ambient_varies: bool) -> None:
    console = Console(stderr=False)
    table = Table(title=f"{summary['cycle']} at {summary['ambient_c']:g} \N{DEGREE SIGN}C"
                        f"{' (mean)' if ambient_varies else ''}, "
                        f"controller {summary['controller']}", show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        ("distance", f"{summary['distance_km']:.1f} km"),
        ("duration", f"{summary['duration_s'] / 3600:.2f} h"),
        ("E_pump / E_fan", f"{summary['energy_pump_kwh']:.3f} / {summary['energy_fan_kwh']:.3f} kWh"),
        ("E_CS", f"{summary['energy_kwh']:.3f} kWh"),
        ("e_CS", f"{summary['e_cs_kwh_per_km']:.5f} kWh/km"),
    ]
    for key, label in (("t_cl1", "T_cl1"), ("t_aux", "T_aux"), ("t_cl2", "T_cl2"), ("t_m", "T_M"),
                       ("t_oil", "T_oil")):
        rows.append((f"{label} mean / max", f"{summary[f'{key}_mean_c']:.2f} / "
                                            f"{summary[f'{key}_max_c']:.2f} \N{DEGREE SIGN}C"))
    rows.append(("limits", "held" if summary["limits_ok"] else
                 "VIOLATED: " + ", ".join(summary["limits_violated"])))
    if "nmpc_solve_ms_p50" in summary:
        rows.append(("NMPC solve p50 / p99 / max",
                     f"{summary['nmpc_solve_ms_p50']:.3f} / {summary['nmpc_solve_ms_p99']:.3f} / "
                     f"{summary['nmpc_solve_ms_max']:.3f} ms"))
        rows.append(("NMPC fallbacks", f"{summary['nmpc_fallbacks']} of {summary['nmpc_steps']}"))
    if "j_total" in summary:
        rows.append(("J (Eq. 35): total = temperature + energy",
                     f"{summary['j_total']:.1f} = {summary['j_temp']:.1f} + "
                     f"{summary['j_energy']:.1f}"))
    if "optimum_status" in summary:
        rows.append(("optimum: IPOPT status, iterations, solve time",
                     f"{summary['optimum_status']}, {summary['optimum_iterations']}, "
                     f"{summary['optimum_solve_s']:.2f} s"))
        rows.append(("optimum: replay vs predicted states", f"{summary['optimum_replay_err_k']:.1e} K"))
    if summary.get("estimator"):
        rows.append(("estimator", f"{summary['estimator']} on {', '.join(summary['est_sensors'])}"
                                  f" (noise {summary['est_sensor_noise_k']:g} K)"))
        for key, label in (("t_m_c", "T_M"), ("t_oil_c", "T_oil"), ("t_aux_c", "T_aux"),
                           ("t_cl1_c", "T_cl1")):
            late = summary[f"est_max_err_{key.removesuffix('_c')}_k"]
            rows.append((f"{label} estimate error: RMSE over the run / max after "
                         f"{summary['est_settle_time_s']:g} s",
                         f"{summary['est_rmse_' + key.removesuffix('_c') + '_k']:.3f} / "
                         + (f"{late:.3f} K" if late is not None else "- (run too short)")))
    rows.append(("wall time", f"{summary['wall_s']:.2f} s"))
    for r in rows:
        table.add_row(*r)
    console.print(table)
    files = [written[0], "run.json", *written[1:]]
    console.print(f"wrote {out}/{', '.join(files)}")


COMPILE_NOTICE = "compiling the NMPC solver (once, about 30 s)\N{HORIZONTAL ELLIPSIS}"
"""Printed on stderr when the NMPC's compiled functions are not in the disk cache yet."""


@contextmanager
def _compile_notice(controller: str) -> Iterator[None]:
    """Print :data:`COMPILE_NOTICE` once if the NMPC's functions get compiled in the block."""
    from truckcool.codegen import compile_notice

    told = []

    def tell(_name: str) -> None:
        if not told:
            told.append(True)
            click.echo(COMPILE_NOTICE, err=True)

    if controller != "nmpc":
        yield
        return
    with compile_notice(tell):
        yield


def _has_ambient_column(cycle: str, dialect, mapping) -> bool:
    """Whether ``cycle`` is a cycle file with its own ambient column (``t_amb_c``)."""
    from truckcool.cycles.readers import aliases
    from truckcool.cycles.table import read_table

    path = Path(cycle).expanduser()
    if not path.is_file():
        return False
    wanted = {a.lower() for a in aliases("ambient")}
    return any(h.lower() in wanted for h in read_table(path, dialect, mapping).header)


def _forecast_table(kind: str | None, error: float | None) -> dict | None:
    """The ``[forecast]`` overrides of ``--forecast`` / ``--forecast-error``."""
    from truckcool.forecast import FORECAST_KINDS

    table: dict = {}
    if kind is not None:
        if kind in FORECAST_KINDS and kind != "file":
            table["kind"] = kind
        elif kind == "file" or not Path(kind).suffix:
            raise click.BadParameter(f"'{kind}': choose perfect, hold, route, noisy or a "
                                     "forecast file",
                                     param_hint="--forecast")
        else:
            table.update(kind="file", file=kind)
    if error is not None:
        table["speed_error" if table.get("kind") == "route" else "error"] = error
    return table or None


def _fmu_plant(plant_fmu, fmu_map, run_config):
    """The FMU plant of --plant-fmu (None without it)."""
    from truckcool.errors import InputError

    if plant_fmu is None:
        if fmu_map is not None:
            raise InputError("--fmu-map needs --plant-fmu FILE")
        return None
    from truckcool.export.plant_fmu import FMUPlant

    return FMUPlant(plant_fmu, fmu_map, circuit=run_config.params.circuit)


@click.command(short_help="One controller over one cycle at one ambient.")
@click.option("--cycle", default="selv-like", show_default=True,
              help="Named cycle (selv-like, vecto-long-haul, vecto-regional-delivery, "
                   "vecto-urban-delivery) or a cycle file.")
@click.option("--ambient", "ambient_c", type=float, default=40.0, show_default=True,
              help="Ambient temperature, degC (constant; --weather or a t_amb_c column of the "
                   "cycle file vary it over the run instead).")
@click.option("--controller", type=click.Choice(CONTROLLER_KINDS), default="nmpc",
              show_default=True, help="Rule-based (Table 10), PI (Table 11), NMPC "
              "(Eqs. 35-36; its solver is compiled on first use, ~20 s, then cached) or the "
              "whole-cycle optimum (see 'truckcool optimum').")
@click.option("--config", "config", type=click.Path(dir_okay=False, path_type=Path),
              help="Run configuration TOML ([circuit], [actuators], [controller_circuit], "
                   "[nmpc], [simulation], [estimator]).")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder [default: out/<cycle>-<ambient>C-<controller>].")
@click.option("--duration", "duration_s", type=float,
              help="Simulate only the first seconds of the cycle.")
@cycles_dir_option
@click.option("--json", "as_json", is_flag=True, help="Print the summary JSON on stdout.")
@click.option("--estimator", type=click.Choice(ESTIMATOR_KINDS), default="none",
              show_default=True, help="State estimator between plant and controller: none (all "
              "five states measured, as in the paper) or ekf (extended Kalman filter on the "
              "coolant sensors T_cl1, T_cl2).")
@click.option("--sensor-noise", "sensor_noise_k", type=float,
              help="White noise standard deviation of the estimator's sensors, K [default 0.3].")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the sensor noise and of the forecast errors.")
@click.option("--forecast", "forecast_kind", metavar="perfect|hold|route|noisy|FILE",
              help="What the NMPC is told about the next 120 s: perfect (the paper's), hold "
                   "(current values held), route (route known, traffic not: loads from the "
                   "vehicle model), noisy (errors growing with lead time) or a forecast "
                   "file (CSV/Parquet: t_s, lead_s and the disturbance columns) [default: the "
                   "config's [forecast], else perfect].")
@click.option("--forecast-error", type=float,
              help="noisy: 1-sigma relative error at 120 s ahead (0.3 = 30 %; ambient 10 K x "
                   "this) [default 0.3]; route: the speed error [default 0.1].")
@overwrite_option
@no_html_option
@force_option
@dialect_options
@cycle_map_option
@weather_option
@click.option("--csv", "as_csv", is_flag=True,
              help="Also write the time series as timeseries.csv (beside the Parquet file).")
@click.option("--disturbances", "disturbances", type=click.Path(dir_okay=False, path_type=Path),
              help="Run on a logged heat-load series instead of a cycle: a Parquet/CSV file with "
                   "the columns 'truckcool disturbances' writes (t_s, q_loss_m_w, q_loss_aux_w, "
                   "v_kmh, mdot_oil_kg_s[, t_amb_c, s_m]).")
@click.option("--plant-fmu", type=click.Path(dir_okay=False, path_type=Path),
              help="Run the loop on this FMI 2.0 co-simulation FMU instead of truckcool's "
                   "plant (inputs: the 5 disturbances, n_fan_rpm, n_pump_rpm; outputs: the 5 "
                   "states).")
@click.option("--fmu-map", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML map of the plant FMU's variable names ([inputs], [outputs], "
                   "[initial_state]; see truckcool.export.plant_fmu).")
def simulate(cycle, ambient_c, controller, config, out, duration_s, cycles_dir, as_json,
             estimator, sensor_noise_k, seed, forecast_kind, forecast_error, overwrite, no_html,
             force, sep, decimal, encoding, maps, weather, as_csv, disturbances, plant_fmu=None,
             fmu_map=None):
    """Run one controller over one cycle at one ambient temperature.

    The default --out is out/<cycle>-<ambient>C-<controller>, with a short hash of the
    configuration appended when the run differs from the default one (see run.json). A folder
    made with another configuration is refused unless --overwrite. The ambient varies over the
    run with --weather FILE or a t_amb_c column in the cycle file (either instead of
    --ambient); --disturbances FILE runs on logged disturbances instead of a cycle.
    """
    dialect, mapping = reading(sep, decimal, encoding, maps)
    own_ambient = disturbances is None and _has_ambient_column(cycle, dialect, mapping)
    if not given("ambient_c") and (weather is not None or disturbances is not None
                                   or own_ambient):
        ambient_c = None  # the file's ambient (the default applies to a constant one only)
    elif weather is not None:
        raise InputError("give --ambient (constant) or --weather (varying), not both")
    elif own_ambient:
        raise InputError("the cycle file has its own t_amb_c column: drop --ambient",
                         path=cycle)
    if disturbances is not None:
        if weather is not None or maps or given("cycle"):
            raise InputError("--cycle, --weather and --map apply to cycles, not to "
                             "--disturbances (a logged run has its own)")
        cycle = str(disturbances)
    name = Path(cycle).stem if (os.sep in cycle or disturbances is not None
                                or cycle.endswith((".vdri", ".csv"))) else cycle
    run_config = with_forecast(load_run_config(config),
                               _forecast_table(forecast_kind, forecast_error))
    out, record = prepare_simulate(cycle, name, ambient_c, controller, run_config, out,
                                   overwrite, cycles_dir=cycles_dir, duration_s=duration_s,
                                   estimator=estimator, sensor_noise_k=sensor_noise_k,
                                   seed=seed, disturbances=disturbances, weather=weather,
                                   dialect=dialect, mapping=mapping)
    progress = Progress(TextColumn("[bold]simulating"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                        TimeRemainingColumn(), transient=True, console=Console(stderr=True),
                        disable=not sys.stderr.isatty())
    with progress:
        task = progress.add_task("run", total=None)

        def report(done, total):
            progress.update(task, completed=done, total=total)

        plant = _fmu_plant(plant_fmu, fmu_map, run_config)
        try:
            with _compile_notice(controller):
                case = run_case(cycle, ambient_c, controller, cycles_dir=cycles_dir,
                                config=run_config, duration_s=duration_s, keep_timeseries=True,
                                progress=report, estimator=estimator,
                                sensor_noise_k=sensor_noise_k, seed=seed,
                                allow_implausible=force, dialect=dialect, mapping=mapping,
                                weather=weather, disturbances=disturbances, plant=plant)
        finally:
            if plant is not None:
                plant.close()
    out.mkdir(parents=True, exist_ok=True)
    summary = {**case.summary, "provenance": RUN_JSON}
    written = ["timeseries.parquet", "summary.json", "t_cl1.png", "actuators.png",
               "cooling_power.png"]
    _write_atomic(out / "timeseries.parquet", lambda p: case.timeseries.to_parquet(p, index=False))
    if as_csv:
        _write_atomic(out / "timeseries.csv",
                      lambda p: case.timeseries.to_csv(p, index=False, float_format="%.10g"))
        written.append("timeseries.csv")
    case.result.plot(out, config=run_config)
    if case.estimator is not None and hasattr(case.estimator, "to_pandas"):
        frame = case.estimator.to_pandas()
        _write_atomic(out / "estimates.parquet", lambda p: frame.to_parquet(p, index=False))
        written.append("estimates.parquet")
    # strict JSON: an undefined figure (e_CS of a run without distance) is null, not NaN
    text = json_text(summary)
    finish_simulate(out, record, written + ([] if no_html else ["report.html"]))
    _write_atomic(out / "summary.json", lambda p: Path(p).write_text(text))
    write_html(out, not no_html)
    if as_json:
        click.echo(text)
    else:
        amb = case.timeseries["t_amb_c"]
        _print_summary(summary, out, written + ([] if no_html else ["report.html"]),
                       ambient_varies=bool(amb.max() > amb.min()))
