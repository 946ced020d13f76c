"""``truckcool report DIR``: the self-contained HTML report of an output folder."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("report", short_help="Write the HTML report of an output folder.")
@click.argument("out", type=click.Path(file_okay=False, exists=True, path_type=Path))
def report(out: Path) -> None:
    """Write OUT/report.html for the output folder of simulate, compare, study or identify.

    One file that opens offline (plotly.js embedded): the summary beside the paper's values,
    interactive time series of every controller, energy bars, and the run's provenance.
    """
    from truckcool.report.html import build_html_report

    click.echo(f"wrote {build_html_report(out)}")
