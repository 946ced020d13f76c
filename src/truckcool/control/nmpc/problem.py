"""The optimal control problem of the paper's NMPC (Eqs. 35-36), condensed, validated once.

The problem is kept apart from the solvers that run it (:mod:`.solvers`, :mod:`.reference`), the
way acados separates ``AcadosOcp`` from its solver. It is built from the model's own CasADi
expressions (:func:`truckcool.thermal.model`, the Rosenbrock step of
:mod:`truckcool.thermal.integrator`, the actuator powers of :mod:`truckcool.actuators`).

Formulation (single shooting, condensed):

* **Variables**: the c free moves of both actuators, ``w = [fan_0, pump_0, ..., fan_{c-1},
  pump_{c-1}]`` scaled to [0, 1] over each actuator's range (``n = n_min + w (n_max - n_min)``);
  the input of steps i >= c is the move of step c - 1 (held).
* **Prediction**: x(k+i+1) = Phi(x(k+i), d_i, u_i), Phi = ``prediction_substeps`` steps of the
  4th-order Rosenbrock scheme (A-stable, so it respects the 1 s oil time constant at 5 s steps).
* **Disturbances**: the 1 Hz preview is reduced to one value per substep, the mean of the 1 Hz
  samples inside the substep (each sample held for its second, as the plant holds it).
* **Cost**: J = sum_{i=0..p} [K1 eps_T(k+i)^2 + K2 T_s (P_pump + P_fan)(k+i)], eps_T =
  max(T_cl1 - t_ref, 0). Term i pairs the state at k+i with the input applied from k+i on;
  i = 0 is the measured state (a constant) with the move applied now; i = p, after the horizon,
  takes the last (held) input u_{c-1}, so the held move is counted p - c + 2 times.
* **Constraints**: boxes on every move, rate limits |u_j - u_{j-1}| <= d_max as linear
  constraints for j >= 1; the limit of the first move against the previously applied command is
  a box (:meth:`NMPCProblem.first_move_box`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from truckcool.actuators import fan_power_expr, pump_power_expr
from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.control.nmpc.config import NMPCConfig
from truckcool.params import Params
from truckcool.thermal import model
from truckcool.thermal.circuit import N_X
from truckcool.thermal.integrator import rosenbrock_step_expr

T_CL1 = 3  # index of T_cl1 in the state
N_D = len(DISTURBANCE_NAMES)
FAN, PUMP = 0, 1


@dataclass(frozen=True)
class OCPFunctions:
    """CasADi functions of the condensed problem; all take ``(w, x0, d)``.

    ``d`` is the (5, p * substeps) disturbance grid. ``cost -> J``; ``grad -> (J, grad J)``
    (reverse mode); ``sqp -> (J, grad J, H)`` with H the Hessian less the state-state
    curvature of the intervals (see :meth:`NMPCProblem._build`) and with the energy's diagonal
    floored at zero (the fan polynomial is concave below 8.7 % speed); ``sqp_exact`` the
    same with the exact Hessian (full interval curvature, energy not floored); ``predict -> X``
    (5, p + 1) on the T_s grid; ``phi(x, d_i, u_i)`` one sample interval (for peers that build
    their own transcription); ``w, x0, d, j``: the symbols and the cost expression.
    """

    cost: ca.Function
    grad: ca.Function
    sqp: ca.Function
    sqp_exact: ca.Function
    phi: ca.Function
    predict: ca.Function
    w: ca.MX
    x0: ca.MX
    d: ca.MX
    j: ca.MX


class NMPCProblem:
    """The NMPC's optimal control problem for one configuration and one (controller) model.

    Parameters
    ----------
    config : NMPCConfig
        Horizons, weights, bounds, rates, substeps.
    params : Params
        The controller's model parameters (may differ from the plant's).
    """

    def __init__(self, config: NMPCConfig | None = None, params: Params | None = None):
        self.config = config or NMPCConfig()
        self.params = params or Params()
        cfg = self.config
        self.p = cfg.prediction_horizon
        self.c = cfg.control_horizon
        self.n_sub = cfg.prediction_substeps
        self.n_w = 2 * self.c
        self.preview_s = cfg.preview_s
        self.lb_rpm = np.array([cfg.n_fan_min_rpm, cfg.n_pump_min_rpm])
        self.ub_rpm = np.array([cfg.n_fan_max_rpm, cfg.n_pump_max_rpm])
        self.range_rpm = self.ub_rpm - self.lb_rpm
        self.rate_rpm = np.array([cfg.d_fan_max_rpm, cfg.d_pump_max_rpm])
        self.averaging = _averaging_matrix(cfg.ts_s, self.p, self.n_sub, self.preview_s)
        self.a_rate, self.rate_w = self._rate_constraints()
        self.functions = self._build()

    # ----- scaling and layout
    def to_rpm(self, w: np.ndarray) -> np.ndarray:
        """Moves (c, 2) in rpm [fan, pump] from the scaled variable vector."""
        return self.lb_rpm + np.asarray(w, float).reshape(self.c, 2) * self.range_rpm

    def to_w(self, moves_rpm: np.ndarray) -> np.ndarray:
        """Scaled variable vector from moves (c, 2) in rpm."""
        return ((np.asarray(moves_rpm, float).reshape(self.c, 2) - self.lb_rpm)
                / self.range_rpm).ravel()

    def disturbance_grid(self, preview: np.ndarray) -> np.ndarray:
        """The (5, p * substeps) substep means of a (>= preview_s, 5) 1 Hz preview."""
        preview = np.asarray(preview, float)
        if preview.ndim != 2 or preview.shape[1] != N_D or preview.shape[0] < 1:
            raise ValueError(f"preview must have shape (H, {N_D}), got {preview.shape}")
        if preview.shape[0] < self.preview_s:  # short preview: hold the last row (as at cycle end)
            pad = np.repeat(preview[-1:], self.preview_s - preview.shape[0], axis=0)
            preview = np.vstack([preview, pad])
        return (self.averaging @ preview[: self.preview_s]).T

    # ----- constraints
    def _rate_constraints(self) -> tuple[np.ndarray, np.ndarray]:
        """A with rows w_j - w_{j-1} (j = 1..c-1, both actuators) and its scaled bound."""
        rows = []
        for j in range(1, self.c):
            for a in (FAN, PUMP):
                r = np.zeros(self.n_w)
                r[2 * j + a], r[2 * (j - 1) + a] = 1.0, -1.0
                rows.append(r)
        a_mat = np.array(rows).reshape(-1, self.n_w)
        bound = np.tile(self.rate_rpm / self.range_rpm, self.c - 1)
        return a_mat, bound

    def first_move_box(self, last_rpm) -> tuple[np.ndarray, np.ndarray]:
        """Scaled (lower, upper) bounds of all moves; the first one rate-limited from ``last_rpm``.

        If the previous command lies so far outside the actuator range that no speed inside the
        range is reachable within one rate step (e.g. a pump at 0 rpm with a limit below
        1400 rpm), the first move is pinned to the range limit nearest to it.
        """
        last = np.asarray(last_rpm, float).reshape(2)
        lo = np.maximum(self.lb_rpm, last - self.rate_rpm)
        hi = np.minimum(self.ub_rpm, last + self.rate_rpm)
        empty = lo > hi
        nearest = np.clip(last, self.lb_rpm, self.ub_rpm)
        lo, hi = np.where(empty, nearest, lo), np.where(empty, nearest, hi)
        lbw, ubw = np.zeros(self.n_w), np.ones(self.n_w)
        lbw[:2] = (lo - self.lb_rpm) / self.range_rpm
        ubw[:2] = (hi - self.lb_rpm) / self.range_rpm
        return lbw, ubw

    def project(self, w: np.ndarray, lbw: np.ndarray, ubw: np.ndarray) -> np.ndarray:
        """A feasible point near ``w``: clip move by move to its box and its rate window."""
        w = np.array(w, float).reshape(self.c, 2)
        lb, ub = lbw.reshape(self.c, 2), ubw.reshape(self.c, 2)
        rate = self.rate_rpm / self.range_rpm
        w[0] = np.clip(w[0], lb[0], ub[0])
        for j in range(1, self.c):
            w[j] = np.clip(w[j], np.maximum(lb[j], w[j - 1] - rate), np.minimum(ub[j], w[j - 1] + rate))
        return w.ravel()

    def is_feasible(self, w: np.ndarray, lbw: np.ndarray, ubw: np.ndarray, tol=1e-7) -> bool:
        """Whether ``w`` satisfies boxes and rate limits (within ``tol``, scaled units)."""
        w = np.asarray(w, float)
        ok_box = np.all(w >= lbw - tol) and np.all(w <= ubw + tol)
        ok_rate = np.all(np.abs(self.a_rate @ w) <= self.rate_w + tol)
        return bool(np.all(np.isfinite(w)) and ok_box and ok_rate)

    # ----- symbolic problem
    def _interval_functions(self) -> tuple[ca.Function, ...]:
        """One sample interval (substeps with their own disturbances, the move held).

        ``phi(x, d, u) -> x_next``, ``phi_jac(x, d, u) -> (x_next, [dx_next/dx,
        dx_next/du])``, ``phi_hess(x, d, u, lam) -> d2(lam' x_next)/d(x, u)du`` (7 x 2) and
        ``phi_hess_full`` (7 x 7), SX. The whole horizon calls these p times, so generated code holds one
        copy of the interval and the compile stays short.
        """
        m = model()
        pvec = ca.DM(self.params.circuit.to_vector())
        x = ca.SX.sym("x", N_X)
        d = ca.SX.sym("d", N_D, self.n_sub)
        u = ca.SX.sym("u", 2)
        h = self.config.ts_s / self.n_sub
        xk = x
        for s in range(self.n_sub):
            xk = rosenbrock_step_expr(m.f, m.jac_x, xk, ca.vertcat(d[:, s], u), pvec, h)
        opts = {"cse": True}
        z = ca.vertcat(x, u)
        phi = ca.Function("nmpc_phi", [x, d, u], [xk], opts)
        phi_jac = ca.Function("nmpc_phi_jac", [x, d, u], [xk, ca.jacobian(xk, z)], opts)
        lam = ca.SX.sym("lam", N_X)
        # Columns of d2(lam' phi)/dz2 along u only (forward-over-reverse in 2 directions, a
        # third of the full 7 x 7 Hessian's cost); the state-state block is left out.
        hess_zu = ca.jacobian(ca.gradient(ca.dot(lam, xk), z), u)
        phi_hess = ca.Function("nmpc_phi_hess_zu", [x, d, u, lam], [ca.densify(hess_zu)], opts)
        hess_full = ca.hessian(ca.dot(lam, xk), z)[0]
        phi_hess_full = ca.Function("nmpc_phi_hess", [x, d, u, lam], [ca.densify(hess_full)],
                                    opts)
        return phi, phi_jac, phi_hess, phi_hess_full

    def _energy_function(self) -> ca.Function:
        """``energy(w) -> (E, grad E, diag Hessian floored at 0, diag Hessian)``: the K2 term."""
        cfg, act = self.config, self.params.actuators
        w = ca.SX.sym("w", self.n_w)
        # Term i takes the move of step min(i, c-1); terms c-1..p all take the held move.
        counts = [1.0] * (self.c - 1) + [float(self.p - self.c + 2)]
        energy = 0
        for j in range(self.c):
            n_fan = self.lb_rpm[FAN] + w[2 * j] * self.range_rpm[FAN]
            n_pump = self.lb_rpm[PUMP] + w[2 * j + 1] * self.range_rpm[PUMP]
            power_w = fan_power_expr(n_fan, act) + pump_power_expr(n_pump, act)
            energy += counts[j] * cfg.k2 * cfg.ts_s * power_w
        # Separable per variable, so the Hessian is diagonal; floored at zero because the fan
        # polynomial is concave below 8.7 % speed and the QP must stay convex.
        h_diag = ca.diag(ca.hessian(energy, w)[0])
        return ca.Function("nmpc_energy", [w], [energy, ca.gradient(energy, w),
                                                ca.fmax(h_diag, 0), h_diag])

    def _build(self) -> OCPFunctions:
        cfg = self.config
        phi, phi_jac, phi_hess, phi_hess_full = self._interval_functions()
        energy_fn = self._energy_function()
        w = ca.MX.sym("w", self.n_w)
        x0 = ca.MX.sym("x0", N_X)
        d = ca.MX.sym("d", N_D, self.p * self.n_sub)
        rng = ca.DM(self.range_rpm)
        lb = ca.DM(self.lb_rpm)
        k1, t_ref = cfg.k1, cfg.t_ref_c

        def move(i):
            j = min(i, self.c - 1)
            select = ca.DM(2, self.n_w)  # du_i/dw
            select[0, 2 * j], select[1, 2 * j + 1] = rng[0], rng[1]
            return lb + w[2 * j:2 * j + 2] * rng, select

        def d_of(i):
            return d[:, i * self.n_sub:(i + 1) * self.n_sub]

        e_val, e_grad, e_hess, e_hess_exact = energy_fn(w)
        # Cost alone (line search, prediction, IPOPT).
        x, xs = x0, [x0]
        for i in range(self.p):
            x = phi(x, d_of(i), move(i)[0])
            xs.append(x)
        xs = ca.horzcat(*xs)
        j_total = k1 * ca.sumsqr(ca.fmax(xs[T_CL1, :] - t_ref, 0)) + e_val

        # Cost, exact gradient and Hessian by forward sensitivities and a backward adjoint
        # sweep: with x_{i+1} = phi_i(x_i, u_i), S_i = dx_i/dw, Z_i = [S_i; du_i/dw] and
        # mu_i = dJ_T/dx_i (mu_i = grad l_i + A_i' mu_{i+1}),
        # d2J_T/dw2 = sum_i 2 K1 [T_i > ref] S_i[T]' S_i[T]
        #           + sum_i Z_i' d2(mu_{i+1}' phi_i)/dz2 Z_i   (the second-order part).
        # Of d2(mu' phi)/dz2 only the blocks involving u are formed: the state-state block
        # (temperature-dependent properties) is below 0.1 % of the Hessian (tests) and would
        # triple the cost. The gradient is exact, so the SQP's fixed point is too.
        x, s_mat = x0, ca.MX(N_X, self.n_w)
        states, sens, a_mats, z_mats = [x0], [s_mat], [], []
        for i in range(self.p):
            u_i, du_dw = move(i)
            z_mats.append(ca.vertcat(s_mat, du_dw))
            x, jac = phi_jac(x, d_of(i), u_i)
            a_mats.append(jac[:, :N_X])
            s_mat = jac[:, :N_X] @ s_mat + jac[:, N_X:] @ du_dw
            states.append(x)
            sens.append(s_mat)
        e_t = ca.DM.zeros(N_X)
        e_t[T_CL1] = 1
        j_t, hess, hess_exact = 0, ca.diag(e_hess), ca.diag(e_hess_exact)
        mu = ca.MX.zeros(N_X)
        for i in range(self.p, -1, -1):
            excess = ca.fmax(states[i][T_CL1] - t_ref, 0)
            j_t += k1 * excess**2
            if i == 0:
                break  # the measured state: constant
            grad_l = 2 * k1 * excess * e_t
            mu = grad_l if i == self.p else grad_l + a_mats[i].T @ mu
            row = sens[i][T_CL1, :]
            gn = 2 * k1 * (states[i][T_CL1] > t_ref) * (row.T @ row)
            z_i, du_dw = z_mats[i - 1], move(i - 1)[1]
            args_i = (states[i - 1], d_of(i - 1), move(i - 1)[0], mu)
            h_zu = phi_hess(*args_i)  # (7, 2)
            cross = z_i.T @ h_zu @ du_dw
            hess += gn + cross + cross.T - du_dw.T @ h_zu[N_X:, :] @ du_dw
            hess_exact += gn + z_i.T @ phi_hess_full(*args_i) @ z_i
        grad = e_grad + 2 * k1 * ca.sum2(ca.horzcat(*[
            ca.fmax(states[i][T_CL1] - t_ref, 0) * sens[i][T_CL1, :].T
            for i in range(1, self.p + 1)]))
        args, names = [w, x0, d], ["w", "x0", "d"]
        return OCPFunctions(
            cost=ca.Function("nmpc_cost", args, [j_total], names, ["j"]),
            grad=ca.Function("nmpc_grad", args, [j_total, ca.gradient(j_total, w)], names,
                             ["j", "g"]),
            sqp=ca.Function("nmpc_sqp", args, [j_t + e_val, grad, ca.densify(hess)], names,
                            ["j", "g", "h"]),
            sqp_exact=ca.Function("nmpc_sqp_exact", args, [j_t + e_val, grad,
                                                            ca.densify(hess_exact)],
                                  names, ["j", "g", "h"]),
            predict=ca.Function("nmpc_predict", args, [xs], names, ["x"]),
            phi=phi, w=w, x0=x0, d=d, j=j_total,
        )

    def cost_rpm(self, moves_rpm, x0, preview) -> float:
        """The cost J of moves (c, 2) in rpm from state ``x0`` with a 1 Hz ``preview``."""
        return float(self.functions.cost(self.to_w(moves_rpm), x0, self.disturbance_grid(preview)))

    def predict_rpm(self, moves_rpm, x0, preview) -> np.ndarray:
        """Predicted states (p + 1, 5) on the T_s grid for moves (c, 2) in rpm."""
        out = self.functions.predict(self.to_w(moves_rpm), x0, self.disturbance_grid(preview))
        return np.asarray(out).T


def _averaging_matrix(ts_s: float, p: int, n_sub: int, preview_s: int) -> np.ndarray:
    """(p n_sub, preview_s) weights: substep means of 1 Hz samples, each held for its second."""
    h = ts_s / n_sub
    mat = np.zeros((p * n_sub, preview_s))
    for k in range(p * n_sub):
        a, b = k * h, (k + 1) * h
        for r in range(int(math.floor(a)), min(int(math.ceil(b)), preview_s)):
            mat[k, r] = max(0.0, min(b, r + 1) - max(a, r)) / h
    return mat
