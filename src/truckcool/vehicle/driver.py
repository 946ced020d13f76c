"""Driver model: a drive over a cycle, distance-based target speeds -> a 1 Hz time series.

This module owns the drive simulation over a cycle (VECTO's convention); the cycle data and
files are :mod:`truckcool.cycles` (the layer below: it never imports the vehicle), the road
forces and the gearbox are :mod:`.longitudinal`.

The target speed of a row holds from its distance on; a row with speed 0 (or a ``<stop>`` time)
is a stop point. Each second the driver picks one constant acceleration ``a[n]``:

* towards the target speed, within VECTO's declaration truck limits (``Truck.vacc``:
  +1.0 / 1.0 / 0.642857 / 0.5 / 0.5 m/s2 and -1.0 / -1.0 / -1.0 / -0.5 / -0.5 m/s2 at
  0 / 25 / 50 / 60 / 120 km/h, linear in between, held beyond) and within the drive's
  torque and power limits in the gear engaged (the vehicle slows on a climb it cannot hold);
* braking ahead of every lower target (and every stop) so as to reach it at its distance: the
  speed after the second must not exceed the braking curve ``B(v) <= s_k - s + B(v_k)``, where
  ``B(v)`` is the distance needed to slow from ``v`` to 0 at 97 % of the deceleration limit;
  within a second the limits apply at the lower speed of that second (the larger limit);
* standing still for ``<stop>`` seconds at a stop point; a stop the cycle marks as filling it
  to a duration (``notes[FILL_TO_S]``, the selv-like break) is sized first by
  :func:`sized_cycle`, with the reference truck.

Kinematics are exact for piecewise-constant acceleration: ``v[n+1] = v[n] + a[n]``,
``s[n+1] = s[n] + v[n] + a[n]/2`` (the last half-second before a standstill is the one exception:
the vehicle is put exactly on the stop point).

Time-based cycles are resampled to 1 Hz and followed as given (no limits applied).
"""

from __future__ import annotations

import bisect
import dataclasses
import hashlib
import math

import numpy as np

from truckcool.cycles.model import Cycle, DriveTrace
from truckcool.cycles.selv import FILL_ROW, FILL_TO_S
from truckcool.errors import InputError
from truckcool.params import ParamsBase, quantity
from truckcool.vehicle.longitudinal import (
    GearState,
    aero_drag_n,
    max_tractive_force_n,
    resistance_n,
)
from truckcool.vehicle.maps import load_torque_limits
from truckcool.vehicle.params import VehicleParams

VECTO_VACC = "VECTO Truck.vacc (declaration mode), SPEC 2"
BRAKE_PLANNING_MARGIN = 0.97
"""The braking curve is planned with 97 % of the deceleration limit, so that whole-second
steps of constant deceleration can always stay on it without exceeding the limit."""


class DriverParams(ParamsBase):
    """Acceleration and deceleration limits of the driver (VECTO ``Truck.vacc``), m/s2."""

    v1_kmh: float = quantity(25.0, "km/h", VECTO_VACC, "First breakpoint speed.", gt=0)
    v2_kmh: float = quantity(50.0, "km/h", VECTO_VACC, "Second breakpoint speed.", gt=0)
    v3_kmh: float = quantity(60.0, "km/h", VECTO_VACC, "Third breakpoint speed.", gt=0)
    v4_kmh: float = quantity(120.0, "km/h", VECTO_VACC, "Fourth breakpoint speed.", gt=0)
    acc_0: float = quantity(1.0, "m/s2", VECTO_VACC, "Acceleration limit at 0 km/h.", gt=0)
    acc_1: float = quantity(1.0, "m/s2", VECTO_VACC, "Acceleration limit at v1.", gt=0)
    acc_2: float = quantity(0.642857, "m/s2", VECTO_VACC, "Acceleration limit at v2.", gt=0)
    acc_3: float = quantity(0.5, "m/s2", VECTO_VACC, "Acceleration limit at v3.", gt=0)
    acc_4: float = quantity(0.5, "m/s2", VECTO_VACC, "Acceleration limit at v4 and above.", gt=0)
    dec_0: float = quantity(1.0, "m/s2", VECTO_VACC, "Deceleration limit (magnitude) at 0.", gt=0)
    dec_1: float = quantity(1.0, "m/s2", VECTO_VACC, "Deceleration limit at v1.", gt=0)
    dec_2: float = quantity(1.0, "m/s2", VECTO_VACC, "Deceleration limit at v2.", gt=0)
    dec_3: float = quantity(0.5, "m/s2", VECTO_VACC, "Deceleration limit at v3.", gt=0)
    dec_4: float = quantity(0.5, "m/s2", VECTO_VACC, "Deceleration limit at v4 and above.", gt=0)

    def table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Breakpoint speeds (m/s), acceleration limits, deceleration magnitudes."""
        v = np.array([0.0, self.v1_kmh, self.v2_kmh, self.v3_kmh, self.v4_kmh]) / 3.6
        acc = np.array([self.acc_0, self.acc_1, self.acc_2, self.acc_3, self.acc_4])
        dec = np.array([self.dec_0, self.dec_1, self.dec_2, self.dec_3, self.dec_4])
        return v, acc, dec

    def acc_limit(self, v_m_s):
        """Acceleration limit (m/s2) at speed(s) v (m/s)."""
        v, acc, _ = self.table()
        return np.interp(v_m_s, v, acc)

    def dec_limit(self, v_m_s):
        """Deceleration limit magnitude (m/s2, > 0) at speed(s) v (m/s)."""
        v, _, dec = self.table()
        return np.interp(v_m_s, v, dec)


class _Braking:
    """Braking distance B(v) = int_0^v u / d(u) du for a piecewise-linear d(u), in closed form."""

    def __init__(self, dp: DriverParams, margin: float = 1.0):
        v, _, dec = dp.table()
        self.v = v.tolist()
        self.d = (dec * margin).tolist()
        self.b0 = [0.0]
        for i in range(len(self.v) - 1):
            self.b0.append(self.b0[-1] + self._segment(i, self.v[i + 1]))

    def _segment(self, i: int, u: float) -> float:
        # int_{v_i}^{u} x / d(x) dx with d linear on segment i (constant beyond the last point)
        vi, di = self.v[i], self.d[i]
        if i + 1 >= len(self.v):
            return (u * u - vi * vi) / (2.0 * di)
        k = (self.d[i + 1] - di) / (self.v[i + 1] - vi)
        if abs(k) < 1e-12:
            return (u * u - vi * vi) / (2.0 * di)
        # x / (di + k (x - vi)): substitute w = di + k (x - vi)
        c = vi - di / k
        wu, wi = di + k * (u - vi), di
        return ((wu - wi) / k + c * math.log(wu / wi)) / k

    def __call__(self, u: float) -> float:
        u = max(u, 0.0)
        i = min(bisect.bisect_right(self.v, u) - 1, len(self.v) - 1)
        return self.b0[i] + self._segment(i, u)

    def many(self, u: np.ndarray) -> np.ndarray:
        """B(v) for an array of speeds (vectorised over the few segments)."""
        u = np.maximum(np.asarray(u, float), 0.0)
        seg = np.clip(np.searchsorted(self.v, u, side="right") - 1, 0, len(self.v) - 1)
        out = np.empty_like(u)
        for i in range(len(self.v)):
            sel = seg == i
            if sel.any():
                out[sel] = self.b0[i] + np.array([self._segment(i, x) for x in np.unique(u[sel])]
                                                 )[np.searchsorted(np.unique(u[sel]), u[sel])]
        return out

    def slope(self, u: float) -> float:
        """dB/dv = v / d(v)."""
        u = max(u, 0.0)
        i = min(bisect.bisect_right(self.v, u) - 1, len(self.v) - 1)
        if i + 1 >= len(self.v):
            return u / self.d[i]
        k = (self.d[i + 1] - self.d[i]) / (self.v[i + 1] - self.v[i])
        return u / (self.d[i] + k * (u - self.v[i]))


def _segment_targets(cycle: Cycle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment speed (m/s) after each row, the constraint speed at each row, stop flags."""
    v = cycle.v_kmh / 3.6
    is_stop = (cycle.v_kmh <= 0) | (cycle.stop_s > 0)
    seg = v.copy()
    # after a stop row the driver heads for the next non-zero target
    nxt = 0.0
    for i in range(len(seg) - 1, -1, -1):
        if seg[i] > 0:
            nxt = seg[i]
        else:
            seg[i] = nxt
    constraint = np.where(is_stop, 0.0, v)
    # a stretch of road with target 0 (no later target to drive on) can never be covered
    bad = np.flatnonzero((seg[:-1] <= 0) & (np.diff(cycle.s_m) > 0))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"target speed 0 km/h from {cycle.s_m[i]:g} m to {cycle.s_m[i + 1]:g} m "
                         "with no later target: a 0 km/h row marks a stop, the rows after it "
                         "must give the speed to drive on", **cycle.where(i))
    return seg, constraint, is_stop


def _interp(xs: list[float], ys: list[float], x: float) -> float:
    # scalar np.interp without numpy's per-call overhead (the driver loop calls it each second)
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect.bisect_right(xs, x) - 1
    return ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i])


class _Route:
    """The rows of a distance-based cycle, prepared for the per-second loop (plain lists)."""

    def __init__(self, cycle: Cycle, brake: _Braking):
        seg, constraint, is_stop = _segment_targets(cycle)
        self.s = cycle.s_m.tolist()
        self.seg = seg.tolist()
        self.grade = cycle.grade_pct.tolist()
        self.stop = cycle.stop_s.tolist()
        self.constraint = constraint.tolist()
        self.n = len(self.s)
        # index of the first stop row at or after each row
        next_stop = np.where(is_stop, np.arange(len(is_stop)), len(is_stop))
        self.next_stop = np.minimum.accumulate(next_stop[::-1])[::-1].tolist()
        # the braking-curve key of the most constraining row at or after each row
        keys = brake.many(constraint) + cycle.s_m
        self.reach = np.minimum.accumulate(keys[::-1])[::-1].tolist()

    def dwell_s(self, first: int, end: int) -> int:
        """Standstill seconds at rows ``first:end`` (rows sharing a distance add their stops)."""
        return int(round(sum(self.stop[first:end])))

    def stop_reached(self, j: int, s_new: float, v_new: float) -> int | None:
        """The stop row the vehicle arrives at within the second (ahead of row ``j``), or None.

        Arrival: at a standstill within half a metre of the stop, or past it.
        """
        p = self.next_stop[j] if j < self.n else self.n
        if p < self.n and (self.s[p] - s_new < 0.5 and v_new < 1e-6 or s_new >= self.s[p]):
            return p
        return None


class _Limits:
    """The driver's acceleration and deceleration limits as scalar functions of speed (m/s)."""

    def __init__(self, dp: DriverParams):
        self.v, self.acc_table, self.dec_table = (x.tolist() for x in dp.table())

    def acc(self, v: float) -> float:
        """Acceleration limit, m/s2."""
        return _interp(self.v, self.acc_table, v)

    def dec(self, v: float) -> float:
        """Deceleration limit (magnitude), m/s2."""
        return _interp(self.v, self.dec_table, v)

    def dec_floor(self, v: float) -> float:
        """Lowest acceleration (< 0) of a second starting at v: the deceleration limit at the
        second's lower end speed (d(v) rises as the speed falls: 0.5 m/s2 above 60 km/h, 1.0
        below 50 km/h), found by three fixed-point steps; never below a stop within the second."""
        a_lo = -self.dec(v)
        for _ in range(3):
            a_lo = -self.dec(max(v + a_lo, 0.0))
        return max(a_lo, -v)


class _Traction:
    """The vehicle side of the driver model: the acceleration its drive allows in a gear."""

    def __init__(self, vp: VehicleParams, torque_limits, grade_pct: np.ndarray):
        self.vp = vp
        self.m_max_nm = torque_limits.m_max_nm
        # rolling and grade resistance of each row (they depend on the grade only)
        f_roll, f_grade, _ = resistance_n(0.0, grade_pct, vp)
        self.f_slope_n = np.broadcast_to(f_roll + f_grade, np.shape(grade_pct)).tolist()

    def max_acceleration(self, v: float, gear: int, row: int) -> float:
        """Largest acceleration (m/s2) at speed v (m/s) in a gear on the grade of a row: the
        drive's torque and power limit less the road's resistance."""
        f_max = max_tractive_force_n(v, gear, self.vp, self.m_max_nm)
        return (f_max - (self.f_slope_n[row] + aero_drag_n(v, self.vp))) / self.vp.m_inertial_kg


def _towards_target(v: float, target: float, a_drive: float, lim: _Limits) -> float:
    """The second's acceleration towards the target speed within the driver's and the drive's
    limits (``a_drive``: what the drive allows), never reversing."""
    if v <= target:
        a = min(lim.acc(v), a_drive, target - v)
    else:
        a = max(target - v, -lim.dec(v))
    return max(a, -v)


def _pass_limit(route: _Route, s: float, v: float, j: int, j2: int) -> float:
    """Highest acceleration that passes rows ``j:j2`` (within the second) at no more than their
    targets: ``v(s_k)^2 = v^2 + 2 a (s_k - s) <= c_k^2``."""
    return min(((c * c - v * v) / (2.0 * (sk - s))
                for c, sk in zip(route.constraint[j:j2], route.s[j:j2], strict=True)),
               default=math.inf)


def _meet_braking_curve(route: _Route, brake: _Braking, lim: _Limits, s: float, v: float,
                        j: int, a: float) -> float:
    """Lower the second's acceleration ``a`` until the speed after it is on or below the braking
    curve of every lower target and stop ahead, and no row passed within the second is passed
    above its target.

    The excess ``g(a) = B(v + a) + s + v + a/2 - reach`` is convex and increasing in ``a``: Newton
    converges from above. Never below the deceleration floor of the second, and never more
    deceleration than ``a`` itself imposes (a climb the drive cannot hold).
    """
    if j >= route.n:
        return a
    a_lo, a_cand = None, a
    for _ in range(30):
        s_new = s + v + 0.5 * a
        # a stop is never passed within a second: it stays a braking-curve point
        j2 = min(bisect.bisect_right(route.s, s_new, lo=j), route.next_stop[j])
        a_pass = _pass_limit(route, s, v, j, j2)
        g = brake(v + a) + s_new - route.reach[j2] if j2 < route.n else -1.0
        if g <= 1e-9 and a <= a_pass + 1e-12:
            return a
        if a_lo is None:
            a_lo = lim.dec_floor(v)
        if a > a_pass + 1e-12:
            a = a_pass
        else:
            a -= g / (brake.slope(v + a) + 0.5)
        if a <= a_lo:
            return min(a_lo, a_cand)
    return a


class _Recorder:
    """The trace as it is driven, one sample per second; standing seconds step the gearbox."""

    def __init__(self, gears: GearState):
        self.gears = gears
        self.s: list[float] = []
        self.v: list[float] = []
        self.a: list[float] = []

    def second(self, s: float, v: float, a: float) -> None:
        """One driven second starting at (s, v) with acceleration a."""
        self.s.append(s), self.v.append(v), self.a.append(a)

    def stand(self, s: float, seconds: int) -> None:
        """``seconds`` standing at s (the gearbox sees every second, standing ones too)."""
        for _ in range(seconds):
            self.second(s, 0.0, 0.0)
            self.gears.update(0.0)

    def trace(self, cycle: Cycle) -> DriveTrace:
        """The recorded samples as a :class:`DriveTrace`, grade from the cycle's rows."""
        s_arr = np.asarray(self.s)
        idx = np.clip(np.searchsorted(cycle.s_m, s_arr, side="right") - 1, 0, len(cycle.s_m) - 1)
        return DriveTrace(name=cycle.name, t_s=np.arange(len(s_arr), dtype=float), s_m=s_arr,
                          v_kmh=np.asarray(self.v) * 3.6, a_m_s2=np.asarray(self.a),
                          grade_pct=cycle.grade_pct[idx])


STALL_LIMIT_S = 600
"""Seconds without moving after which the driver gives up (a grade beyond the drive)."""


def _drive_distance(cycle: Cycle, vp, dp: DriverParams, torque_limits) -> DriveTrace:
    """Drive a distance-based cycle second by second (see the module docstring)."""
    brake = _Braking(dp, BRAKE_PLANNING_MARGIN)
    route, lim = _Route(cycle, brake), _Limits(dp)
    traction = _Traction(vp, torque_limits, cycle.grade_pct)
    gears = GearState(vp)
    rec = _Recorder(gears)
    s, v = route.s[0], 0.0
    j = bisect.bisect_right(route.s, s)  # first row ahead
    rec.stand(s, route.dwell_s(0, j))
    stalled = 0
    while True:
        k = max(j - 1, 0)
        gear = gears.update(v * 3.6)
        a = _towards_target(v, route.seg[k],
                            traction.max_acceleration(v, gear, k), lim)
        a = _meet_braking_curve(route, brake, lim, s, v, j, a)
        v_new, s_new = v + a, s + v + 0.5 * a
        rec.second(s, v, a)
        p = route.stop_reached(j, s_new, v_new)
        if p is not None:
            rec.a[-1] = -v  # the last half-second: put exactly on the stop point
            s, v = route.s[p], 0.0
            j, j_next = (bisect.bisect_left(route.s, s, lo=j),
                         bisect.bisect_right(route.s, s, lo=j))
            rec.stand(s, route.dwell_s(j, j_next))
            j = j_next
            if j >= route.n:
                break
            continue
        s, v = s_new, v_new
        if s >= route.s[-1]:
            break
        # a vehicle that cannot get going (a grade beyond its drive, or a zero target) would
        # otherwise stand forever
        stalled = stalled + 1 if v_new < 1e-3 and a <= 1e-3 else 0
        if stalled > STALL_LIMIT_S:
            raise InputError(f"the vehicle cannot move on from {s:.0f} m (grade "
                             f"{route.grade[k]:g} %, target {route.seg[k] * 3.6:g} km/h): check "
                             f"the cycle and the drive's torque limits", **cycle.where(k))
        while j < route.n and route.s[j] <= s:
            j += 1
    rec.second(s, v, 0.0)
    return rec.trace(cycle)


def _drive_time(cycle: Cycle) -> DriveTrace:
    t = np.arange(math.floor(cycle.t_s[0]), math.floor(cycle.t_s[-1]) + 1, dtype=float)
    v = np.maximum(np.interp(t, cycle.t_s, cycle.v_kmh), 0.0) / 3.6
    a = np.append(np.diff(v), 0.0)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]))])
    grade = np.interp(t, cycle.t_s, cycle.grade_pct)
    return DriveTrace(name=cycle.name, t_s=t - t[0], s_m=s, v_kmh=v * 3.6, a_m_s2=a,
                      grade_pct=grade)


_FILLED: dict[tuple, float] = {}  # sized fill stops, s, by cycle content


def sized_cycle(cycle: Cycle) -> Cycle:
    """The cycle with its fill-to-duration stop sized (the cycle itself if it has none).

    A cycle whose ``notes`` carry :data:`~truckcool.cycles.selv.FILL_TO_S` (the selv-like break)
    has a stop at row ``notes[FILL_ROW]`` that lasts what the reference truck (default
    :class:`VehicleParams`, :class:`DriverParams` and torque limits) needs beyond its drive to
    reach that duration. Sized once per cycle content and process; every vehicle then drives the
    same cycle. The result's ``notes`` has ``break_s`` instead of the fill keys.

    Parameters
    ----------
    cycle : Cycle
        A cycle, possibly with a fill-to-duration stop.

    Returns
    -------
    Cycle
        The cycle with that stop's duration set.
    """
    fill_to_s = cycle.notes.get(FILL_TO_S)
    if fill_to_s is None:
        return cycle
    row = int(cycle.notes[FILL_ROW])
    digest = hashlib.sha1(b"".join(np.ascontiguousarray(x, float).tobytes() for x in
                                   (cycle.s_m, cycle.v_kmh, cycle.grade_pct, cycle.stop_s)))
    key = (float(fill_to_s), row, digest.hexdigest())
    if key not in _FILLED:
        driven_s = _drive_distance(cycle, VehicleParams(), DriverParams(),
                                   load_torque_limits()).duration_s
        _FILLED[key] = max(float(fill_to_s) - driven_s, 0.0)
    stop = cycle.stop_s.copy()
    stop[row] += _FILLED[key]
    stop.setflags(write=False)
    notes = {k: v for k, v in cycle.notes.items() if k not in (FILL_TO_S, FILL_ROW)}
    return dataclasses.replace(cycle, stop_s=stop, notes={**notes, "break_s": float(stop[row])})


def drive(cycle: Cycle, vehicle_params: VehicleParams | None = None,
          driver_params: DriverParams | None = None, torque_limits=None) -> DriveTrace:
    """Turn a cycle into a 1 Hz :class:`DriveTrace` (t_s, s_m, v_kmh, a_m_s2, grade_pct).

    Parameters
    ----------
    cycle : Cycle
        Distance based (driven with the driver model) or time based (resampled).
    vehicle_params : VehicleParams, optional
        Masses, resistances, gears and drive power (defaults: paper Table 2).
    driver_params : DriverParams, optional
        Acceleration and deceleration limits (default: VECTO truck limits).
    torque_limits : truckcool.vehicle.maps.TorqueLimits, optional
        Motor drive limit (default: the shipped surrogate curve).

    Returns
    -------
    DriveTrace
        The 1 Hz drive.

    Raises
    ------
    InputError
        A stretch with target 0 km/h and nothing after it, or a vehicle that cannot move on.
    """
    if cycle.kind == "time":
        return _drive_time(cycle)
    vp = vehicle_params or VehicleParams()
    limits = torque_limits or load_torque_limits()
    return _drive_distance(sized_cycle(cycle), vp, driver_params or DriverParams(), limits)
