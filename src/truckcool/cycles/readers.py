"""Readers of cycle files: VECTO ``.vdri`` (distance or time based) and plain CSV.

VECTO: a header of ``<name>`` fields, e.g. ``<s>,<v>,<grad>,<stop>`` (distance based: m, km/h,
%, s) or ``<t>,<v>,<grad>`` (time based: s, km/h, %); extra VECTO columns are ignored.
Plain CSV: named columns carrying their unit, ``s_m, v_kmh, grade_pct[, stop_s]`` or
``t_s, v_kmh, grade_pct``, any unit suffix of :mod:`truckcool.tabular` (``v_m_s``, ``s_km``,
``t_min``; aliases ``distance_m``, ``time_s``, ``speed_kmh``), or ``time``/``timestamp`` of
ISO 8601 date-times; optional ``t_amb_c`` (ambient temperature per row, degC, -40..60) drives
the ambient over the run. Separator, decimal mark and encoding are detected (German Excel:
``;``, ``1,5``, cp1252) or given (:class:`~truckcool.tabular.Dialect`).

Validation (one-line :class:`~truckcool.errors.InputError` naming file and line): missing
columns (all named at once), text in a number field, NaN, decreasing distance or time, negative
distance, time, speed or stop time, an ambient outside -40..60 degC, grade beyond +-30 %, a
speed above :data:`V_MAX_KMH`, a cycle longer than :data:`CYCLE_MAX_DISTANCE_M` /
:data:`CYCLE_MAX_DURATION_S`, empty file. Plausibility warnings (:func:`check_plausible`),
refused unless ``allow_implausible=True`` (CLI ``--force``): speeds that look like m/s under a
km/h header.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from truckcool.cycles.model import Cycle
from truckcool.cycles.table import Table, first_bad, read_table
from truckcool.errors import InputError
from truckcool.params import check_ambient_series
from truckcool.tabular import TIME_COLUMNS, Dialect, missing_message, to_canonical, units_of

GRADE_LIMIT_PCT = 30.0
"""Steepest grade accepted, %: beyond any road a 40 t truck drives (VECTO's own data stay
within about +-12 %)."""

V_MAX_KMH = 150.0
"""Highest speed accepted, km/h (a hard limit). Heavy trucks are governed at 90 km/h in the EU
(Directive 92/6/EEC) and no VECTO cycle asks for more than 90 km/h; the paper truck's peak
drive power (about 470 kW at the wheels) meets its level-road load near 170 km/h, so 150 km/h
is beyond any cycle the drive can follow. Typical causes: speeds in mph, or m/s multiplied
by 3.6 twice (a ``v_m_s`` column holding km/h)."""

MS_SUSPECT_PEAK_KMH = 30.0
"""Peak speed, km/h, below which a long cycle is suspected of m/s under a km/h header."""
MS_SUSPECT_DISTANCE_M = 5000.0
"""A cycle that never exceeds :data:`MS_SUSPECT_PEAK_KMH` over more than
:data:`MS_SUSPECT_DISTANCE_M` is taken for m/s under a km/h header (a warning, refused unless
``allow_implausible``): every truck cycle of that length has road stretches (the slowest
VECTO cycle, Urban Delivery, peaks at 85 km/h and drives at 47 km/h median target), while its
speeds in m/s peak at 23.6. Shorter slow cycles (yard, depot manoeuvres) pass."""

SPEED_DISTANCE_RATIO_MAX = 2.0
"""A file with distance and time columns whose speeds, integrated over the time column, cover
more than this factor more or less than the distance column is refused as a unit mix-up (a
warning, like the m/s check): speeds in m/s give 1/3.6, in km/h under an m/s header 3.6."""

CYCLE_MAX_DISTANCE_M = 5.0e6
"""Longest distance-based cycle accepted, m (5000 km; see :data:`CYCLE_MAX_DURATION_S`)."""
CYCLE_MAX_DURATION_S = 7 * 86400.0
"""Longest cycle accepted: 5000 km (distance based) or a week (time based, and the sum of the
stop times), so that a typo (an extra digit) cannot ask the 1 Hz driver model for billions of
samples; the longest cycle of the paper is 550 km (selv-like)."""

COLUMNS: dict[str, tuple[str, tuple[str, ...], tuple[str, ...]]] = {
    # key: (quantity of truckcool.tabular, VECTO names, name prefixes before the unit suffix)
    "distance": ("s", ("<s>",), ("s", "distance")),
    "time": ("t", ("<t>",), ("t", "time")),
    "speed": ("v", ("<v>",), ("v", "speed")),
    "grade": ("grade", ("<grad>", "<gradient>"), ("grade",)),
    "stop": ("stop", ("<stop>",), ("stop",)),
    "ambient": ("t_amb", (), ("t_amb",)),
}
"""The columns a cycle file may have: VECTO's names (in their VECTO units: m, s, km/h, %) or a
prefix with any unit suffix of the quantity (:mod:`truckcool.tabular`: ``v_kmh``, ``v_m_s``,
``s_km``, ``t_min``, ``t_amb_k``...)."""


def aliases(key: str) -> tuple[str, ...]:
    """Every column name that gives ``key`` (a key of :data:`COLUMNS`).

    Parameters
    ----------
    key : str
        ``distance``, ``time``, ``speed``, ``grade``, ``stop`` or ``ambient``.

    Returns
    -------
    tuple of str
        Its VECTO names (``<v>``), then every prefix with every unit suffix of its quantity
        (``v_kmh``, ``v_m_s``, ``speed_kmh``, ...), in lower case.
    """
    quantity, vecto, prefixes = COLUMNS[key]
    return vecto + tuple(f"{p}_{u}" for p in prefixes for u in units_of(quantity))


def _find(table: Table, key: str) -> str | None:
    """The column giving ``key``, None if none; two are refused (which one is meant?)."""
    wanted = {a.lower() for a in aliases(key)}
    found = [h for h in table.header if h.lower() in wanted]  # in header order
    if len(found) > 1:
        raise InputError(f"columns '{found[0]}' and '{found[1]}' both give {key}; keep one",
                         path=table.path, line=table.header_line)
    return found[0] if found else None


def column(table: Table, key: str) -> np.ndarray | None:
    """Column ``key`` (see :data:`COLUMNS`) in its canonical unit, None if the file has none.

    Parameters
    ----------
    table : Table
        The cycle file read by :func:`truckcool.cycles.table.read_table`.
    key : str
        A key of :data:`COLUMNS` (``speed``, ``grade``, ...).

    Returns
    -------
    numpy.ndarray or None
        The column in the canonical unit of its quantity (m, s, km/h, %, degC; a VECTO-named
        column as it is), or None when no column name is one of :func:`aliases`.

    Raises
    ------
    InputError
        Two columns giving ``key``.
    """
    name = _find(table, key)
    if name is None:
        return None
    quantity, vecto, prefixes = COLUMNS[key]
    values = table.columns[name]
    if name.lower() in vecto:
        return values
    unit = next(u for p in prefixes for u in units_of(quantity)
                if name.lower() == f"{p}_{u}")
    return to_canonical(values, quantity, unit)


def _check_columns(table: Table) -> None:
    """Every missing column named in one message."""
    missing = [f"{key} (expected one of: {', '.join(aliases(key))})"
               for key in ("speed", "grade") if _find(table, key) is None]
    if _find(table, "distance") is None and _find(table, "time") is None:
        missing.append(f"distance or time (expected one of: "
                       f"{', '.join(aliases('distance') + aliases('time'))})")
    if missing:
        raise InputError(missing_message(missing, table.header) + table.hint, path=table.path,
                         line=table.header_line)


def _check(table: Table, mask: np.ndarray, message: str) -> None:
    row = first_bad(mask)
    if row is not None:
        raise InputError(message, path=table.path, line=table.line_of(row))


def _implausible(message: str, allow_implausible: bool, **where) -> None:
    if not allow_implausible:
        raise InputError(f"{message}; if the cycle really is like this, pass --force "
                         f"(Python: allow_implausible=True)", **where)


def check_plausible(cycle: Cycle, *, allow_implausible: bool = False) -> None:
    """Refuse a cycle whose speeds no heavy truck drives, before any simulation.

    Parameters
    ----------
    cycle : Cycle
        A read (or generated) cycle.
    allow_implausible : bool
        Let the warnings pass (speeds that look like m/s); the hard limit
        :data:`V_MAX_KMH` always holds.

    Raises
    ------
    InputError
        One line naming the file and the line of the first offending row.
    """
    row = first_bad(cycle.v_kmh > V_MAX_KMH)
    if row is not None:
        raise InputError(f"speed {cycle.v_kmh[row]:g} km/h is above {V_MAX_KMH:g} km/h, beyond "
                         f"what a heavy truck's drive can reach; speeds in mph, or m/s x 3.6 "
                         f"twice?", **cycle.where(row))
    peak = int(np.argmax(cycle.v_kmh))
    if cycle.v_kmh[peak] < MS_SUSPECT_PEAK_KMH and cycle.distance_m > MS_SUSPECT_DISTANCE_M:
        _implausible(f"speeds look like m/s, not km/h: the peak is {cycle.v_kmh[peak]:g} km/h "
                     f"over {cycle.distance_m / 1000:.3g} km (a truck cycle this long peaks "
                     f"above {MS_SUSPECT_PEAK_KMH:g} km/h); multiply by 3.6 or name the column "
                     f"v_m_s", allow_implausible, **cycle.where(peak))


def _check_speed_vs_distance(table: Table, s: np.ndarray, v_kmh: np.ndarray,
                             allow_implausible: bool) -> None:
    """Both a distance and a time column: the speeds must cover the distance in that time."""
    t = column(table, "time")
    ds_m = float(s[-1] - s[0])
    ds_speed_m = float(np.sum(np.diff(t) * 0.5 * (v_kmh[1:] + v_kmh[:-1]))) / 3.6
    if ds_m <= 0 or ds_speed_m <= 0:
        return
    ratio = ds_speed_m / ds_m
    if not 1 / SPEED_DISTANCE_RATIO_MAX <= ratio <= SPEED_DISTANCE_RATIO_MAX:
        _implausible(f"the speeds do not fit the distance and time columns: driven over the "
                     f"time column they cover {ds_speed_m / 1000:.4g} km, the distance column "
                     f"{ds_m / 1000:.4g} km (ratio {ratio:.3g}; 0.278 = m/s under a km/h header)",
                     allow_implausible, path=table.path, line=table.header_line)


def cycle_from_table(table: Table, name: str | None = None, *,
                     allow_implausible: bool = False) -> Cycle:
    """Validate a read table and turn it into a :class:`Cycle`.

    ``allow_implausible`` lets the plausibility warnings pass (:func:`check_plausible`).
    """
    name = name or table.path.stem
    _check_columns(table)
    v = column(table, "speed")
    grade = column(table, "grade")
    t_amb = column(table, "ambient")
    if t_amb is not None:
        check_ambient_series(t_amb, what=f"column '{_find(table, 'ambient')}':",
                             path=table.path, line_of=table.line_of)
    _check(table, v < 0, "negative speed")
    _check(table, np.abs(grade) > GRADE_LIMIT_PCT,
           f"grade beyond +-{GRADE_LIMIT_PCT:g} % (check the unit: percent expected)")
    s = column(table, "distance")
    if s is not None:
        _check(table, np.concatenate([[False], np.diff(s) < 0]), "decreasing distance")
        _check(table, s < 0, "negative distance")
        stop = column(table, "stop")
        stop = np.zeros_like(s) if stop is None else stop
        _check(table, stop < 0, "negative stop time")
        if len(s) < 2:
            raise InputError("a distance-based cycle needs at least two rows", path=table.path)
        _check(table, s - s[0] > CYCLE_MAX_DISTANCE_M,
               f"cycle longer than {CYCLE_MAX_DISTANCE_M / 1000:g} km (distance in m expected)")
        _check(table, np.cumsum(stop) > CYCLE_MAX_DURATION_S,
               f"stop times add up to more than {CYCLE_MAX_DURATION_S:g} s (stop time in s "
               f"expected)")
        if _find(table, "time") is not None:
            _check_speed_vs_distance(table, s, v, allow_implausible)
        cycle = Cycle(name=name, kind="distance", s_m=s.copy(), v_kmh=v.copy(),
                      grade_pct=grade.copy(), stop_s=stop.copy(), source=str(table.path),
                      lines=table.lines.copy(), t_amb_c=t_amb)
    else:
        t = column(table, "time")
        _check(table, np.concatenate([[False], np.diff(t) <= 0]),
               "time not increasing (decreasing or repeated time)")
        _check(table, t < 0, "negative time")
        if len(t) < 2:
            raise InputError("a time-based cycle needs at least two rows", path=table.path)
        if np.floor(t[-1]) - np.floor(t[0]) < 1:  # it is resampled at whole seconds
            raise InputError(f"a time-based cycle must span at least one whole second, this "
                             f"one ends at {t[-1]:g} s", path=table.path, line=table.line_of(-1))
        _check(table, t - t[0] > CYCLE_MAX_DURATION_S,
               f"cycle longer than {CYCLE_MAX_DURATION_S:g} s (time in s expected)")
        s = np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (v[1:] + v[:-1]) / 3.6)])
        cycle = Cycle(name=name, kind="time", s_m=s, v_kmh=v.copy(), grade_pct=grade.copy(),
                      stop_s=np.zeros_like(t), t_s=t.copy(), source=str(table.path),
                      lines=table.lines.copy(), t_amb_c=t_amb)
    check_plausible(cycle, allow_implausible=allow_implausible)
    return cycle


def read_cycle_file(path: str | Path, name: str | None = None, *,
                    allow_implausible: bool = False, dialect: Dialect | None = None,
                    mapping: dict[str, str] | None = None) -> Cycle:
    """Read a ``.vdri`` or ``.csv`` cycle file (format recognised from the header).

    ``allow_implausible`` lets the plausibility warnings pass (:func:`check_plausible`);
    ``dialect`` sets separator, decimal mark or encoding (else detected); ``mapping`` reads
    other column names (``{"Geschwindigkeit": "v_kmh"}``, CLI ``--map``). Every other problem
    is a one-line :class:`~truckcool.errors.InputError`.
    """
    if mapping:
        check_mapping(mapping, "--map")
    return cycle_from_table(read_table(path, dialect, mapping), name=name,
                            allow_implausible=allow_implausible)


def check_mapping(mapping: dict[str, str], source: str) -> None:
    """Refuse a ``--map`` target that is not a cycle column (see :data:`COLUMNS`).

    Parameters
    ----------
    mapping : dict of str to str
        ``{source column: target name}``; targets compared case-insensitively with every
        :func:`aliases` name and ``time``/``timestamp`` (ISO date-times).
    source : str
        Where the mapping comes from (the CLI option or file), named in the error.

    Raises
    ------
    InputError
        A target that is no cycle column.
    """
    valid = {a.lower() for key in COLUMNS for a in aliases(key)} | set(TIME_COLUMNS)
    for src, dst in mapping.items():
        if dst.lower() not in valid:
            raise InputError(f"mapping '{src}={dst}': '{dst}' is not a cycle column; use "
                             f"s_m, t_s, v_kmh, v_m_s, grade_pct, stop_s, t_amb_c (any unit "
                             f"suffix of truckcool.tabular) or time (ISO date-times)",
                             path=source)
