"""The two cycle objects: a :class:`Cycle` as given, a :class:`DriveTrace` as driven at 1 Hz."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Cycle:
    """A driving cycle as defined in its file (or generated).

    Distance based (VECTO ``<s>,<v>,<grad>,<stop>``): ``s_m`` are the row distances, ``v_kmh``
    the target speed holding from that distance on (0 marks a stop point), ``grade_pct`` the road
    grade from that distance on, ``stop_s`` the standstill time at that point. Time based
    (``<t>,<v>,<grad>``): ``t_s``, ``v_kmh`` the actual speed, ``grade_pct``; ``s_m`` and
    ``stop_s`` are derived / zero.

    Attributes
    ----------
    name : str
        Cycle name (the registered name, or the file stem).
    kind : {"distance", "time"}
        How the cycle is specified.
    source : str
        File path or generator description.
    t_amb_c : numpy.ndarray or None
        Ambient temperature per row, degC, if the file has it (interpolated over the rows'
        distance or time, see :meth:`ambient_profile`).
    """

    name: str
    kind: Literal["distance", "time"]
    s_m: np.ndarray
    v_kmh: np.ndarray
    grade_pct: np.ndarray
    stop_s: np.ndarray
    t_s: np.ndarray | None = None
    source: str = ""
    notes: dict = field(default_factory=dict)
    lines: np.ndarray | None = None  # file line of each row (for error messages), if read
    t_amb_c: np.ndarray | None = None  # ambient of each row, degC (a t_amb_c column)

    def where(self, row: int) -> dict:
        """``path``/``line`` keywords of :class:`~truckcool.errors.InputError` for a row."""
        line = int(self.lines[row]) if self.lines is not None else None
        return {"path": self.source or self.name, "line": line}

    def ambient_profile(self):
        """The cycle's own ambient over distance or time (a
        :class:`~truckcool.cycles.weather.AmbientProfile`), None without a ``t_amb_c`` column."""
        if self.t_amb_c is None:
            return None
        from truckcool.cycles.weather import AmbientProfile

        if self.kind == "distance":
            return AmbientProfile("s", self.s_m, self.t_amb_c, self.source or self.name)
        # the drive starts its 1 Hz clock at the cycle's first whole second
        return AmbientProfile("t", self.t_s - np.floor(self.t_s[0]), self.t_amb_c,
                              self.source or self.name)

    @property
    def distance_m(self) -> float:
        """Length of the cycle, m (last row distance for distance-based cycles)."""
        if self.kind == "distance":
            return float(self.s_m[-1] - self.s_m[0])
        return float(np.trapezoid(self.v_kmh / 3.6, self.t_s))


@dataclass(frozen=True)
class DriveTrace:
    """A cycle as driven, sampled at 1 Hz.

    ``a_m_s2[n]`` is the constant acceleration over ``[t_n, t_n + 1 s)``, so
    ``v[n+1] = v[n] + a[n]`` and ``s[n+1] = s[n] + v[n] + a[n]/2`` (m/s, m); the last sample has
    ``a = 0``. ``grade_pct[n]`` is the road grade at ``s[n]``.
    """

    name: str
    t_s: np.ndarray
    s_m: np.ndarray
    v_kmh: np.ndarray
    a_m_s2: np.ndarray
    grade_pct: np.ndarray

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def v_m_s(self) -> np.ndarray:
        """Speed, m/s."""
        return self.v_kmh / 3.6

    @property
    def distance_km(self) -> float:
        """Distance driven, km."""
        return float(self.s_m[-1] - self.s_m[0]) / 1000.0

    @property
    def duration_s(self) -> float:
        """Duration, s (last sample time)."""
        return float(self.t_s[-1] - self.t_s[0])

    def to_frame(self) -> pd.DataFrame:
        """The trace as a DataFrame with unit-carrying column names."""
        return pd.DataFrame({"t_s": self.t_s, "s_m": self.s_m, "v_kmh": self.v_kmh,
                             "a_m_s2": self.a_m_s2, "grade_pct": self.grade_pct})
