"""Backward longitudinal model: forces, wheel speed and torque, gears, motor operating points.

Paper section 3.2 (Eqs. 6-15) with SPEC section 2's reading:

* F_total = F_roll + F_grade + F_aero + F_acc, F_acc = (e_i m_veh + m_payload) a (as printed);
  a vehicle standing still (v = 0 and a = 0) is held by its brake and needs no wheel torque;
* n_wheel = 60 v / (2 pi r_dyn), M_wheel = F_total r_dyn, n_M = n_wheel i_tot;
* the 3-speed shift state machine of Fig. 3 (start in 1st; 1->2 above 20 km/h, 2->3 above
  50 km/h, 3->2 below 45 km/h, 2->1 below 15 km/h), one shift per second at most;
* two motors share the wheel torque equally, always in the same mode; traction
  M_req = 0.5 M_wheel / (i_tot eta), recuperation M_req = 0.5 M_wheel eta / i_tot (the paper
  prints one formula; losses must not create energy in regeneration);
* the torque is clipped to the drive limit above and the recuperation limit below; the rest of a
  braking demand goes to the mechanical brake (a traction shortfall is reported, not hidden).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from truckcool.vehicle.params import VehicleParams

KMH = 3.6


def aero_drag_n(v_m_s, vp: VehicleParams):
    """Aerodynamic drag (N) at speed v (m/s), Eq. 8; a float or an array.

    Parameters
    ----------
    v_m_s : float or array_like
        Vehicle speed, m/s.
    vp : VehicleParams
        The vehicle (paper Table 2).

    Returns
    -------
    float or numpy.ndarray
        Drag force, N.
    """
    return 0.5 * vp.c_w * vp.a_front_m2 * vp.rho_air_kg_m3 * v_m_s**2


def resistance_n(v_m_s, grade_pct, vp: VehicleParams) -> tuple:
    """Rolling, grade and aerodynamic resistance (N) of a rolling vehicle (Eqs. 6-8).

    The one definition of the driving resistances: the backward model (:func:`road_forces_n`)
    and the driver model (:mod:`.driver`, what the drive has left to accelerate with) use it.
    Floats or arrays (speed m/s, grade %).

    Parameters
    ----------
    v_m_s : float or array_like
        Vehicle speed, m/s.
    grade_pct : float or array_like
        Road grade, %.
    vp : VehicleParams
        The vehicle (paper Table 2).

    Returns
    -------
    tuple
        ``(f_roll_n, f_grade_n, f_aero_n)``, N.
    """
    alpha = np.arctan(np.asarray(grade_pct, dtype=float) / 100.0)
    f_roll = vp.f_roll * vp.m_total_kg * vp.g_m_s2 * np.cos(alpha)
    f_grade = vp.m_total_kg * vp.g_m_s2 * np.sin(alpha)
    f_aero = aero_drag_n(np.asarray(v_m_s, dtype=float), vp)
    return f_roll, f_grade, f_aero


def road_forces_n(v_m_s, a_m_s2, grade_pct, vp: VehicleParams) -> dict[str, np.ndarray]:
    """Driving-resistance components (N) of Eqs. 6-10, vectorised.

    Returns a dict with ``f_roll_n``, ``f_grade_n``, ``f_aero_n``, ``f_acc_n`` and ``f_total_n``.
    A vehicle at rest (v = 0, a = 0) is held by its brake: all components are zero.

    Parameters
    ----------
    v_m_s, a_m_s2, grade_pct : array_like
        Speed (m/s), acceleration (m/s^2) and grade (%) per sample.
    vp : VehicleParams
        The vehicle (paper Table 2).

    Returns
    -------
    dict
        The force components, N.
    """
    v = np.asarray(v_m_s, dtype=float)
    a = np.asarray(a_m_s2, dtype=float)
    f_roll, f_grade, f_aero = resistance_n(v, grade_pct, vp)
    moving = (v > 0) | (a != 0)
    f_roll = np.where(moving, f_roll, 0.0)
    f_grade = np.where(moving, f_grade, 0.0)
    f_acc = vp.m_inertial_kg * a
    return {"f_roll_n": f_roll, "f_grade_n": f_grade, "f_aero_n": f_aero, "f_acc_n": f_acc,
            "f_total_n": f_roll + f_grade + f_aero + f_acc}


class GearState:
    """The shift state machine of paper Fig. 3, one speed sample at a time.

    Start in 1st gear; shift up 1->2 above ``v_up_12``, 2->3 above ``v_up_23``; down 3->2 below
    ``v_down_32``, 2->1 below ``v_down_21`` (km/h). One shift per sample, as a Stateflow chart
    evaluated once per step would do.
    """

    def __init__(self, vp: VehicleParams, gear: int = 1):
        self.vp = vp
        self.gear = gear

    def update(self, v_kmh: float) -> int:
        """Advance with one speed sample (km/h); return the gear engaged for that sample."""
        vp, g = self.vp, self.gear
        if g == 1 and v_kmh > vp.v_up_12_kmh:
            g = 2
        elif g == 2 and v_kmh > vp.v_up_23_kmh:
            g = 3
        elif g == 3 and v_kmh < vp.v_down_32_kmh:
            g = 2
        elif g == 2 and v_kmh < vp.v_down_21_kmh:
            g = 1
        self.gear = g
        return g


def gear_sequence(v_kmh: np.ndarray, vp: VehicleParams, gear0: int = 1) -> np.ndarray:
    """Gear (1..3) engaged at every sample of a speed series (km/h), starting in ``gear0``.

    Parameters
    ----------
    v_kmh : numpy.ndarray
        Vehicle speed per sample, km/h.
    vp : VehicleParams
        The vehicle (paper Table 2).
    gear0 : int
        Gear at the first sample.

    Returns
    -------
    numpy.ndarray
        Gear per sample.
    """
    state = GearState(vp, gear0)
    return np.fromiter((state.update(v) for v in np.asarray(v_kmh, float).tolist()),
                       dtype=np.int8, count=len(v_kmh))


def wheel_speed_rpm(v_m_s, vp: VehicleParams):
    """Wheel speed, rpm (Eq. 11).

    Parameters
    ----------
    v_m_s : float or array_like
        Vehicle speed, m/s.
    vp : VehicleParams
        The vehicle (paper Table 2).

    Returns
    -------
    float or numpy.ndarray
        Wheel speed, rpm.
    """
    return 60.0 * np.asarray(v_m_s, float) / (2.0 * np.pi * vp.r_dyn_m)


def motor_speed_rpm(v_m_s, vp: VehicleParams, gear: np.ndarray | None = None) -> np.ndarray:
    """Motor speed, rpm: wheel speed times the total ratio of the gear engaged (Eq. 11).

    Parameters
    ----------
    v_m_s : array_like
        Vehicle speed per second, m/s.
    vp : VehicleParams
        The vehicle (wheel radius, gear and axle ratios).
    gear : array, optional
        Gears (1..3); by default :func:`gear_sequence` of the speeds (the shift state machine).

    Returns
    -------
    numpy.ndarray
        Motor speed, rpm.
    """
    v = np.asarray(v_m_s, float)
    gear = gear_sequence(v * KMH, vp) if gear is None else np.asarray(gear)
    return wheel_speed_rpm(v, vp) * np.asarray(vp.gear_ratios())[gear - 1]


@dataclass(frozen=True)
class MotorOperation:
    """Per-second operating point of one motor and the wheel-side split of a demand."""

    gear: np.ndarray            # 1..3
    n_m_rpm: np.ndarray         # motor speed
    m_req_nm: np.ndarray        # requested torque per motor (before limits)
    m_m_nm: np.ndarray          # applied torque per motor (after limits)
    p_wheel_w: np.ndarray       # wheel power demanded by the trace, F_total v
    p_brake_mech_w: np.ndarray  # mechanical brake power at the wheel (>= 0)
    p_shortfall_w: np.ndarray   # traction power demanded beyond the drive limit (>= 0)


def motor_operation(v_m_s, f_total_n, vp: VehicleParams, m_max_nm_of, m_min_nm_of,
                    gear: np.ndarray | None = None) -> MotorOperation:
    """Motor speed and torque per motor from wheel speed and force (Eqs. 11-15).

    Parameters
    ----------
    v_m_s, f_total_n : array_like
        Vehicle speed (m/s) and total driving resistance (N) per second.
    vp : VehicleParams
        The vehicle (wheel radius, gear and axle ratios, drivetrain efficiency).
    m_max_nm_of, m_min_nm_of : callable
        Drive limit (>= 0) and recuperation limit (<= 0) of one motor, Nm, as functions of
        motor speed in rpm.
    gear : array, optional
        Gears to use; by default from :func:`gear_sequence`.

    Returns
    -------
    MotorOperation
        Per second: gear, speed and torque of one motor, and the wheel-side split.
    """
    v = np.asarray(v_m_s, float)
    f = np.asarray(f_total_n, float)
    gear = gear_sequence(v * KMH, vp) if gear is None else np.asarray(gear)
    i_tot = np.asarray(vp.gear_ratios())[gear - 1]
    n_m = motor_speed_rpm(v, vp, gear)
    m_wheel = f * vp.r_dyn_m
    eta = vp.eta_drivetrain
    share = 1.0 / vp.n_motors
    m_req = np.where(m_wheel >= 0, share * m_wheel / (i_tot * eta), share * m_wheel * eta / i_tot)
    m_m = np.clip(m_req, m_min_nm_of(n_m), m_max_nm_of(n_m))
    omega_wheel = v / vp.r_dyn_m
    # Wheel torque the motors actually deliver (traction: after losses; braking: before them)
    m_wheel_motors = np.where(m_m >= 0, m_m * i_tot * eta, m_m * i_tot / eta) * vp.n_motors
    gap = (m_wheel - m_wheel_motors) * omega_wheel
    p_brake = np.where(m_wheel < 0, np.maximum(-gap, 0.0), 0.0)
    p_short = np.where(m_wheel > 0, np.maximum(gap, 0.0), 0.0)
    return MotorOperation(gear=gear.astype(np.int8), n_m_rpm=n_m, m_req_nm=m_req, m_m_nm=m_m,
                          p_wheel_w=f * v, p_brake_mech_w=p_brake, p_shortfall_w=p_short)


def max_tractive_force_n(v_m_s: float, gear: int, vp: VehicleParams, m_max_nm_of) -> float:
    """Largest wheel force (N) at speed v in a gear: the drive torque and power limits.

    Parameters
    ----------
    v_m_s : float
        Vehicle speed, m/s.
    gear : int
        Gear engaged (1..3).
    vp : VehicleParams
        The vehicle (paper Table 2).
    m_max_nm_of : callable
        Drive limit of one motor, Nm, as a function of motor speed in rpm.

    Returns
    -------
    float
        Wheel force, N.
    """
    i_tot = vp.gear_ratios()[gear - 1]
    n_m = 60.0 * v_m_s / (2.0 * np.pi * vp.r_dyn_m) * i_tot
    f_torque = vp.n_motors * float(m_max_nm_of(n_m)) * i_tot * vp.eta_drivetrain / vp.r_dyn_m
    if v_m_s > 0:
        return min(f_torque, vp.p_wheel_peak_w / v_m_s)
    return f_torque
