"""``truckcool simulate``: one closed-loop run, files and a summary out."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from truckcool.cli.options import force_option
from truckcool.cli.outputs import (
    finish_simulate,
    no_html_option,
    overwrite_option,
    prepare_simulate,
    write_html,
)
from truckcool.estimation import ESTIMATOR_KINDS
from truckcool.fileio import atomic_path, json_text
from truckcool.provenance import RUN_JSON
from truckcool.simulation import CONTROLLER_KINDS, load_run_config, run_case
from truckcool.simulation.cases import with_forecast


def _write_atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp:
        write(tmp)


def _print_summary(summary: dict, out: Path, html: bool = True) -> None:
    console = Console(stderr=False)
    table = Table(title=f"{summary['cycle']} at {summary['ambient_c']:g} \N{DEGREE SIGN}C, "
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
                                            f"{summary[f'{key}_max_c']:.2f} degC"))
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
            late = summary[f"est_max_err_{key}"]
            rows.append((f"{label} estimate error: RMSE over the run / max after "
                         f"{summary['est_settle_time_s']:g} s",
                         f"{summary[f'est_rmse_{key}']:.3f} / "
                         + (f"{late:.3f} K" if late is not None else "- (run too short)")))
    rows.append(("wall time", f"{summary['wall_s']:.2f} s"))
    for r in rows:
        table.add_row(*r)
    console.print(table)
    console.print(f"wrote {out}/timeseries.parquet, summary.json, run.json, t_cl1.png, "
                  f"actuators.png, cooling_power.png"
                  + (", estimates.parquet" if summary.get("estimator") else "")
                  + (", report.html" if html else ""))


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


@click.command()
@click.option("--cycle", default="selv-like", show_default=True,
              help="Named cycle (selv-like, vecto-long-haul, vecto-regional-delivery, "
                   "vecto-urban-delivery) or a cycle file.")
@click.option("--ambient", "ambient_c", type=float, default=40.0, show_default=True,
              help="Ambient temperature, degC.")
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
@click.option("--cycles-dir", type=click.Path(file_okay=False, path_type=Path),
              envvar="TRUCKCOOL_CYCLES_DIR", help="Folder of the VECTO .vdri files "
              "[env TRUCKCOOL_CYCLES_DIR].")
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
def simulate(cycle, ambient_c, controller, config, out, duration_s, cycles_dir, as_json,
             estimator, sensor_noise_k, seed, forecast_kind, forecast_error, overwrite, no_html,
             force):
    """Run one controller over one cycle at one ambient temperature.

    The default --out is out/<cycle>-<ambient>C-<controller>, with a short hash of the
    configuration appended when the run differs from the default one (see run.json). A folder
    made with another configuration is refused unless --overwrite.
    """
    name = Path(cycle).stem if os.sep in cycle or cycle.endswith((".vdri", ".csv")) else cycle
    run_config = with_forecast(load_run_config(config),
                               _forecast_table(forecast_kind, forecast_error))
    out, record = prepare_simulate(cycle, name, ambient_c, controller, run_config, out,
                                   overwrite, cycles_dir=cycles_dir, duration_s=duration_s,
                                   estimator=estimator, sensor_noise_k=sensor_noise_k,
                                   seed=seed)
    progress = Progress(TextColumn("[bold]simulating"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                        TimeRemainingColumn(), transient=True, console=Console(stderr=True),
                        disable=not sys.stderr.isatty())
    with progress:
        task = progress.add_task("run", total=None)

        def report(done, total):
            progress.update(task, completed=done, total=total)

        case = run_case(cycle, ambient_c, controller, cycles_dir=cycles_dir, config=run_config,
                        duration_s=duration_s, keep_timeseries=True, progress=report,
                        estimator=estimator, sensor_noise_k=sensor_noise_k, seed=seed,
                        allow_implausible=force)
    out.mkdir(parents=True, exist_ok=True)
    summary = {**case.summary, "provenance": RUN_JSON}
    written = ["timeseries.parquet", "summary.json", "t_cl1.png", "actuators.png",
               "cooling_power.png"]
    _write_atomic(out / "timeseries.parquet", lambda p: case.timeseries.to_parquet(p, index=False))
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
        _print_summary(summary, out, html=not no_html)
