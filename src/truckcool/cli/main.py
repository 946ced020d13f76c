"""The ``truckcool`` command: one group, a module per subcommand family.

Every :class:`~truckcool.errors.InputError` raised below a command, and every usage error
(an unknown option, a value click cannot convert), is printed as a one-line ``error: ...`` on
stderr with exit status 2 and no traceback.
"""

from __future__ import annotations

import sys

import click

from truckcool.errors import InputError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="truckcool")
def cli() -> None:
    """truckcool: predictive thermal management of a fuel-cell truck's MT cooling circuit."""


def _register() -> None:
    # Each subcommand family lives in its own module and is added here.
    from truckcool.cli import cycles_cmd

    cycles_cmd.register(cli)
    from truckcool.cli import params_cmd, simulate_cmd

    cli.add_command(simulate_cmd.simulate)
    cli.add_command(params_cmd.params_command)
    from truckcool.cli import study_cmd

    study_cmd.register(cli)
    from truckcool.cli import identify_cmd

    cli.add_command(identify_cmd.identify)
    from truckcool.cli import cache_cmd

    cli.add_command(cache_cmd.cache_command)
    from truckcool.cli import report_cmd

    cli.add_command(report_cmd.report)
    from truckcool.cli import export_cmd

    cli.add_command(export_cmd.export_group)
    from truckcool.cli import optimum_cmd

    cli.add_command(optimum_cmd.optimum)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after ``truckcool`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for bad input or usage, 130 when aborted, else the command's status.
    """
    _register()
    from truckcool.provenance import set_command_line

    set_command_line(sys.argv if argv is None else ["truckcool", *argv])
    try:
        cli.main(args=argv, prog_name="truckcool", standalone_mode=False)
    except InputError as err:
        click.echo(f"error: {err}", err=True)
        return 2
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.UsageError as err:  # a bad option or argument: one line too, status 2
        where = f" (see '{err.ctx.command_path} -h')" if err.ctx is not None else ""
        click.echo(f"error: {' '.join(err.format_message().split())}{where}", err=True)
        return 2
    except click.ClickException as err:
        err.show()
        return err.exit_code
    except click.exceptions.Exit as err:
        return err.exit_code
    return 0


def run() -> None:
    """Console-script wrapper: exit with :func:`main`'s status."""
    sys.exit(main())


if __name__ == "__main__":
    run()
