"""Reusable click options shared by several subcommands."""

from __future__ import annotations

from pathlib import Path

import click

from truckcool.cycles.library import CYCLES_DIR_ENV


def cycles_dir_option(f):
    """``--cycles-dir DIR``: the folder of the VECTO cycle files (else $TRUCKCOOL_CYCLES_DIR).

    The value arrives as ``cycles_dir`` (a :class:`~pathlib.Path` or ``None``); a missing folder
    is reported by :func:`truckcool.cycles.load_cycle` as a one-line error.
    """
    return click.option(
        "--cycles-dir", "cycles_dir", type=click.Path(path_type=Path, file_okay=False),
        default=None,
        help=f"Folder of the VECTO .vdri cycle files (default: ${CYCLES_DIR_ENV}).")(f)
