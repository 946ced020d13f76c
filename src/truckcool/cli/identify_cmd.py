"""``truckcool identify``: fit the Table 4 parameters to a test-bench campaign and validate.

    truckcool identify --data bench.csv --out results/          # a user's measurement file
    truckcool identify --data log.csv --map "Coolant T=t_cl1_c" --out results/
    truckcool identify --synthetic --seed 3 --out results/      # the virtual test bench

Writes ``parameters.json``, ``metrics.json``, ``validation.png`` and ``params.toml`` (loadable
with ``truckcool.params.load_params``) into ``--out``, each atomically; with ``--synthetic``
also the generated ``campaign.csv``. ``--json`` prints a summary as JSON on stdout; progress
and tables go to stderr.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from truckcool.errors import InputError


@click.command("identify")
@click.option("--data", type=click.Path(dir_okay=False, path_type=Path),
              help="Campaign file (CSV or Parquet) in the documented format.")
@click.option("--synthetic", is_flag=True, help="Use the virtual test bench instead of a file.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the virtual bench (loads and sensor noise).")
@click.option("--hours", type=float, default=6.0, show_default=True,
              help="Length of the virtual campaign, h (its phases scale with it).")
@click.option("--noise-free", is_flag=True, help="Virtual bench with perfect sensors.")
@click.option("--map", "maps", multiple=True, metavar="SOURCE=CANONICAL",
              help="Column mapping, e.g. --map \"Coolant T=t_cl1_c\" (repeatable).")
@click.option("--map-file", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML file with a [columns] table of source = canonical names.")
@click.option("--split-min", type=float, default=None,
              help="End of the identification window, min [default: 280; with --synthetic "
                   "280 x hours / 6].")
@click.option("--estimate-offsets", is_flag=True,
              help="Also estimate a constant offset per sensor (extension; not in the paper).")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output directory.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary on stdout.")
def identify(data, synthetic, seed, hours, noise_free, maps, map_file, split_min,
             estimate_offsets, out_dir, as_json) -> None:
    """Identify the MT-circuit parameters from bench data and validate on held-out data."""
    from truckcool.fileio import json_text
    from truckcool.identification import (
        BenchSettings,
        SensorNoise,
        identify_and_validate,
        load_mapping,
        parse_mapping,
        read_campaign,
        run_bench,
        write_campaign,
        write_outputs,
    )
    from truckcool.identification.estimation import FitSettings
    from truckcool.identification.pipeline import split_index
    from truckcool.params import CircuitParams

    if bool(data) == bool(synthetic):
        raise InputError("give exactly one of --data FILE or --synthetic")
    if synthetic and (maps or map_file):
        raise InputError("--map/--map-file apply to --data files only")
    if not hours > 0:
        raise InputError(f"--hours must be > 0, got {hours}")
    console = Console(stderr=True)
    if synthetic:
        settings = BenchSettings(duration_h=hours)
        noise = SensorNoise.none() if noise_free else SensorNoise()
        with console.status("running the virtual test bench"):
            campaign = run_bench(settings=settings, noise=noise, seed=seed)
        path = write_campaign(campaign, out_dir / "campaign.csv", comment=(
            f"truckcool virtual test bench, seed {seed}, {hours:g} h, sensors {noise}\n"
            "true parameters: CircuitParams() defaults (paper Appendix A)"))
        campaign = read_campaign(path)  # fit exactly what a user would read back
        split = split_min if split_min is not None else settings.split_s / 60.0
        note = f"virtual test bench, seed {seed}, truth = Appendix A"
        truth = CircuitParams()
    else:
        mapping = {}
        if map_file:
            mapping.update(load_mapping(map_file))
        if maps:
            mapping.update(parse_mapping(list(maps)))
        campaign = read_campaign(data, mapping)
        split = 280.0 if split_min is None else split_min
        note = ""
        truth = None

    split_index(campaign, split)  # refuse a bad split before any work starts
    fit_settings = FitSettings(estimate_offsets=estimate_offsets)
    with Progress(TextColumn("[bold]fit[/] eval"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("best cost {task.fields[cost]:.4g} K^2"), TimeElapsedColumn(),
                  console=console, transient=as_json) as bar:
        task = bar.add_task("fit", total=fit_settings.max_nfev + 2, cost=float("nan"))
        report = identify_and_validate(
            campaign, split_min=split, settings=fit_settings, source_note=note, truth=truth,
            progress=lambda k, cost: bar.update(
                task, completed=k, cost=min(cost, bar.tasks[0].fields["cost"]) if k > 1 else cost))
        bar.update(task, total=bar.tasks[0].completed)
    files = write_outputs(report, out_dir)

    if as_json:
        click.echo(json_text({"files": {k: str(v) for k, v in files.items()},
                               "metrics": report.metrics_json(),
                               "parameters": {e.name: e.final for e in report.fit.estimates},
                               "fit": {"nfev": report.fit.nfev, "cost": report.fit.cost,
                                       "message": report.fit.message,
                                       "wall_s": report.fit.wall_s}}))
        return
    console.print(_parameter_table(report))
    console.print(_metrics_table(report))
    console.print(f"fit: {report.fit.nfev} evaluations, {report.fit.wall_s:.1f} s, "
                  f"{report.fit.message}")
    for path in files.values():
        console.print(f"wrote {path}")


def _parameter_table(report) -> Table:
    t = Table(title="Table 4 parameters")
    for col in ("parameter", "initial", "final", "95 % CI", "identifiable"):
        t.add_column(col)
    for e in report.fit.estimates:
        t.add_row(e.name, f"{e.initial:.5g}", f"{e.final:.5g}",
                  f"{e.ci95[0]:.4g} .. {e.ci95[1]:.4g}", "yes" if e.identifiable else "no")
    return t


def _metrics_table(report) -> Table:
    t = Table(title="validation metrics (paper Table 5: R2 0.91/0.93/0.93, NRMSE 6.19/5.75/6.03 %)")
    for col in ("signal", "window", "R2", "RMSE / K", "NRMSE / %"):
        t.add_column(col)
    for sig, windows in report.metrics_json().items():
        for w, m in windows.items():
            t.add_row(sig, w, f"{m['r2']:.3f}", f"{m['rmse_c']:.2f}", f"{m['nrmse_pct']:.2f}")
    return t
