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


def dialect_options(f):
    """``--sep``, ``--decimal``, ``--encoding``: how a CSV input is written (else detected).

    The values arrive as ``sep``, ``decimal``, ``encoding``; :func:`reading` turns them into a
    :class:`truckcool.tabular.Dialect`.

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the options added.
    """
    f = click.option("--encoding", "encoding", metavar="NAME",
                     help="Text encoding of the CSV input (utf-8, cp1252, latin-1) "
                          "[default: detected].")(f)
    f = click.option("--decimal", "decimal", type=click.Choice([".", ","]),
                     help="Decimal mark of the CSV input [default: detected; ',' when the "
                          "separator is ';' and numbers read 1,5].")(f)
    return click.option("--sep", "sep", metavar="SEP",
                        help="Field separator of the CSV input: ',' ';' or '\\t' (tab) "
                             "[default: detected from the header].")(f)


def cycle_map_option(f):
    """``--map "Geschwindigkeit=v_kmh"`` (repeatable): read other column names of a cycle file.

    The value arrives as ``maps`` (a tuple of ``SOURCE=CANONICAL`` strings).

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the option added.
    """
    return click.option("--map", "maps", multiple=True, metavar="SOURCE=CANONICAL",
                        help="Read a cycle-file column under a cycle column name, e.g. --map "
                             "\"Geschwindigkeit=v_kmh\" (repeatable).")(f)


def weather_option(f):
    """``--weather FILE``: the ambient over time or distance (``t_s|s_m, t_amb_c``).

    The value arrives as ``weather`` (a :class:`~pathlib.Path` or ``None``).

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the option added.
    """
    return click.option("--weather", "weather", type=click.Path(dir_okay=False, path_type=Path),
                        help="Weather CSV (t_s or s_m, and t_amb_c), interpolated onto the run: "
                             "a time-varying ambient instead of the constant --ambient.")(f)


def reading(sep=None, decimal=None, encoding=None, maps=()):
    """The :class:`~truckcool.tabular.Dialect` (None: detect) and the cycle-column mapping
    (None: none) of the options above.

    Parameters
    ----------
    sep, decimal, encoding : str, optional
        The values of :func:`dialect_options` (see
        :meth:`truckcool.tabular.Dialect.from_options`); all None: detect.
    maps : sequence of str
        The values of :func:`cycle_map_option`, checked against the cycle columns
        (:func:`truckcool.cycles.readers.check_mapping`).

    Returns
    -------
    tuple of (Dialect or None, dict of str to str or None)
        The dialect and ``{source column: cycle column}``.

    Raises
    ------
    truckcool.errors.InputError
        A bad ``--sep``/``--decimal``/``--encoding`` or ``--map`` value.
    """
    from truckcool.cycles.readers import check_mapping
    from truckcool.tabular import Dialect, parse_mapping

    mapping = parse_mapping(list(maps), "--map", check_mapping) if maps else None
    return Dialect.from_options(sep, decimal, encoding), mapping


def given(param: str = "ambient_c") -> bool:
    """Whether the option ``param`` (its Python name) was given on the command line (or by
    its environment variable), not taken from its default.

    Parameters
    ----------
    param : str
        The option's Python name in the current click context.

    Returns
    -------
    bool
        True when its value came from the command line or the environment.
    """
    from click.core import ParameterSource

    ctx = click.get_current_context()
    return ctx.get_parameter_source(param) in (ParameterSource.COMMANDLINE,
                                               ParameterSource.ENVIRONMENT)
