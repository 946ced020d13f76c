"""``truckcool params``: every setting of a run with its value, unit and source."""

from __future__ import annotations

import sys
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table


@click.command("params", short_help="List every setting of a run.")
@click.option("--config", type=click.Path(dir_okay=False, path_type=Path),
              help="Show the values of this run configuration instead of the defaults.")
@click.option("--toml", "as_toml", is_flag=True,
              help="Print a complete, loadable run configuration (every table, units and "
                   "sources as comments) instead of the table.")
@click.option("--section", "sections", multiple=True, metavar="NAME",
              help="Only these tables (circuit, actuators, nmpc, pi, ...); repeatable.")
def params_command(config, as_toml, sections):
    """List every setting of a run (value, unit, source, meaning), table by table.

    On a terminal it prints one table per section; piped (``| grep``, ``> file``) one
    tab-separated line per setting: section, name, value, unit, source, meaning.
    """
    from truckcool.errors import InputError
    from truckcool.simulation.config import SECTIONS, load_run_config, run_config_toml

    cfg = load_run_config(config)
    bad = [s for s in sections if s not in SECTIONS]
    if bad:
        raise InputError(f"--section {bad[0]!r}: valid sections: {', '.join(SECTIONS)}")
    if as_toml:
        click.echo(run_config_toml(cfg, header="truckcool run configuration (load with "
                                                "--config); every key is optional"), nl=False)
        return
    rows = []
    for name in SECTIONS:
        if sections and name not in sections:
            continue
        rows += [(name, *r) for r in _rows(getattr(cfg, name))]
    if not sys.stdout.isatty():
        click.echo("section\tname\tvalue\tunit\tsource\tmeaning")
        for r in rows:
            click.echo("\t".join(r))
        return
    console = Console()
    for name in dict.fromkeys(r[0] for r in rows):
        table = Table(title=f"[{name}]  {SECTIONS[name].doc}", show_lines=False)
        for col in ("name", "value", "unit", "source", "meaning"):
            table.add_column(col, overflow="fold")
        for r in rows:
            if r[0] == name:
                table.add_row(*r[1:])
        console.print(table)


def _rows(obj, prefix: str = "") -> list[tuple[str, ...]]:
    from truckcool.params import ParamsBase

    out = []
    for name, info in type(obj).model_fields.items():
        value = getattr(obj, name)
        if isinstance(value, ParamsBase):
            out += _rows(value, f"{prefix}{name}.")
            continue
        extra = info.json_schema_extra or {}
        out.append((f"{prefix}{name}", repr(value), str(extra.get("unit", "")),
                    str(extra.get("source", "")), " ".join((info.description or "").split())))
    return out
