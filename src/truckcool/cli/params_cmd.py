"""``truckcool params``: every model parameter with its value, unit and source."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from truckcool.params import ActuatorParams, CircuitParams, Params, load_params, params_to_toml


@click.command("params")
@click.option("--config", type=click.Path(dir_okay=False, path_type=Path),
              help="Show the values of this parameter TOML instead of the defaults.")
@click.option("--toml", "as_toml", is_flag=True,
              help="Print a complete, loadable parameter TOML instead of the table.")
def params_command(config, as_toml):
    """List the circuit and actuator parameters (value, unit, source, meaning)."""
    params = load_params(config) if config else Params()
    if as_toml:
        click.echo(params_to_toml(params, header="truckcool parameters (load with --config)"),
                   nl=False)
        return
    console = Console()
    for section, model in (("circuit", CircuitParams), ("actuators", ActuatorParams)):
        table = Table(title=f"[{section}]", show_lines=False)
        for col in ("name", "value", "unit", "source", "meaning"):
            table.add_column(col, overflow="fold")
        values = getattr(params, section)
        for row in model.describe():
            table.add_row(row["name"], f"{getattr(values, row['name'])!r}", row["unit"],
                          row["source"], row["doc"])
        console.print(table)
