"""The medium-temperature cooling circuit: 5-state lumped thermal model and plant.

Owns the physics of SPEC section 4: the five energy balances, the plate heat exchanger and
radiator epsilon-NTU relations, the property correlations (all in :mod:`.circuit`, written once on
CasADi symbols), the stiff plant stepping (:mod:`.integrator`, :mod:`.plant`), and the numpy
wrappers below that the rest of truckcool and its users call.

State order: [T_M, T_oil, T_aux, T_cl1, T_cl2] (degC). Input order (Eq. 31): [Q_loss_M (W per
motor), Q_loss_aux (W), v_veh (km/h), mdot_oil (kg/s), T_amb (degC), n_fan (rpm), n_pump (rpm)].
"""

from __future__ import annotations

import numpy as np

from truckcool.codegen import evaluate_columns
from truckcool.params import CircuitParams, Params
from truckcool.thermal.circuit import (
    HEAT_FLOW_NAMES,
    INPUT_NAMES,
    N_U,
    N_X,
    STATE_NAMES,
    CircuitModel,
    model,
)
from truckcool.thermal.plant import Plant

__all__ = ["derivatives", "heat_flows", "stored_heat_j", "steady_state", "Plant", "model", "CircuitModel",
           "STATE_NAMES", "INPUT_NAMES", "HEAT_FLOW_NAMES", "N_X", "N_U"]


def _p(params: Params | CircuitParams | None) -> np.ndarray:
    if params is None:
        params = CircuitParams()
    elif isinstance(params, Params):
        params = params.circuit
    return params.to_vector()


def _columns(a, n: int, what: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[-1] != n:
        raise ValueError(f"{what} must have {n} entries in its last axis, got shape {a.shape}")
    return a.reshape(-1, n).T


def derivatives(x, u, params: Params | CircuitParams | None = None) -> np.ndarray:
    """Time derivatives of the state, K/s.

    Parameters
    ----------
    x : array_like, shape (5,) or (N, 5)
        [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
    u : array_like, shape (7,) or (N, 7)
        [Q_loss_M (W per motor), Q_loss_aux (W), v_veh (km/h), mdot_oil (kg/s), T_amb (degC),
        n_fan (rpm), n_pump (rpm)].
    params : Params or CircuitParams, optional
        Model parameters; default the paper's Appendix A.

    Returns
    -------
    numpy.ndarray, shape (5,) or (N, 5)
    """
    xs, us = _columns(x, N_X, "x"), _columns(u, N_U, "u")
    (out,) = evaluate_columns(model().f, xs, us, _p(params)[:, None], shared=(2,))
    out = out.T
    return out[0] if np.ndim(x) == 1 and np.ndim(u) == 1 else out


def heat_flows(x, u, params: Params | CircuitParams | None = None) -> dict:
    """Named heat flows (W) and mass flows (kg/s) of the circuit at (x, u).

    Keys: ``q_phx_w`` (one plate heat exchanger, oil to coolant), ``q_rad_w`` (radiator to
    air), ``q_motor_oil_w`` and ``q_motor_air_w`` (both motors together), ``q_aux_cl_w``
    (auxiliaries to coolant), ``q_advection_w`` (coolant cl1 -> cl2), ``mdot_cl_kg_s``,
    ``mdot_air_kg_s``, ``eps_phx``, ``eps_rad``, ``ua_phx_w_per_k``, ``ua_rad_w_per_k``.
    Values are floats for a single point, arrays of shape (N,) for N points.

    Parameters
    ----------
    x : array_like, shape (5,) or (N, 5)
        States [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
    u : array_like, shape (7,) or (N, 7)
        Inputs in the order of Eq. 31 (W, W, km/h, kg/s, degC, rpm, rpm).
    params : Params or CircuitParams, optional
        Circuit parameters (default: paper Appendix A).

    Returns
    -------
    dict
        The named flows above.
    """
    xs, us = _columns(x, N_X, "x"), _columns(u, N_U, "u")
    (out,) = evaluate_columns(model().flows, xs, us, _p(params)[:, None], shared=(2,))
    single = np.ndim(x) == 1 and np.ndim(u) == 1
    return {n: (float(out[i, 0]) if single else out[i]) for i, n in enumerate(HEAT_FLOW_NAMES)}


def stored_heat_j(x, params: Params | CircuitParams | None = None):
    """Heat stored in the five nodes relative to 0 degC, J (float, or array for (N, 5)).

    Parameters
    ----------
    x : array_like, shape (5,) or (N, 5)
        States [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.
    params : Params or CircuitParams, optional
        Circuit parameters (default: paper Appendix A).

    Returns
    -------
    float or numpy.ndarray
        Stored heat, J.
    """
    xs = _columns(x, N_X, "x")
    (out,) = evaluate_columns(model().stored_heat, xs, _p(params)[:, None], shared=(1,))
    out = out.ravel()
    return float(out[0]) if np.ndim(x) == 1 else out


def steady_state(u, params: Params | CircuitParams | None = None, x0_c=None) -> np.ndarray:
    """The state at which the circuit is in equilibrium under the constant input ``u``, degC.

    Solves ``f(x, u) = 0`` with the model's exact Jacobian (SciPy ``fsolve``, MINPACK hybrd).

    Parameters
    ----------
    u : array_like, shape (7,)
        Input in the order of Eq. 31.
    params : Params or CircuitParams, optional
    x0_c : array_like, shape (5,), optional
        Initial guess, degC (default: 20 K above the ambient temperature of ``u``).

    Returns
    -------
    numpy.ndarray, shape (5,)

    Raises
    ------
    RuntimeError
        When the solve does not converge (no equilibrium near the guess).
    """
    from scipy.optimize import fsolve

    u = np.asarray(u, dtype=float).reshape(N_U)
    pv = _p(params)
    m = model()
    x0 = np.full(N_X, u[INPUT_NAMES.index("t_amb_c")] + 20.0) if x0_c is None else x0_c

    def fun(x):
        return np.asarray(m.f(x, u, pv), dtype=float).ravel()

    def jac(x):
        return np.asarray(m.jac_x(x, u, pv), dtype=float)

    x, info, ier, msg = fsolve(fun, np.asarray(x0, float), fprime=jac, xtol=1e-12,
                               full_output=True)
    if ier != 1 or np.max(np.abs(fun(x))) > 1e-9:
        raise RuntimeError(f"no steady state found near {np.round(x0, 1)} degC: {msg}")
    return x
