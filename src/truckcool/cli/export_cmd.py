"""``truckcool export nmpc``: the NMPC as a C99 source package, optionally an FMI 2.0 FMU.

The controller is the one ``truckcool simulate --controller nmpc`` runs with the same run
configuration ([nmpc], [actuators], [controller_circuit]): its settings are exported with the
code as ``tc_nmpc_default_settings``.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import click

from truckcool.errors import InputError


@click.group("export")
def export_group() -> None:
    """Take a controller out of Python (C source, FMU)."""


@export_group.command("nmpc", short_help="The NMPC step as C99 sources (and an FMU).")
@click.option("--config", "config", type=click.Path(dir_okay=False, path_type=Path),
              help="Run configuration TOML ([nmpc], [actuators], [controller_circuit]).")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("nmpc-c"), show_default=True, help="Folder of the C package.")
@click.option("--fmu", "fmu", is_flag=True,
              help="Also build the FMI 2.0 co-simulation FMU <out>/truckcool_nmpc.fmu.")
@click.option("--no-build", is_flag=True, help="Write the sources only (no make).")
def export_nmpc_command(config, out, fmu, no_build) -> None:
    """Write the NMPC step as C99 sources with Makefile and test harness; build them."""
    from truckcool.control.nmpc import NMPCProblem
    from truckcool.export.nmpc_c import BuildError, build, export_nmpc
    from truckcool.simulation import load_run_config

    if fmu and no_build:
        raise InputError("--fmu needs the build: drop --no-build")
    run_config = load_run_config(config)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder; choose another path")
    problem = NMPCProblem(run_config.nmpc, run_config.controller_params)
    info = export_nmpc(out, problem)
    click.echo(f"sources: {out}")
    if no_build:
        return
    try:
        build(out)
    except BuildError as err:
        raise click.ClickException(str(err)) from err
    click.echo(f"built: {out / 'libtc_nmpc.a'}, {out / 'libtc_nmpc.so'}, {out / 'tc_nmpc_test'}")
    lib = ctypes.CDLL(str((out / "libtc_nmpc.so").resolve()))
    lib.tc_nmpc_workspace_size.restype = ctypes.c_size_t
    click.echo(f"workspace: {lib.tc_nmpc_workspace_size()} bytes (tc_nmpc_workspace, no heap)")
    if fmu:
        from truckcool.export.fmu import build_nmpc_fmu

        try:
            click.echo(f"fmu: {build_nmpc_fmu(info)}")
        except BuildError as err:
            raise click.ClickException(str(err)) from err


@export_group.command("plant", short_help="truckcool's plant as an FMI 2.0 co-simulation FMU.")
@click.option("--config", "config", type=click.Path(dir_okay=False, path_type=Path),
              help="Run configuration TOML ([circuit]: the plant's parameters; [simulation] "
                   "initial_state_c: the default initial state).")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("plant-fmu"), show_default=True, help="Build folder.")
def export_plant_command(config, out) -> None:
    """Build truckcool's plant as an FMI 2.0 co-simulation FMU (<out>/truckcool_plant.fmu)."""
    from truckcool.export.nmpc_c import BuildError
    from truckcool.export.plant_fmu import build_plant_fmu
    from truckcool.simulation import load_run_config

    run_config = load_run_config(config)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder; choose another path")
    try:
        fmu = build_plant_fmu(out, run_config.params, run_config.simulation.initial_state_c)
    except BuildError as err:
        raise click.ClickException(str(err)) from err
    click.echo(f"fmu: {fmu}")
