"""Driver model: distance-based target speeds -> a 1 Hz time series (VECTO's convention).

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
* standing still for ``<stop>`` seconds at a stop point.

Kinematics are exact for piecewise-constant acceleration: ``v[n+1] = v[n] + a[n]``,
``s[n+1] = s[n] + v[n] + a[n]/2`` (the last half-second before a standstill is the one exception:
the vehicle is put exactly on the stop point).

Time-based cycles are resampled to 1 Hz and followed as given (no limits applied).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from truckcool.cycles.model import Cycle, DriveTrace
from truckcool.errors import InputError
from truckcool.params import ParamsBase, quantity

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


def _drive_distance(cycle: Cycle, vp, dp: DriverParams, torque_limits) -> DriveTrace:
    from truckcool.vehicle.longitudinal import GearState

    s_rows = cycle.s_m.tolist()
    seg, constraint, is_stop = _segment_targets(cycle)
    seg_l, grade_l, stop_l = seg.tolist(), cycle.grade_pct.tolist(), cycle.stop_s.tolist()
    brake = _Braking(dp, BRAKE_PLANNING_MARGIN)
    keys = brake.many(constraint) + cycle.s_m
    constraint_l = constraint.tolist()
    # index of the first stop row at or after each row
    next_stop = np.where(is_stop, np.arange(len(is_stop)), len(is_stop))
    next_stop = np.minimum.accumulate(next_stop[::-1])[::-1].tolist()
    reach = np.minimum.accumulate(keys[::-1])[::-1].tolist()  # min over rows j >= i
    n_rows = len(s_rows)
    vb, accb, decb = (x.tolist() for x in dp.table())
    m_in = vp.m_inertial_kg
    mg = vp.m_total_kg * vp.g_m_s2
    k_aero = 0.5 * vp.c_w * vp.a_front_m2 * vp.rho_air_kg_m3
    gears = GearState(vp)
    s_end = s_rows[-1]

    def lim(table, u):
        return _interp(vb, table, u)

    ratios = vp.gear_ratios()
    lim_n, lim_m = torque_limits.n_rpm.tolist(), torque_limits.max_nm.tolist()
    wheel_rpm_per_m_s = 60.0 / (2.0 * math.pi * vp.r_dyn_m)
    k_force = vp.n_motors * vp.eta_drivetrain / vp.r_dyn_m

    s, v = s_rows[0], 0.0
    ss, vs, as_ = [], [], []
    j = bisect.bisect_right(s_rows, s)  # first row ahead
    # rows sharing a distance add their stop times
    dwell = int(round(sum(stop_l[r] for r in range(n_rows) if s_rows[r] == s)))
    for _ in range(dwell):
        ss.append(s), vs.append(0.0), as_.append(0.0)
        gears.update(0.0)  # the gearbox sees every second, standing ones too
    stalled = 0
    while True:
        k = max(j - 1, 0)
        gear = gears.update(v * 3.6)
        alpha = math.atan(grade_l[k] / 100.0)
        f_res = mg * (vp.f_roll * math.cos(alpha) + math.sin(alpha)) + k_aero * v * v
        # drive torque and power limit in this gear (as longitudinal.max_tractive_force_n)
        i_tot = ratios[gear - 1]
        f_max = k_force * i_tot * _interp(lim_n, lim_m, v * wheel_rpm_per_m_s * i_tot)
        if v > 0:
            f_max = min(f_max, vp.p_wheel_peak_w / v)
        a_pow = (f_max - f_res) / m_in
        target = seg_l[k]
        if v <= target:
            a = min(lim(accb, v), a_pow, target - v)
        else:
            a = max(target - v, -lim(decb, v))
        a = max(a, -v)
        # braking curve towards every lower target and stop ahead of the second's end, and no
        # more than the target of a row passed within the second
        if j < n_rows:
            a_lo, a_cand = None, a
            for _ in range(30):
                s_new = s + v + 0.5 * a
                # a stop is never passed within a second: it stays a braking-curve point
                j2 = min(bisect.bisect_right(s_rows, s_new, lo=j), next_stop[j])
                # rows passed within the second: v(s_k)^2 = v^2 + 2 a (s_k - s) <= c_k^2
                a_pass = min(((c * c - v * v) / (2.0 * (sk - s))
                              for c, sk in zip(constraint_l[j:j2], s_rows[j:j2], strict=True)),
                             default=math.inf)
                g = brake(v + a) + s_new - reach[j2] if j2 < n_rows else -1.0
                if g <= 1e-9 and a <= a_pass + 1e-12:
                    break
                if a_lo is None:
                    # deceleration limit at the lower (end) speed of the second: d(v) rises as
                    # the speed falls (0.5 m/s2 above 60 km/h, 1.0 below 50 km/h)
                    a_lo = -lim(decb, v)
                    for _ in range(3):
                        a_lo = -lim(decb, max(v + a_lo, 0.0))
                    a_lo = max(a_lo, -v)
                if a > a_pass + 1e-12:
                    a = a_pass
                else:  # Newton on a convex increasing g: converges from above
                    a -= g / (brake.slope(v + a) + 0.5)
                if a <= a_lo:
                    a = min(a_lo, a_cand)  # never less deceleration than the climb imposes
                    break
        v_new = v + a
        s_new = s + v + 0.5 * a
        ss.append(s), vs.append(v), as_.append(a)
        # arrival at a stop point (or the end)
        p = next_stop[j] if j < n_rows else n_rows
        if p < n_rows and (s_rows[p] - s_new < 0.5 and v_new < 1e-6 or s_new >= s_rows[p]):
            as_[-1] = -v
            s, v = s_rows[p], 0.0
            j, j_next = bisect.bisect_left(s_rows, s, lo=j), bisect.bisect_right(s_rows, s, lo=j)
            for _ in range(int(round(sum(stop_l[j:j_next])))):
                ss.append(s), vs.append(0.0), as_.append(0.0)
                gears.update(0.0)
            j = j_next
            if j >= n_rows:
                break
            continue
        s, v = s_new, v_new
        if s >= s_end:
            break
        # a vehicle that cannot get going (a grade beyond its drive, or a zero target) would
        # otherwise stand forever
        stalled = stalled + 1 if v_new < 1e-3 and a <= 1e-3 else 0
        if stalled > 600:
            raise InputError(f"the vehicle cannot move on from {s:.0f} m (grade "
                             f"{grade_l[k]:g} %, target {seg_l[k] * 3.6:g} km/h): check the "
                             f"cycle and the drive's torque limits", **cycle.where(k))
        while j < n_rows and s_rows[j] <= s:
            j += 1
    ss.append(s), vs.append(v), as_.append(0.0)
    s_arr = np.asarray(ss)
    idx = np.clip(np.searchsorted(cycle.s_m, s_arr, side="right") - 1, 0, n_rows - 1)
    return DriveTrace(name=cycle.name, t_s=np.arange(len(s_arr), dtype=float), s_m=s_arr,
                      v_kmh=np.asarray(vs) * 3.6, a_m_s2=np.asarray(as_),
                      grade_pct=cycle.grade_pct[idx])


def _drive_time(cycle: Cycle) -> DriveTrace:
    t = np.arange(math.floor(cycle.t_s[0]), math.floor(cycle.t_s[-1]) + 1, dtype=float)
    v = np.maximum(np.interp(t, cycle.t_s, cycle.v_kmh), 0.0) / 3.6
    a = np.append(np.diff(v), 0.0)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]))])
    grade = np.interp(t, cycle.t_s, cycle.grade_pct)
    return DriveTrace(name=cycle.name, t_s=t - t[0], s_m=s, v_kmh=v * 3.6, a_m_s2=a,
                      grade_pct=grade)


def drive(cycle: Cycle, vehicle_params=None, driver_params: DriverParams | None = None,
          torque_limits=None) -> DriveTrace:
    """Turn a cycle into a 1 Hz :class:`DriveTrace` (t_s, s_m, v_kmh, a_m_s2, grade_pct).

    Parameters
    ----------
    cycle : Cycle
        Distance based (driven with the driver model) or time based (resampled).
    vehicle_params : truckcool.vehicle.VehicleParams, optional
        Masses, resistances, gears and drive power (defaults: paper Table 2).
    driver_params : DriverParams, optional
        Acceleration and deceleration limits (default: VECTO truck limits).
    torque_limits : truckcool.vehicle.maps.TorqueLimits, optional
        Motor drive limit (default: the shipped surrogate curve).
    """
    if cycle.kind == "time":
        return _drive_time(cycle)
    # imported here: truckcool.vehicle imports this package at module level
    from truckcool.vehicle.maps import load_torque_limits
    from truckcool.vehicle.params import VehicleParams

    vp = vehicle_params or VehicleParams()
    limits = torque_limits or load_torque_limits()
    return _drive_distance(cycle, vp, driver_params or DriverParams(), limits)
