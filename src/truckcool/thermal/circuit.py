"""The MT cooling-circuit model, written once on CasADi symbols (paper Eqs. 16-34).

State x = [T_M, T_oil, T_aux, T_cl1, T_cl2] (degC); input u = [Q_loss_M (W, per motor),
Q_loss_aux (W, total), v_veh (km/h), mdot_oil (kg/s, one motor's pump), T_amb (degC),
n_fan (rpm), n_pump (rpm)], the order of Eq. 31. Parameters enter as a symbolic vector ``p``
laid out like :class:`~truckcool.params.CircuitParams`, so the plant, the NMPC prediction and the
identification all evaluate these expressions, each with its own parameter values.

Modelling choices where the paper is silent (SPEC 4):

* c_cl(T_cl1) sets the cl1 storage term, the advection term of Eqs. 19 and 20 and the PHX
  coolant side; c_cl(T_cl2) the cl2 storage term and the radiator coolant side; mdot_cl uses
  rho_cl(T_cl1). With these, the total stored heat changes only by the boundary flows.
* every PHX sees the full oil flow mdot_oil (Eq. 23) and the full coolant flow mdot_cl.
* two identical radiators in parallel (``radiator_count`` = 2, paper 3.4; see that
  parameter's docs for why, and set it to 1 for the one-radiator reading of Eqs. 24-33): each
  sees the air flow of Eq. 33 and half the coolant flow; ``ua_rad_w_per_k`` and ``eps_rad``
  are those of one radiator, ``q_rad_w`` the total.
* ``q_bias_cl1_w`` (0 W by default) adds heat to node cl1: not physics but the disturbance model
  of the offset-free NMPC, which estimates it online; a plant always runs with 0.
* inside the exchanger correlations the flows are floored smoothly,
  mdot_eff = sqrt(mdot^2 + FLOW_FLOOR_KG_S^2), so a motor at standstill or a fan that is off
  gives a heat flow near zero with finite values and derivatives (the textbook forms are 0/0).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace

import casadi as ca

from truckcool.actuators import air_mass_flow_expr, coolant_mass_flow_expr
from truckcool.params import CircuitParams
from truckcool.thermal.exchangers import (
    capacity_rates,
    effectiveness_counterflow,
    effectiveness_crossflow_unmixed,
    series_conductance,
)

STATE_NAMES = ("t_m_c", "t_oil_c", "t_aux_c", "t_cl1_c", "t_cl2_c")
INPUT_NAMES = ("q_loss_m_w", "q_loss_aux_w", "v_kmh", "mdot_oil_kg_s", "t_amb_c",
               "n_fan_rpm", "n_pump_rpm")
N_X, N_U = len(STATE_NAMES), len(INPUT_NAMES)
STATE_INDEX = {name: i for i, name in enumerate(STATE_NAMES)}
"""Position of each state in ``x`` by name (``x[STATE_INDEX["t_cl1_c"]]``, never ``x[3]``)."""
INPUT_INDEX = {name: i for i, name in enumerate(INPUT_NAMES)}
"""Position of each input in ``u`` by name (the order of Eq. 31)."""
N_MOTORS = 2  # two identical motors, same operating point (paper 3.2)
N_PHX = 4     # two plate heat exchangers per motor (paper 3.4)
FLOW_FLOOR_KG_S = 1e-6
"""Smooth floor of the flows inside the exchanger correlations (numerical, not physical)."""

HEAT_FLOW_NAMES = (
    "q_phx_w", "q_rad_w", "q_motor_oil_w", "q_motor_air_w", "q_aux_cl_w", "q_advection_w",
    "mdot_cl_kg_s", "mdot_air_kg_s", "eps_phx", "eps_rad", "ua_phx_w_per_k", "ua_rad_w_per_k",
)


def param_namespace(p) -> SimpleNamespace:
    """Attribute access to a symbolic (or numeric) parameter vector laid out like CircuitParams.

    Parameters
    ----------
    p : casadi.SX or array_like
        Parameter vector in :class:`~truckcool.params.CircuitParams` order.

    Returns
    -------
    types.SimpleNamespace
        ``ns.<parameter name>`` is the vector's element.
    """
    return SimpleNamespace(**{n: p[i] for i, n in enumerate(CircuitParams.names())})


def _floor(mdot):
    return ca.sqrt(mdot**2 + FLOW_FLOOR_KG_S**2)


def coolant_heat_capacity(t_c, c):
    """Specific heat capacity of the coolant (water-glycol), J/(kg K), linear in temperature.

    Parameters
    ----------
    t_c : float or casadi.SX
        Temperature, degC.
    c : CircuitParams or namespace
        Parameters with the fit's slope and intercept (:func:`param_namespace`).

    Returns
    -------
    float or casadi.SX
        ``slope * t_c + intercept``, J/(kg K)."""
    return c.c_cl_slope * t_c + c.c_cl_intercept_j_per_kg_k


def oil_heat_capacity(t_c, c):
    """Specific heat capacity of the motor oil, J/(kg K), linear in temperature.

    Parameters
    ----------
    t_c : float or casadi.SX
        Temperature, degC.
    c : CircuitParams or namespace
        Parameters with the fit's slope and intercept (:func:`param_namespace`).

    Returns
    -------
    float or casadi.SX
        ``slope * t_c + intercept``, J/(kg K)."""
    return c.c_oil_slope * t_c + c.c_oil_intercept_j_per_kg_k


def circuit_expressions(x, u, c) -> dict:
    """Derivatives and every named heat flow of the circuit, as expressions of (x, u, c).

    ``c`` gives attribute access to the parameters (a CircuitParams, or the namespace of a
    symbolic vector from :func:`param_namespace`).

    Parameters
    ----------
    x : casadi.SX
        States [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
    u : casadi.SX
        Inputs in the order of Eq. 31 (W, W, km/h, kg/s, degC, rpm, rpm).
    c : CircuitParams or namespace
        The parameters.

    Returns
    -------
    dict
        ``xdot`` (K/s) and the named heat flows (W) and mass flows (kg/s).
    """
    t_m, t_oil, t_aux, t_cl1, t_cl2 = (x[i] for i in range(N_X))
    q_loss_m, q_loss_aux, v_kmh, mdot_oil, t_amb, n_fan, n_pump = (u[i] for i in range(N_U))

    c_oil = oil_heat_capacity(t_oil, c)
    c_cl1 = coolant_heat_capacity(t_cl1, c)
    c_cl2 = coolant_heat_capacity(t_cl2, c)
    mdot_cl = coolant_mass_flow_expr(n_pump, t_cl1, c)
    mdot_air = air_mass_flow_expr(n_fan, v_kmh, c)
    mdot_oil_eff, mdot_cl_eff, mdot_air_eff = _floor(mdot_oil), _floor(mdot_cl), _floor(mdot_air)

    # One plate heat exchanger, counterflow (Eqs. 21-22).
    ua_phx = series_conductance(c.a1_phx * mdot_oil_eff**c.b1_phx, c.g_wall_phx_w_per_k,
                                c.a2_phx * mdot_cl_eff**c.b2_phx)
    c_min_phx, cr_phx = capacity_rates(mdot_oil_eff * c_oil, mdot_cl_eff * c_cl1)
    eps_phx = effectiveness_counterflow(ua_phx / c_min_phx, cr_phx)
    q_phx = eps_phx * c_min_phx * (t_oil - t_cl1)

    # Radiator, crossflow both unmixed (Eqs. 24-30).
    pr_air = c.mu_air_pa_s * c.c_p_air_j_per_kg_k / c.lambda_air_w_per_m_k
    pr_cl = c.mu_cl_pa_s * c_cl2 / c.lambda_cl_w_per_m_k
    re_air = mdot_air_eff * c.d_h_air_m / (c.mu_air_pa_s * c.s_air_m2)
    mdot_cl_rad = _floor(mdot_cl / c.radiator_count)  # coolant flow through one radiator
    re_cl = mdot_cl_rad * c.d_h_cl_m / (c.mu_cl_pa_s * c.s_cl_m2)
    nu_air = c.a1_rad * re_air**c.b1_rad * pr_air ** (1 / 3)
    nu_cl = c.a2_rad * re_cl**c.b2_rad * pr_cl ** (1 / 3)
    ua_rad = series_conductance(nu_air * c.lambda_air_w_per_m_k * c.a_air_m2 / c.d_h_air_m,
                                c.g_wall_rad_w_per_k,
                                nu_cl * c.lambda_cl_w_per_m_k * c.a_cl_m2 / c.d_h_cl_m)
    c_min_rad, cr_rad = capacity_rates(mdot_air_eff * c.c_p_air_j_per_kg_k, mdot_cl_rad * c_cl2)
    eps_rad = effectiveness_crossflow_unmixed(ua_rad / c_min_rad, cr_rad)
    q_rad = c.radiator_count * eps_rad * c_min_rad * (t_cl2 - t_amb)

    # Lumped couplings, per motor and for the auxiliaries.
    q_m_oil_one = (t_m - t_oil) / c.r_m_oil_k_per_w
    q_m_air_one = c.alpha_m_air_w_per_m2_k * c.a_m_m2 * (t_m - t_amb)
    q_aux_cl = (t_aux - t_cl1) / c.r_aux_cl_k_per_w
    q_adv = mdot_cl * c_cl1 * (t_cl1 - t_cl2)

    xdot = ca.vertcat(
        (N_MOTORS * (q_loss_m - q_m_oil_one - q_m_air_one)) / (c.m_m_kg * c.c_p_m_j_per_kg_k),
        (N_MOTORS * q_m_oil_one - N_PHX * q_phx) / (c.m_oil_kg * c_oil),
        (q_loss_aux - q_aux_cl) / (c.m_aux_kg * c.c_aux_j_per_kg_k),
        (N_PHX * q_phx - q_adv + q_aux_cl + c.q_bias_cl1_w) / (c.m_cl1_kg * c_cl1),
        (q_adv - q_rad) / (c.m_cl2_kg * c_cl2),
    )
    flows = {
        "q_phx_w": q_phx, "q_rad_w": q_rad,
        "q_motor_oil_w": N_MOTORS * q_m_oil_one, "q_motor_air_w": N_MOTORS * q_m_air_one,
        "q_aux_cl_w": q_aux_cl, "q_advection_w": q_adv,
        "mdot_cl_kg_s": mdot_cl, "mdot_air_kg_s": mdot_air,
        "eps_phx": eps_phx, "eps_rad": eps_rad,
        "ua_phx_w_per_k": ua_phx, "ua_rad_w_per_k": ua_rad,
    }
    return {"xdot": xdot, **flows}


def stored_heat_expr(x, c):
    """Heat stored in the five nodes relative to 0 degC, J (the integral of m c(T) dT).

    Parameters
    ----------
    x : casadi.SX or array_like
        States [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
    c : CircuitParams or namespace
        The parameters (masses, heat-capacity fits).

    Returns
    -------
    casadi.SX or float
        Stored heat, J.
    """
    t_m, t_oil, t_aux, t_cl1, t_cl2 = (x[i] for i in range(N_X))

    def linear_c(m, t, slope, intercept):
        return m * (intercept * t + slope * t**2 / 2)

    return (c.m_m_kg * c.c_p_m_j_per_kg_k * t_m
            + linear_c(c.m_oil_kg, t_oil, c.c_oil_slope, c.c_oil_intercept_j_per_kg_k)
            + c.m_aux_kg * c.c_aux_j_per_kg_k * t_aux
            + linear_c(c.m_cl1_kg, t_cl1, c.c_cl_slope, c.c_cl_intercept_j_per_kg_k)
            + linear_c(c.m_cl2_kg, t_cl2, c.c_cl_slope, c.c_cl_intercept_j_per_kg_k))


@dataclass(frozen=True)
class CircuitModel:
    """CasADi functions of the circuit, parameters as an explicit input.

    ``f(x, u, p) -> xdot``; ``flows(x, u, p) -> [heat flows in HEAT_FLOW_NAMES order]``;
    ``stored_heat(x, p) -> J``; ``jac_x(x, u, p) -> d xdot / d x``. The symbols ``x``, ``u``,
    ``p`` and the expression ``xdot`` are kept for building larger graphs (integrators, OCPs).
    """

    x: ca.SX
    u: ca.SX
    p: ca.SX
    xdot: ca.SX
    f: ca.Function
    flows: ca.Function
    stored_heat: ca.Function
    jac_x: ca.Function


def build_model() -> CircuitModel:
    """Build the symbolic model once (cheap; see :func:`model` for the cached instance).

    Returns
    -------
    CircuitModel
        The CasADi functions of the circuit.
    """
    x = ca.SX.sym("x", N_X)
    u = ca.SX.sym("u", N_U)
    p = ca.SX.sym("p", len(CircuitParams.names()))
    c = param_namespace(p)
    ex = circuit_expressions(x, u, c)
    xdot = ex["xdot"]
    return CircuitModel(
        x=x, u=u, p=p, xdot=xdot,
        f=ca.Function("circuit_rhs", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"]),
        flows=ca.Function("circuit_flows", [x, u, p], [ca.vertcat(*[ex[n] for n in HEAT_FLOW_NAMES])],
                          ["x", "u", "p"], ["flows"]),
        stored_heat=ca.Function("stored_heat", [x, p], [stored_heat_expr(x, c)], ["x", "p"], ["e"]),
        jac_x=ca.Function("circuit_jac_x", [x, u, p], [ca.jacobian(xdot, x)], ["x", "u", "p"], ["J"]),
    )


@cache
def model() -> CircuitModel:
    """The process-wide symbolic model (immutable; built on first use)."""
    return build_model()
