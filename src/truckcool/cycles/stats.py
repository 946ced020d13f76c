"""Statistics of a driven cycle, the figures the paper quotes for SeLv (section 3.4).

* acceleration events: maximal runs of seconds with ``a > ACC_EVENT_THRESHOLD_M_S2``
  (0.1 m/s2, so that the slow speed drift on a power-limited climb does not count); the paper
  quotes their 95th-percentile and longest duration (24 s and 56 s on SeLv);
* climbs: maximal runs of seconds with grade above ``CLIMB_THRESHOLD_PCT`` (2 %); the longest,
  with its mean and maximum grade (about 310 s, 5.8 %, 7.9 % on SeLv);
* stops: standstill periods (v = 0) after the vehicle has moved, plus a standstill at the start.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from truckcool.cycles.model import DriveTrace

ACC_EVENT_THRESHOLD_M_S2 = 0.1
CLIMB_THRESHOLD_PCT = 2.0


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs (stop exclusive) of the runs of True in a boolean array.

    Parameters
    ----------
    mask : numpy.ndarray
        Boolean array.

    Returns
    -------
    list of (int, int)
        The runs, in order.
    """
    m = np.concatenate([[False], np.asarray(mask, bool), [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(),
                    strict=True))


@dataclass(frozen=True)
class CycleStats:
    """Figures of one driven cycle (units in the names)."""

    name: str
    distance_km: float
    duration_s: float
    mean_speed_kmh: float
    max_speed_kmh: float
    stops: int
    standstill_s: float
    grade_min_pct: float
    grade_max_pct: float
    climb_longest_s: float
    climb_mean_grade_pct: float
    climb_max_grade_pct: float
    acc_events: int
    acc_event_p95_s: float
    acc_event_longest_s: float

    def to_dict(self) -> dict:
        """The figures as a plain dict (for JSON)."""
        return asdict(self)


def cycle_statistics(trace: DriveTrace) -> CycleStats:
    """Compute :class:`CycleStats` of a 1 Hz drive trace.

    Parameters
    ----------
    trace : DriveTrace
        The 1 Hz drive (``truckcool.vehicle.drive``), or a time-based cycle's trace.

    Returns
    -------
    CycleStats
        Distance (km), duration (s), speeds, stops, grades, climbs and acceleration events.
    """
    v = trace.v_kmh
    still = v <= 1e-6
    stop_runs = runs(still)
    climb = runs(trace.grade_pct > CLIMB_THRESHOLD_PCT)
    if climb:
        a, b = max(climb, key=lambda r: r[1] - r[0])
        seg = trace.grade_pct[a:b]
        climb_s, climb_mean, climb_max = float(b - a), float(seg.mean()), float(seg.max())
    else:
        climb_s = climb_mean = climb_max = 0.0
    acc = np.array([b - a for a, b in runs(trace.a_m_s2 > ACC_EVENT_THRESHOLD_M_S2)], float)
    return CycleStats(
        name=trace.name, distance_km=trace.distance_km, duration_s=trace.duration_s,
        mean_speed_kmh=trace.distance_km / max(trace.duration_s, 1e-9) * 3600.0,
        max_speed_kmh=float(v.max()), stops=len(stop_runs),
        standstill_s=float(still.sum()),
        grade_min_pct=float(trace.grade_pct.min()), grade_max_pct=float(trace.grade_pct.max()),
        climb_longest_s=climb_s, climb_mean_grade_pct=climb_mean, climb_max_grade_pct=climb_max,
        acc_events=len(acc),
        acc_event_p95_s=float(np.percentile(acc, 95)) if acc.size else 0.0,
        acc_event_longest_s=float(acc.max()) if acc.size else 0.0,
    )
