"""Stepping the stiff circuit model: a linearly implicit Rosenbrock scheme on CasADi graphs.

The oil node has a time constant near 0.5-1 s and the radiator coolant node a few seconds while
the motor's is 192 s (SPEC 4), so explicit schemes need tiny steps. We use the 4-stage, 4th-order
Kaps-Rentrop/Rosenbrock method with Shampine's A-stable coefficients (Hairer & Wanner,
Solving ODEs II, IV.7; the "stiff" routine of Numerical Recipes). It needs no Newton iteration
(one Jacobian and one 5x5 linear system per substep), is a plain expression graph (cheap,
exactly differentiable for the NMPC and the identification, usable inside ``mapaccum``), and
at 1 s substeps stays within 0.006 K of a BDF reference at rtol 1e-10 at the end of 10 s
intervals from random states and inputs across the envelope (tests/test_plant_stepping.py).
Within the first second after a large jump of T_M - T_oil (65 K) the oil node is off by up to
0.25 K; the error decays with the oil time constant (0.007 K after 5 s). In closed-loop use the
state is never that far from equilibrium (1 s steps stay within 0.004 K). Inputs are held
constant over a step.
"""

from __future__ import annotations

import casadi as ca

from truckcool.thermal.circuit import N_U, N_X, model

# Shampine's parameter set for the 4-stage Kaps-Rentrop scheme (3 function evaluations).
GAMMA = 0.5
A21, A31, A32 = 2.0, 48.0 / 25.0, 6.0 / 25.0
C21, C31, C32 = -8.0, 372.0 / 25.0, 12.0 / 5.0
C41, C42, C43 = -112.0 / 125.0, -54.0 / 125.0, -2.0 / 5.0
B1, B2, B3, B4 = 19.0 / 9.0, 1.0 / 2.0, 25.0 / 108.0, 125.0 / 108.0


def rosenbrock_step_expr(f, jac_x, x, u, p, h):
    """One Rosenbrock step of ``xdot = f(x, u, p)`` of length ``h`` (expressions in and out).

    ``jac_x(x, u, p)`` is the Jacobian of ``f`` with respect to ``x``. The 5x5 iteration matrix
    is inverted once and reused by the four stages.

    Parameters
    ----------
    f, jac_x : callable
        Right-hand side ``f(x, u, p)`` (K/s) and its Jacobian in ``x``.
    x : casadi.SX
        State at the start of the step, degC.
    u : casadi.SX
        Inputs, held over the step.
    p : casadi.SX
        Parameter vector.
    h : float or casadi.SX
        Step length, s.

    Returns
    -------
    casadi.SX
        State at the end of the step, degC.
    """
    f0 = f(x, u, p)
    w_inv = ca.inv(ca.DM.eye(N_X) / (GAMMA * h) - jac_x(x, u, p))
    g1 = w_inv @ f0
    g2 = w_inv @ (f(x + A21 * g1, u, p) + C21 * g1 / h)
    f3 = f(x + A31 * g1 + A32 * g2, u, p)
    g3 = w_inv @ (f3 + (C31 * g1 + C32 * g2) / h)
    g4 = w_inv @ (f3 + (C41 * g1 + C42 * g2 + C43 * g3) / h)
    return x + B1 * g1 + B2 * g2 + B3 * g3 + B4 * g4


def substeps_expr(x, u, p, dt, n_substeps: int):
    """``n_substeps`` Rosenbrock steps of ``dt / n_substeps`` each from ``x`` (expressions).

    The one builder of a sample interval that the plant, the EKF, the identification and the
    NMPC all step with.

    Parameters
    ----------
    x : casadi.SX or casadi.MX, shape (5, 1)
        State at the start of the interval.
    u : casadi.SX or casadi.MX, shape (7, 1) or (7, n_substeps)
        One input column held over the whole interval, or one column per substep.
    p : casadi.SX, casadi.MX or casadi.DM, shape (n_p, 1)
        Circuit parameter vector (:meth:`truckcool.params.ParamsBase.to_vector`).
    dt : float or casadi expression
        Interval length, s.
    n_substeps : int
        Number of equal substeps.

    Returns
    -------
    The state at the end of the interval (an expression of the same kind as ``x``).
    """
    n_cols = u.shape[1]
    if n_cols not in (1, n_substeps):
        raise ValueError(f"u must have 1 or {n_substeps} columns, got {n_cols}")
    m = model()
    h = dt / n_substeps
    xk = x
    for s in range(n_substeps):
        xk = rosenbrock_step_expr(m.f, m.jac_x, xk, u if n_cols == 1 else u[:, s], p, h)
    return xk


def step_function(n_substeps: int, name: str = "circuit_step") -> ca.Function:
    """``F(x, u, p, dt) -> x_next``: ``n_substeps`` Rosenbrock steps of dt / n_substeps each.

    Parameters
    ----------
    n_substeps : int
        Rosenbrock steps per call.
    name : str
        Name of the CasADi function (part of its cache key).

    Returns
    -------
    casadi.Function
        ``F(x, u, p, dt) -> x_next``.
    """
    x = ca.SX.sym("x", N_X)
    u = ca.SX.sym("u", N_U)
    p = ca.SX.sym("p", model().p.numel())
    dt = ca.SX.sym("dt")
    xk = substeps_expr(x, u, p, dt, n_substeps)
    return ca.Function(name, [x, u, p, dt], [xk], ["x", "u", "p", "dt"], ["x_next"])
