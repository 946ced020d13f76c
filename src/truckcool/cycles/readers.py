"""Readers of cycle files: VECTO ``.vdri`` (distance or time based) and plain CSV.

VECTO: a header of ``<name>`` fields, e.g. ``<s>,<v>,<grad>,<stop>`` (distance based: m, km/h,
%, s) or ``<t>,<v>,<grad>`` (time based: s, km/h, %); extra VECTO columns are ignored.
Plain CSV: named columns carrying their unit, ``s_m, v_kmh, grade_pct[, stop_s]`` or
``t_s, v_kmh, grade_pct`` (aliases: ``distance_m``, ``time_s``, ``speed_kmh``, ``v_m_s``).

Validation (one-line :class:`~truckcool.errors.InputError` naming file and line): missing
column, text in a number field, NaN, decreasing distance or time, negative distance, time,
speed or stop time, grade beyond +-30 %, a speed above :data:`V_MAX_KMH`, a cycle longer than
:data:`CYCLE_MAX_DISTANCE_M` / :data:`CYCLE_MAX_DURATION_S`, empty file. Plausibility
warnings (:func:`check_plausible`), refused unless ``allow_implausible=True`` (CLI
``--force``): speeds that look like m/s under a km/h header.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from truckcool.cycles.model import Cycle
from truckcool.cycles.table import Table, first_bad, has_column, pick_column, read_table
from truckcool.errors import InputError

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

S_COLS = ("<s>", "s_m", "distance_m")
T_COLS = ("<t>", "t_s", "time_s")
V_COLS = ("<v>", "v_kmh", "speed_kmh")
V_MS_COLS = ("v_m_s", "speed_m_s")
GRADE_COLS = ("<grad>", "grade_pct", "<gradient>")
STOP_COLS = ("<stop>", "stop_s")


def _check(table: Table, mask: np.ndarray, message: str) -> None:
    row = first_bad(mask)
    if row is not None:
        raise InputError(message, path=table.path, line=table.line_of(row))


def _speed(table: Table) -> np.ndarray:
    if has_column(table, V_COLS) and has_column(table, V_MS_COLS):
        pick_column(table, V_COLS + V_MS_COLS, "speed")  # refuses the ambiguous pair
    if has_column(table, V_COLS):
        return pick_column(table, V_COLS, "speed")
    if has_column(table, V_MS_COLS):
        return pick_column(table, V_MS_COLS, "speed") * 3.6
    return pick_column(table, V_COLS + V_MS_COLS, "speed")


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
    t = pick_column(table, T_COLS, "time")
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
    v = _speed(table)
    grade = pick_column(table, GRADE_COLS, "grade") if has_column(table, GRADE_COLS) else None
    if grade is None:
        raise InputError(f"missing column grade (expected one of: {', '.join(GRADE_COLS)}; "
                         f"found: {', '.join(table.header)})", path=table.path,
                         line=table.header_line)
    _check(table, v < 0, "negative speed")
    _check(table, np.abs(grade) > GRADE_LIMIT_PCT,
           f"grade beyond +-{GRADE_LIMIT_PCT:g} % (check the unit: percent expected)")
    if has_column(table, S_COLS):
        s = pick_column(table, S_COLS, "distance")
        _check(table, np.concatenate([[False], np.diff(s) < 0]), "decreasing distance")
        _check(table, s < 0, "negative distance")
        stop = pick_column(table, STOP_COLS, "stop") if has_column(table, STOP_COLS) \
            else np.zeros_like(s)
        _check(table, stop < 0, "negative stop time")
        if len(s) < 2:
            raise InputError("a distance-based cycle needs at least two rows", path=table.path)
        _check(table, s - s[0] > CYCLE_MAX_DISTANCE_M,
               f"cycle longer than {CYCLE_MAX_DISTANCE_M / 1000:g} km (distance in m expected)")
        _check(table, np.cumsum(stop) > CYCLE_MAX_DURATION_S,
               f"stop times add up to more than {CYCLE_MAX_DURATION_S:g} s (stop time in s "
               f"expected)")
        if has_column(table, T_COLS):
            _check_speed_vs_distance(table, s, v, allow_implausible)
        cycle = Cycle(name=name, kind="distance", s_m=s.copy(), v_kmh=v.copy(),
                      grade_pct=grade.copy(), stop_s=stop.copy(), source=str(table.path),
                      lines=table.lines.copy())
    elif has_column(table, T_COLS):
        t = pick_column(table, T_COLS, "time")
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
                      lines=table.lines.copy())
    else:
        raise InputError(f"missing column distance or time (expected one of: "
                         f"{', '.join(S_COLS + T_COLS)}; found: {', '.join(table.header)})",
                         path=table.path, line=table.header_line)
    check_plausible(cycle, allow_implausible=allow_implausible)
    return cycle


def read_cycle_file(path: str | Path, name: str | None = None, *,
                    allow_implausible: bool = False) -> Cycle:
    """Read a ``.vdri`` or ``.csv`` cycle file (format recognised from the header).

    ``allow_implausible`` lets the plausibility warnings pass (:func:`check_plausible`);
    every other problem is a one-line :class:`~truckcool.errors.InputError`.
    """
    return cycle_from_table(read_table(path), name=name, allow_implausible=allow_implausible)
