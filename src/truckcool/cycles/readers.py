"""Readers of cycle files: VECTO ``.vdri`` (distance or time based) and plain CSV.

VECTO: a header of ``<name>`` fields, e.g. ``<s>,<v>,<grad>,<stop>`` (distance based: m, km/h,
%, s) or ``<t>,<v>,<grad>`` (time based: s, km/h, %); extra VECTO columns are ignored.
Plain CSV: named columns carrying their unit, ``s_m, v_kmh, grade_pct[, stop_s]`` or
``t_s, v_kmh, grade_pct`` (aliases: ``distance_m``, ``time_s``, ``speed_kmh``, ``v_m_s``).

Validation (one-line :class:`~truckcool.errors.InputError` naming file and line): missing
column, text in a number field, NaN, decreasing distance or time, negative speed or stop time,
grade beyond +-30 %, empty file.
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
    if has_column(table, V_COLS):
        return pick_column(table, V_COLS, "speed")
    if has_column(table, V_MS_COLS):
        return pick_column(table, V_MS_COLS, "speed") * 3.6
    return pick_column(table, V_COLS + V_MS_COLS, "speed")


def cycle_from_table(table: Table, name: str | None = None) -> Cycle:
    """Validate a read table and turn it into a :class:`Cycle`."""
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
        return Cycle(name=name, kind="distance", s_m=s.copy(), v_kmh=v.copy(),
                     grade_pct=grade.copy(), stop_s=stop.copy(), source=str(table.path),
                     lines=table.lines.copy())
    if has_column(table, T_COLS):
        t = pick_column(table, T_COLS, "time")
        _check(table, np.concatenate([[False], np.diff(t) <= 0]),
               "time not increasing (decreasing or repeated time)")
        if len(t) < 2:
            raise InputError("a time-based cycle needs at least two rows", path=table.path)
        s = np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (v[1:] + v[:-1]) / 3.6)])
        return Cycle(name=name, kind="time", s_m=s, v_kmh=v.copy(), grade_pct=grade.copy(),
                     stop_s=np.zeros_like(t), t_s=t.copy(), source=str(table.path),
                     lines=table.lines.copy())
    raise InputError(f"missing column distance or time (expected one of: "
                     f"{', '.join(S_COLS + T_COLS)}; found: {', '.join(table.header)})",
                     path=table.path, line=table.header_line)


def read_cycle_file(path: str | Path, name: str | None = None) -> Cycle:
    """Read a ``.vdri`` or ``.csv`` cycle file (format recognised from the header)."""
    return cycle_from_table(read_table(path), name=name)
