"""Time-varying ambient temperature: a weather file or a cycle's ``t_amb_c`` column.

A weather file (``--weather FILE``) is a table of ``t_s,t_amb_c`` (time since the start of the
run, s; or ``time``/``timestamp`` ISO date-times, seconds from the first row) or
``s_m,t_amb_c`` (distance along the cycle, m); any unit suffix of :mod:`truckcool.tabular`
(``t_min``, ``s_km``, ``t_amb_k``) and any dialect (``;``, decimal commas, cp1252). The
ambient of every 1 Hz sample of the run is interpolated linearly between the rows; the file
must cover the whole run. Every row lies within :data:`truckcool.params.AMBIENT_RANGE_C`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from truckcool.cycles.table import first_bad, read_table
from truckcool.errors import InputError
from truckcool.params import check_ambient_series
from truckcool.tabular import Dialect, missing_message, parse_column_name, to_canonical

AXES = {"t": "time", "s": "distance"}


@dataclass(frozen=True)
class AmbientProfile:
    """Ambient temperature over time (``axis="t"``, s from the run's start) or distance
    (``axis="s"``, m along the cycle), interpolated linearly between its points."""

    axis: Literal["t", "s"]
    x: np.ndarray
    t_amb_c: np.ndarray
    source: str = ""

    def at(self, t_s: np.ndarray, s_m: np.ndarray, n_used: int | None = None) -> np.ndarray:
        """The ambient, degC, at the samples of a run (their time and distance).

        ``n_used``: only the first samples are simulated (``--duration``), so only they must
        lie within the profile; later ones hold its last value.

        Raises
        ------
        InputError
            If the (used part of the) run reaches beyond the profile's first or last point.
        """
        full = np.asarray(t_s if self.axis == "t" else s_m, float)
        x = full[:n_used]
        unit = "s" if self.axis == "t" else "m"
        tol = 1.0 if self.axis == "t" else 1e-6 * max(1.0, float(np.max(np.abs(x))))
        if x.size and (x[0] < self.x[0] - tol or x[-1] > self.x[-1] + tol):
            raise InputError(f"the ambient {AXES[self.axis]} axis covers {self.x[0]:g}.."
                             f"{self.x[-1]:g} {unit}, the run {x[0]:g}..{x[-1]:g} {unit}; "
                             f"extend the file over the whole run", path=self.source)
        return np.interp(full, self.x, self.t_amb_c)


def read_weather(path: str | Path, dialect: Dialect | None = None) -> AmbientProfile:
    """Read a weather file (see the module doc).

    Parameters
    ----------
    path : path
        CSV file with ``t_s`` (or ``time``) or ``s_m``, and ``t_amb_c``.
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding (else detected).

    Returns
    -------
    AmbientProfile
        The ambient, degC, over the time axis (``t``, s) or the distance axis (``s``, m) of
        the file, with the file as its source.

    Raises
    ------
    InputError
        One line naming the file and line: missing columns (all at once), both a time and a
        distance column, an axis not increasing, an ambient outside -40..60 degC.
    """
    table = read_table(path, dialect)
    found: dict[str, tuple[str, str]] = {}
    for h in table.header:
        try:
            parsed = parse_column_name(h.lower(), ("t", "s", "t_amb"))
        except ValueError as err:
            raise InputError(str(err), path=table.path, line=table.header_line) from None
        if parsed is not None:
            if parsed[0] in found:
                raise InputError(f"columns '{found[parsed[0]][0]}' and '{h}' both give "
                                 f"{parsed[0]}; keep one", path=table.path,
                                 line=table.header_line)
            found[parsed[0]] = (h, parsed[1])
    missing = [] if "t_amb" in found else ["t_amb_c (ambient temperature, degC)"]
    if "t" not in found and "s" not in found:
        missing.append("t_s (time, s) or s_m (distance, m)")
    if missing:
        raise InputError(missing_message(missing, table.header) + table.hint, path=table.path,
                         line=table.header_line)
    if "t" in found and "s" in found:
        raise InputError("give the ambient over time (t_s) or over distance (s_m), not both",
                         path=table.path, line=table.header_line)
    axis = "t" if "t" in found else "s"
    name, unit = found[axis]
    x = to_canonical(table.columns[name], axis, unit)
    amb = to_canonical(table.columns[found["t_amb"][0]], "t_amb", found["t_amb"][1])
    row = first_bad(np.concatenate([[False], np.diff(x) <= 0]))
    if row is not None:
        raise InputError(f"column '{name}' is not increasing", path=table.path,
                         line=table.line_of(row))
    check_ambient_series(amb, what=f"column '{found['t_amb'][0]}':", path=table.path,
                         line_of=table.line_of)
    return AmbientProfile(axis, x, amb, str(table.path))
