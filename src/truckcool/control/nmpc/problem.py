"""The optimal control problem of the paper's NMPC (Eqs. 35-36), condensed, validated once.

The problem is kept apart from the solvers that run it (:mod:`.solvers`, :mod:`.reference`), the
way acados separates ``AcadosOcp`` from its solver. It is built from the model's own CasADi
expressions (:func:`truckcool.thermal.model`, the Rosenbrock interval of
:func:`truckcool.thermal.integrator.substeps_expr`, the actuator powers of
:mod:`truckcool.actuators`).

The CasADi functions depend on the structure only (T_s, horizons, substeps:
:func:`ocp_functions`, cached in-process, compiled once and cached on disk); the controller
model's circuit parameters ``p`` and the settings ``q`` (weights, reference, actuator ranges and
power coefficients, :data:`SETTINGS_NAMES`) are runtime inputs, so a model-mismatch study or a
new weight set reuses the compiled code. The actuator ranges are those of
:class:`truckcool.params.ActuatorParams`.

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
* **Constraints**: boxes on every move, rate limits ``|u_j - u_{j-1}| <= d_max`` as linear
  constraints for j >= 1; the limit of the first move against the previously applied command is
  a box (:meth:`NMPCProblem.first_move_box`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from types import SimpleNamespace

import casadi as ca
import numpy as np

from truckcool.actuators import fan_power_expr, pump_power_expr
from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.control.cost import energy_term, temperature_term
from truckcool.control.nmpc.config import NMPCConfig
from truckcool.params import ActuatorParams, Params
from truckcool.thermal import model
from truckcool.thermal.circuit import N_X, STATE_INDEX
from truckcool.thermal.integrator import substeps_expr

T_CL1 = STATE_INDEX["t_cl1_c"]
N_D = len(DISTURBANCE_NAMES)
FAN, PUMP = 0, 1


SETTINGS_NAMES: tuple[str, ...] = (
    "k1", "k2", "t_ref_c", "n_fan_min_rpm", "n_pump_min_rpm", "fan_range_rpm", "pump_range_rpm",
    "fan_c3_w", "fan_c2_w", "fan_c1_w", "fan_sets", "n_fan_rated_rpm", "pump_c1_w_per_rpm",
    "pump_c3_w_per_rpm3")
"""Layout of the settings vector ``q``, the OCP's runtime input besides the circuit parameters
``p``: the weights and reference, the actuator ranges that scale the variables, and the
:class:`~truckcool.params.ActuatorParams` fields of the power expressions."""
_POWER_FIELDS = SETTINGS_NAMES[7:]


def settings_vector(config: NMPCConfig, actuators: ActuatorParams) -> np.ndarray:
    """The settings vector ``q`` (layout :data:`SETTINGS_NAMES`) of a configuration."""
    lb, ub = actuators.lb_rpm, actuators.ub_rpm
    rng = ub - lb
    return np.array([config.k1, config.k2, config.t_ref_c, lb[FAN], lb[PUMP], rng[FAN],
                     rng[PUMP], *(float(getattr(actuators, n)) for n in _POWER_FIELDS)])


@dataclass(frozen=True)
class OCPFunctions:
    """CasADi functions of the condensed problem; all take ``(w, x0, d, p, q)``.

    ``d`` is the (5, p * substeps) disturbance grid, ``p`` the controller model's circuit
    parameter vector (:meth:`~truckcool.params.ParamsBase.to_vector`), ``q`` the settings
    vector (:func:`settings_vector`): runtime inputs, so one build serves every parameter set,
    weight and actuator range of a structure. ``cost -> J``; ``grad -> (J, grad J)`` (reverse
    mode); ``sqp -> (J, grad J, H)`` with H the Hessian less the state-state curvature of the
    intervals (see :func:`ocp_functions`) and with the energy's diagonal floored at zero (the
    fan polynomial is concave below 8.7 % speed); ``sqp_exact`` the same with the exact Hessian
    (full interval curvature, energy not floored); ``predict -> X`` (5, p + 1) on the T_s grid;
    ``phi(x, d_i, u_i, p)`` one sample interval (for peers that build their own
    transcription); ``w, x0, d, p, q, j``: the symbols and the cost expression.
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
    p: ca.MX
    q: ca.MX
    j: ca.MX


class NMPCProblem:
    """The NMPC's optimal control problem for one configuration and one (controller) model.

    Parameters
    ----------
    config : NMPCConfig
        Horizons, weights, rates, substeps.
    params : Params
        The controller's model parameters (may differ from the plant's) and the actuators
        (their ranges bound and scale the moves).

    The CasADi functions depend only on the structure (T_s, horizons, substeps) and are shared
    by every problem of that structure (:func:`ocp_functions`); the parameters and settings
    are their inputs ``p`` (:attr:`p_circuit`) and ``q`` (:attr:`q_settings`).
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
        act = self.params.actuators
        self.lb_rpm = act.lb_rpm
        self.ub_rpm = act.ub_rpm
        self.range_rpm = self.ub_rpm - self.lb_rpm
        self.rate_rpm = np.array([cfg.d_fan_max_rpm, cfg.d_pump_max_rpm])
        self.averaging = _averaging_matrix(cfg.ts_s, self.p, self.n_sub, self.preview_s)
        self.a_rate, self.rate_w = self._rate_constraints()
        self.p_circuit = self.params.circuit.to_vector()
        self.q_settings = settings_vector(cfg, act)
        self.functions = ocp_functions(*self.structure)

    @property
    def structure(self) -> tuple[float, int, int, int]:
        """What the compiled functions depend on: (ts_s, prediction_horizon, control_horizon,
        prediction_substeps)."""
        return (float(self.config.ts_s), self.p, self.c, self.n_sub)

    def args(self, w, x0, d) -> tuple:
        """The full argument tuple ``(w, x0, d, p, q)`` of the OCP functions."""
        return (w, x0, d, self.p_circuit, self.q_settings)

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
        return rate_matrix(self.c), np.tile(self.rate_rpm / self.range_rpm, self.c - 1)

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

    def cost_rpm(self, moves_rpm, x0, preview) -> float:
        """The cost J of moves (c, 2) in rpm from state ``x0`` with a 1 Hz ``preview``."""
        return float(self.functions.cost(*self.args(self.to_w(moves_rpm), x0,
                                                    self.disturbance_grid(preview))))

    def predict_rpm(self, moves_rpm, x0, preview) -> np.ndarray:
        """Predicted states (p + 1, 5) on the T_s grid for moves (c, 2) in rpm."""
        out = self.functions.predict(*self.args(self.to_w(moves_rpm), x0,
                                                self.disturbance_grid(preview)))
        return np.asarray(out).T


# ----- symbolic problem: built once per structure
@lru_cache(maxsize=8)
def _interval_functions(ts_s: float, n_sub: int) -> tuple[ca.Function, ...]:
    """One sample interval (substeps with their own disturbances, the move held).

    ``phi(x, d, u, p) -> x_next``, ``phi_jac(x, d, u, p) -> (x_next, [dx_next/dx,
    dx_next/du])``, ``phi_hess(x, d, u, p, lam) -> d2(lam' x_next)/d(x, u)du`` (7 x 2) and
    ``phi_hess_full`` (7 x 7), SX. The whole horizon calls these p times, so generated code
    holds one copy of the interval and the compile stays short.
    """
    x = ca.SX.sym("x", N_X)
    d = ca.SX.sym("d", N_D, n_sub)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", model().p.numel())
    xk = substeps_expr(x, ca.vertcat(d, ca.repmat(u, 1, n_sub)), p, ts_s, n_sub)
    opts = {"cse": True}
    z = ca.vertcat(x, u)
    phi = ca.Function("nmpc_phi", [x, d, u, p], [xk], opts)
    phi_jac = ca.Function("nmpc_phi_jac", [x, d, u, p], [xk, ca.jacobian(xk, z)], opts)
    lam = ca.SX.sym("lam", N_X)
    # Columns of d2(lam' phi)/dz2 along u only (forward-over-reverse in 2 directions, a
    # third of the full 7 x 7 Hessian's cost); the state-state block is left out.
    hess_zu = ca.jacobian(ca.gradient(ca.dot(lam, xk), z), u)
    phi_hess = ca.Function("nmpc_phi_hess_zu", [x, d, u, p, lam], [ca.densify(hess_zu)], opts)
    hess_full = ca.hessian(ca.dot(lam, xk), z)[0]
    phi_hess_full = ca.Function("nmpc_phi_hess", [x, d, u, p, lam], [ca.densify(hess_full)],
                                opts)
    return phi, phi_jac, phi_hess, phi_hess_full


def _energy_function(ts_s: float, p: int, c: int) -> ca.Function:
    """``energy(w, q) -> (E, grad E, diag Hessian floored at 0, diag Hessian)``: the K2 term."""
    n_w = 2 * c
    w = ca.SX.sym("w", n_w)
    q = ca.SX.sym("q", len(SETTINGS_NAMES))
    k2, lb, rng = q[1], q[3:5], q[5:7]
    act = SimpleNamespace(**{n: q[SETTINGS_NAMES.index(n)] for n in _POWER_FIELDS})
    # Term i takes the move of step min(i, c-1); terms c-1..p all take the held move.
    counts = [1.0] * (c - 1) + [float(p - c + 2)]
    energy = 0
    for j in range(c):
        n_fan = lb[FAN] + w[2 * j] * rng[FAN]
        n_pump = lb[PUMP] + w[2 * j + 1] * rng[PUMP]
        power_w = fan_power_expr(n_fan, act) + pump_power_expr(n_pump, act)
        energy += counts[j] * energy_term(ts_s * power_w, k2)
    # Separable per variable, so the Hessian is diagonal; floored at zero because the fan
    # polynomial is concave below 8.7 % speed and the QP must stay convex.
    h_diag = ca.diag(ca.hessian(energy, w)[0])
    return ca.Function("nmpc_energy", [w, q], [energy, ca.gradient(energy, w),
                                               ca.fmax(h_diag, 0), h_diag])


@lru_cache(maxsize=8)
def ocp_functions(ts_s: float, p: int, c: int, n_sub: int) -> OCPFunctions:
    """The OCP functions of one structure (T_s, prediction horizon p, control horizon c,
    substeps per sample); cached, so every :class:`NMPCProblem` of that structure shares them
    (and their compiled code) whatever its parameters, weights and actuator ranges."""
    phi, phi_jac, phi_hess, phi_hess_full = _interval_functions(ts_s, n_sub)
    energy_fn = _energy_function(ts_s, p, c)
    n_w = 2 * c
    w = ca.MX.sym("w", n_w)
    x0 = ca.MX.sym("x0", N_X)
    d = ca.MX.sym("d", N_D, p * n_sub)
    pc = ca.MX.sym("p", model().p.numel())
    q = ca.MX.sym("q", len(SETTINGS_NAMES))
    k1, t_ref, lb, rng = q[0], q[2], q[3:5], q[5:7]

    def move(i):
        j = min(i, c - 1)
        pick = ca.DM(2, n_w)  # du_i/dw = diag(range) pick
        pick[0, 2 * j], pick[1, 2 * j + 1] = 1.0, 1.0
        return lb + w[2 * j:2 * j + 2] * rng, ca.diag(rng) @ pick

    def d_of(i):
        return d[:, i * n_sub:(i + 1) * n_sub]

    e_val, e_grad, e_hess, e_hess_exact = energy_fn(w, q)
    # Cost alone (line search, prediction, IPOPT).
    x, xs = x0, [x0]
    for i in range(p):
        x = phi(x, d_of(i), move(i)[0], pc)
        xs.append(x)
    xs = ca.horzcat(*xs)
    # the cost of Eq. 35, written once (truckcool.control.cost) for the NMPC and every run's J
    j_total = ca.sum2(temperature_term(xs[T_CL1, :], k1, t_ref, fmax=ca.fmax)) + e_val

    # Cost, exact gradient and Hessian by forward sensitivities and a backward adjoint
    # sweep: with x_{i+1} = phi_i(x_i, u_i), S_i = dx_i/dw, Z_i = [S_i; du_i/dw] and
    # mu_i = dJ_T/dx_i (mu_i = grad l_i + A_i' mu_{i+1}),
    # d2J_T/dw2 = sum_i 2 K1 [T_i > ref] S_i[T]' S_i[T]
    #           + sum_i Z_i' d2(mu_{i+1}' phi_i)/dz2 Z_i   (the second-order part).
    # Of d2(mu' phi)/dz2 only the blocks involving u are formed: leaving out the state-state
    # block (temperature-dependent properties) changes the Hessian by 0.15-0.3 % of its norm
    # (tests/test_nmpc_problem.py bounds it at 0.5 %) and saves two thirds of its cost. The
    # gradient is exact, so the SQP's fixed point is too.
    x, s_mat = x0, ca.MX(N_X, n_w)
    states, sens, a_mats, z_mats = [x0], [s_mat], [], []
    for i in range(p):
        u_i, du_dw = move(i)
        z_mats.append(ca.vertcat(s_mat, du_dw))
        x, jac = phi_jac(x, d_of(i), u_i, pc)
        a_mats.append(jac[:, :N_X])
        s_mat = jac[:, :N_X] @ s_mat + jac[:, N_X:] @ du_dw
        states.append(x)
        sens.append(s_mat)
    e_t = ca.DM.zeros(N_X)
    e_t[T_CL1] = 1
    j_t, hess, hess_exact = 0, ca.diag(e_hess), ca.diag(e_hess_exact)
    mu = ca.MX.zeros(N_X)
    for i in range(p, -1, -1):
        excess = ca.fmax(states[i][T_CL1] - t_ref, 0)
        j_t += temperature_term(states[i][T_CL1], k1, t_ref, fmax=ca.fmax)
        if i == 0:
            break  # the measured state: constant
        grad_l = 2 * k1 * excess * e_t
        mu = grad_l if i == p else grad_l + a_mats[i].T @ mu
        row = sens[i][T_CL1, :]
        gn = 2 * k1 * (states[i][T_CL1] > t_ref) * (row.T @ row)
        z_i, du_dw = z_mats[i - 1], move(i - 1)[1]
        args_i = (states[i - 1], d_of(i - 1), move(i - 1)[0], pc, mu)
        h_zu = phi_hess(*args_i)  # (7, 2)
        cross = z_i.T @ h_zu @ du_dw
        hess += gn + cross + cross.T - du_dw.T @ h_zu[N_X:, :] @ du_dw
        hess_exact += gn + z_i.T @ phi_hess_full(*args_i) @ z_i
    grad = e_grad + 2 * k1 * ca.sum2(ca.horzcat(*[
        ca.fmax(states[i][T_CL1] - t_ref, 0) * sens[i][T_CL1, :].T
        for i in range(1, p + 1)]))
    args, names = [w, x0, d, pc, q], ["w", "x0", "d", "p", "q"]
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
        phi=phi, w=w, x0=x0, d=d, p=pc, q=q, j=j_total,
    )


def rate_matrix(c: int) -> np.ndarray:
    """(2 (c - 1), 2 c) rows w_j - w_{j-1}, j = 1..c-1, for both actuators."""
    n_w = 2 * c
    rows = []
    for j in range(1, c):
        for a in (FAN, PUMP):
            r = np.zeros(n_w)
            r[2 * j + a], r[2 * (j - 1) + a] = 1.0, -1.0
            rows.append(r)
    return np.array(rows).reshape(-1, n_w)


def _averaging_matrix(ts_s: float, p: int, n_sub: int, preview_s: int) -> np.ndarray:
    """(p n_sub, preview_s) weights: substep means of 1 Hz samples, each held for its second."""
    h = ts_s / n_sub
    mat = np.zeros((p * n_sub, preview_s))
    for k in range(p * n_sub):
        a, b = k * h, (k + 1) * h
        for r in range(int(math.floor(a)), min(int(math.ceil(b)), preview_s)):
            mat[k, r] = max(0.0, min(b, r + 1) - max(a, r)) / h
    return mat
