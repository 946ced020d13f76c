"""Reusable click options shared by several subcommands."""

from __future__ import annotations

from pathlib import Path

import click

from truckcool.cycles.library import CYCLES_DIR_ENV


def cycles_dir_option(f):
    """``--cycles-dir DIR``: the folder of the VECTO cycle files (else $TRUCKCOOL_CYCLES_DIR).

    The value arrives as ``cycles_dir`` (a :class:`~pathlib.Path` or ``None``); a missing folder
    is reported by :func:`truckcool.cycles.load_cycle` as a one-line error.

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the option added.
    """
    return click.option(
        "--cycles-dir", "cycles_dir", type=click.Path(path_type=Path, file_okay=False),
        default=None,
        help=f"Folder of the VECTO .vdri cycle files (default: ${CYCLES_DIR_ENV}).")(f)


def force_option(f):
    """``--force``: simulate a cycle whose speeds look implausible (e.g. m/s under a km/h header).

    The value arrives as ``force`` (bool) and is passed on as ``allow_implausible`` (see
    :func:`truckcool.cycles.readers.check_plausible`); hard limits (speeds above 150 km/h,
    grades beyond +-30 %, ambient outside -40..60 degC) hold regardless.

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the option added.
    """
    return click.option(
        "--force", "force", is_flag=True,
        help="Run a cycle the plausibility checks warn about (speeds that look like m/s); "
             "hard limits still apply.")(f)
