"""Actuators: speed to mass flow, speed to electrical power (paper Eqs. 23, 33, 34, 37-39).

Owns the relations between the manipulated speeds (fan, coolant pump) and the motor-driven oil
pump and what they do: the air, coolant and oil mass flows the thermal model sees and the
electrical power the cost and the energy metrics count. Each relation is written once on
CasADi expressions (the ``*_expr`` functions, used by :mod:`truckcool.thermal` and the NMPC);
the public numpy functions evaluate those same expressions, vectorised over arrays.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from truckcool.codegen import evaluate_columns
from truckcool.params import ActuatorParams, CircuitParams, Params


def air_mass_flow_expr(n_fan_rpm, v_kmh, c):
    """Air flow through the radiator package, Eq. 33: fan share scaled by speed, plus ram air.

    Parameters
    ----------
    n_fan_rpm : float or casadi.SX
        Fan speed, rpm.
    v_kmh : float or casadi.SX
        Vehicle speed, km/h.
    c : CircuitParams or namespace
        Circuit parameters (numeric, or the symbolic namespace of the CasADi model).

    Returns
    -------
    float or casadi.SX
        Air mass flow, kg/s.
    """
    fan_share = c.air_a0_kg_s + c.air_a1_kg_s_per_kmh * v_kmh + c.air_a2_kg_s_per_kmh2 * v_kmh**2
    ram = c.air_b1_kg_s_per_kmh * v_kmh + c.air_b2_kg_s_per_kmh2 * v_kmh**2
    return n_fan_rpm / c.n_fan_ref_rpm * fan_share + ram


def coolant_density_expr(t_c, c):
    """Coolant density (kg/m3), falling with temperature (SPEC 9).

    Parameters
    ----------
    t_c : float or casadi.SX
        Coolant temperature, degC.
    c : CircuitParams or namespace
        Circuit parameters (numeric, or the symbolic namespace of the CasADi model).

    Returns
    -------
    float or casadi.SX
        Density, kg/m3.
    """
    return c.rho_cl_slope * t_c + c.rho_cl_intercept_kg_m3


def coolant_mass_flow_expr(n_pump_rpm, t_cl1_c, c):
    """Coolant flow, Eq. 34: displacement (L/rev) x speed (rpm) / 60000 x rho_cl(T_cl1).

    Parameters
    ----------
    n_pump_rpm : float or casadi.SX
        Pump speed, rpm.
    t_cl1_c : float or casadi.SX
        Coolant temperature T_cl1, degC.
    c : CircuitParams or namespace
        Circuit parameters (numeric, or the symbolic namespace of the CasADi model).

    Returns
    -------
    float or casadi.SX
        Coolant mass flow, kg/s.
    """
    return c.k_pump_l_per_rev * n_pump_rpm / 60000.0 * coolant_density_expr(t_cl1_c, c)


def oil_mass_flow_expr(n_motor_rpm, c):
    """Oil flow of one motor's pump, Eq. 23: 60 L/min at 3500 rpm, linear, constant density.

    Parameters
    ----------
    n_motor_rpm : float or casadi.SX
        Motor speed, rpm.
    c : CircuitParams or namespace
        Circuit parameters (numeric, or the symbolic namespace of the CasADi model).

    Returns
    -------
    float or casadi.SX
        Oil mass flow, kg/s.
    """
    return c.oil_flow_ref_l_per_min / c.n_oil_ref_rpm * n_motor_rpm / 60000.0 * c.rho_oil_kg_m3


def fan_power_expr(n_fan_rpm, a):
    """Electrical power of all fan sets (W), Eqs. 37-38, speed in % of rated inside.

    Parameters
    ----------
    n_fan_rpm : float or casadi.SX
        Fan speed, rpm.
    a : ActuatorParams or namespace
        Actuator parameters (power fits, rated speeds).

    Returns
    -------
    float or casadi.SX
        Electrical power, W.
    """
    n_pct = n_fan_rpm * 100.0 / a.n_fan_rated_rpm
    return a.fan_sets * (a.fan_c3_w * n_pct**3 + a.fan_c2_w * n_pct**2 + a.fan_c1_w * n_pct)


def pump_power_expr(n_pump_rpm, a):
    """Electrical power of the coolant pump (W): surrogate cubic of SPEC 3, P(0) = 0.

    Parameters
    ----------
    n_pump_rpm : float or casadi.SX
        Pump speed, rpm.
    a : ActuatorParams or namespace
        Actuator parameters (power fits, rated speeds).

    Returns
    -------
    float or casadi.SX
        Electrical power, W.
    """
    return a.pump_c1_w_per_rpm * n_pump_rpm + a.pump_c3_w_per_rpm3 * n_pump_rpm**3


@lru_cache(maxsize=32)
def _functions(circuit: CircuitParams, act: ActuatorParams) -> dict[str, ca.Function]:
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    return {
        "fan_power": ca.Function("fan_power", [a], [fan_power_expr(a, act)]),
        "pump_power": ca.Function("pump_power", [a], [pump_power_expr(a, act)]),
        "air": ca.Function("air", [a, b], [air_mass_flow_expr(a, b, circuit)]),
        "coolant": ca.Function("coolant", [a, b], [coolant_mass_flow_expr(a, b, circuit)]),
        "oil": ca.Function("oil", [a], [oil_mass_flow_expr(a, circuit)]),
    }


def _eval(name: str, params: Params | None, *args):
    params = params or Params()
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in args))
    shape = arrays[0].shape
    f = _functions(params.circuit, params.actuators)[name]
    if arrays[0].size == 0:
        return np.zeros(shape)
    (out,) = evaluate_columns(f, *(x.reshape(1, -1) for x in arrays))
    out = out.reshape(shape)
    return out if shape else float(out)


def fan_power_w(n_fan_rpm, params: Params | None = None):
    """Electrical power of both fan sets, W, for fan speed(s) in rpm (about 750 W at 2570 rpm).

    Parameters
    ----------
    n_fan_rpm : float or array_like
        Fan speed(s), rpm.
    params : Params, optional
        Parameters (default: paper Appendix A and the actuator defaults).

    Returns
    -------
    float or numpy.ndarray
        Electrical power, W.
    """
    return _eval("fan_power", params, n_fan_rpm)


def pump_power_w(n_pump_rpm, params: Params | None = None):
    """Electrical power of the coolant pump, W (270 W at 1400 rpm, 1820 W at 5600 rpm).

    Parameters
    ----------
    n_pump_rpm : float or array_like
        Pump speed(s), rpm.
    params : Params, optional
        Parameters (default: paper Appendix A and the actuator defaults).

    Returns
    -------
    float or numpy.ndarray
        Electrical power, W.
    """
    return _eval("pump_power", params, n_pump_rpm)


def air_mass_flow_kg_s(n_fan_rpm, v_kmh, params: Params | None = None):
    """Air mass flow through the radiator package, kg/s, from fan speed (rpm) and speed (km/h).

    Parameters
    ----------
    n_fan_rpm : float or array_like
        Fan speed(s), rpm.
    v_kmh : float or array_like
        Vehicle speed(s), km/h.
    params : Params, optional
        Parameters (default: paper Appendix A and the actuator defaults).

    Returns
    -------
    float or numpy.ndarray
        Air mass flow, kg/s.
    """
    return _eval("air", params, n_fan_rpm, v_kmh)


def coolant_mass_flow_kg_s(n_pump_rpm, t_cl1_c, params: Params | None = None):
    """Coolant mass flow, kg/s, from pump speed (rpm) and coolant temperature T_cl1 (degC).

    Parameters
    ----------
    n_pump_rpm : float or array_like
        Pump speed(s), rpm.
    t_cl1_c : float or array_like
        Coolant temperature T_cl1, degC.
    params : Params, optional
        Parameters (default: paper Appendix A and the actuator defaults).

    Returns
    -------
    float or numpy.ndarray
        Coolant mass flow, kg/s.
    """
    return _eval("coolant", params, n_pump_rpm, t_cl1_c)


def oil_mass_flow_kg_s(n_motor_rpm, params: Params | None = None):
    """Oil mass flow of one motor's mechanical oil pump, kg/s, from motor speed (rpm).

    Eq. 23 is linear in speed; a negative speed (reverse) gives the same flow as forward.

    Parameters
    ----------
    n_motor_rpm : float or array_like
        Motor speed(s), rpm.
    params : Params, optional
        Parameters (default: paper Appendix A and the actuator defaults).

    Returns
    -------
    float or numpy.ndarray
        Oil mass flow, kg/s.
    """
    return _eval("oil", params, np.abs(np.asarray(n_motor_rpm, dtype=float)))
