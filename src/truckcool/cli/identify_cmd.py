"""``truckcool identify``: fit the Table 4 parameters to a test-bench campaign and validate.

    truckcool identify --data bench.csv --out results/          # a user's measurement file
    truckcool identify --data log.csv --map "Coolant T=t_cl1_c" --out results/
    truckcool identify --synthetic --seed 3 --out results/      # the virtual test bench

Writes ``parameters.json``, ``metrics.json``, ``validation.png``, ``validation.csv``,
``params.toml`` (loadable with ``truckcool.params.load_params``), ``run.json`` and
``report.html`` into ``--out``, each atomically; with ``--synthetic`` also ``campaign.csv``, the
virtual bench's measurements in the campaign format (the file the fit read back: rerun it, or
edit it, with ``--data``). A folder made from other data or settings is refused unless
``--overwrite``. Tables go to stdout (``--json``: a JSON summary instead); progress to stderr.
"""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from truckcool.cli.options import dialect_options
from truckcool.cli.outputs import (
    identify_identity,
    no_html_option,
    overwrite_option,
    prepare_identify,
    write_html,
)
from truckcool.errors import InputError
from truckcool.provenance import write_run_json
from truckcool.tabular import Dialect


@click.command("identify", short_help="Fit the circuit parameters to bench data.")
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
@overwrite_option
@no_html_option
@dialect_options
def identify(data, synthetic, seed, hours, noise_free, maps, map_file, split_min,
             estimate_offsets, out_dir, as_json, overwrite, no_html, sep, decimal,
             encoding) -> None:
    """Identify the MT-circuit parameters from bench data and validate on held-out data."""
    from truckcool.fileio import json_text
    from truckcool.identification import (
        identify_and_validate,
        load_mapping,
        parse_mapping,
        read_campaign,
        write_outputs,
    )
    from truckcool.identification.estimation import FitSettings
    from truckcool.identification.pipeline import identify_synthetic, split_index

    if bool(data) == bool(synthetic):
        raise InputError("give exactly one of --data FILE or --synthetic")
    if synthetic and (maps or map_file):
        raise InputError("--map/--map-file apply to --data files only")
    if not hours > 0:
        raise InputError(f"--hours must be > 0, got {hours}")
    mapping = {}
    if map_file:
        mapping.update(load_mapping(map_file))
    if maps:
        mapping.update(parse_mapping(list(maps)))
    fit_settings = FitSettings(estimate_offsets=estimate_offsets)
    record = prepare_identify(out_dir, identify_identity(
        data=data, synthetic=synthetic, seed=seed, hours=hours, noise_free=noise_free,
        mapping=mapping, split_min=split_min, fit_settings=fit_settings), overwrite)
    console = Console(stderr=True)
    if not synthetic:
        campaign = read_campaign(data, mapping, dialect=Dialect.from_options(sep, decimal,
                                                                              encoding))
        split = 280.0 if split_min is None else split_min
        split_index(campaign, split)  # refuse a bad split before any work starts
    with Progress(TextColumn("[bold]fit[/] eval"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("best cost {task.fields[cost]:.4g} K^2"), TimeElapsedColumn(),
                  console=console, transient=as_json) as bar:
        task = bar.add_task("fit", total=fit_settings.max_nfev + 2, cost=float("nan"))

        def progress(k, cost):
            bar.update(task, completed=k,
                       cost=min(cost, bar.tasks[0].fields["cost"]) if k > 1 else cost)

        if synthetic:
            report = identify_synthetic(out_dir, seed=seed, hours=hours, noise_free=noise_free,
                                        split_min=split_min, settings=fit_settings,
                                        progress=progress)
        else:
            report = identify_and_validate(campaign, split_min=split, settings=fit_settings,
                                           progress=progress)
        bar.update(task, total=bar.tasks[0].completed)
    files = write_outputs(report, out_dir)
    files["run"] = write_run_json(out_dir, record)
    html = write_html(out_dir, not no_html)
    if html:
        files["report"] = html

    if as_json:
        click.echo(json_text({"files": {k: str(v) for k, v in files.items()},
                               "metrics": report.metrics_json(),
                               "parameters": {e.name: e.final for e in report.fit.estimates},
                               "fit": {"nfev": report.fit.nfev, "cost": report.fit.cost,
                                       "message": report.fit.message,
                                       "wall_s": report.fit.wall_s}}))
        return
    out = Console(width=max(Console().width, 140))  # stdout; wide enough for the reasons
    out.print(_parameter_table(report))
    out.print("identifiable: the data fix the parameter to within +-10 % (95 % interval). A "
              "fit can match the temperatures (R2 0.99) while single parameters are not fixed: "
              "one compensates another (correlated) or barely acts on the measured "
              "temperatures (flat). Intervals of positive parameters are on the log scale.",
              soft_wrap=False)
    out.print(_metrics_table(report))
    out.print(f"fit: {report.fit.nfev} evaluations, {report.fit.wall_s:.1f} s, "
              f"{report.fit.message}")
    if synthetic:
        files = {"campaign": out_dir / "campaign.csv", **files}
    for name, path in files.items():
        out.print(f"wrote {path}" + ("  (the virtual bench's measurements; reuse with --data)"
                                     if name == "campaign" else ""))


def _long_name(name: str) -> str:
    from truckcool.params import CircuitParams

    info = CircuitParams.model_fields.get(name)
    if info is None:  # a sensor offset
        return f"offset of the {name.removeprefix('offset_').removesuffix('_k')} sensor"
    return (info.description or name).split(" (")[0].rstrip(".")


def _why(e) -> str:
    """The verdict's reason in a few words: ``correlated: |r| 0.995 with b1_phx``."""
    kind = e.reason.split(":")[0] if not e.identifiable else "within +-10 %"
    partner = e.reason.split("max |r| ")[-1].rstrip(")").split(" (")
    if len(partner) != 2:
        return kind
    return f"{kind}: |r| {partner[0]} with {partner[1]}"


def _parameter_table(report) -> Table:
    t = Table(title="Table 4 parameters")
    for col in ("parameter", "meaning", "unit", "initial", "final", "95 % interval",
                "identifiable", "why"):
        t.add_column(col, overflow="fold")
    for e in report.fit.estimates:
        t.add_row(e.name, _long_name(e.name), e.unit, f"{e.initial:.5g}", f"{e.final:.5g}",
                  f"{e.ci95[0]:.4g} .. {e.ci95[1]:.4g}", "yes" if e.identifiable else "no",
                  _why(e))
    return t


def _metrics_table(report) -> Table:
    from truckcool.report.paper import VALIDATION_TABLE

    ref = [VALIDATION_TABLE[k] for k in ("t_cl1", "t_m", "t_oil")]
    t = Table(title=f"validation metrics (paper Table 5: R2 "
                    f"{'/'.join(f'{r.r2:.2f}' for r in ref)}, NRMSE "
                    f"{'/'.join(f'{r.nrmse_pct:.2f}' for r in ref)} %)")
    for col in ("signal", "window", "R2", "RMSE / K", "NRMSE / %"):
        t.add_column(col)
    for sig, windows in report.metrics_json().items():
        for w, m in windows.items():
            t.add_row(sig, w, f"{m['r2']:.3f}", f"{m['rmse_k']:.2f}", f"{m['nrmse_pct']:.2f}")
    return t
