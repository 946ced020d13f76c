"""``truckcool cache info|clear``: the compiled-library cache of :mod:`truckcool.codegen`."""

from __future__ import annotations

import click

from truckcool.codegen import CACHE_MAX_MB_ENV, cache_info, clear_cache


@click.group("cache", short_help="The cache of compiled CasADi functions.")
def cache_command() -> None:
    """The cache of compiled CasADi functions ($TRUCKCOOL_CACHE_DIR)."""


@cache_command.command("info", short_help="Directory, libraries, size and limit.")
def info() -> None:
    """Print the cache directory, its libraries, their total size and the size limit."""
    state = cache_info()
    click.echo(f"directory: {state.directory}")
    click.echo(f"libraries: {state.n_libraries}")
    click.echo(f"size: {state.total_bytes / 1e6:.2f} MB")
    click.echo(f"limit: {state.limit_bytes / 1e6:.2f} MB (${CACHE_MAX_MB_ENV})")
    click.echo(f"compiles logged: {state.n_compiles}")


@cache_command.command("clear")
def clear() -> None:
    """Remove every compiled library that no running process is using."""
    removed, kept = clear_cache()
    note = f", kept {kept} in use by running processes" if kept else ""
    click.echo(f"removed {removed} libraries from {cache_info().directory}{note}")
