"""The whole-cycle optimum: the best any controller could do with the whole cycle known.

One optimal control problem over the whole run, with perfect knowledge of every disturbance:
the NMPC's stage cost (:func:`truckcool.control.cost.stage_cost`, Eq. 35) with its weights and
reference, its actuator ranges (:class:`truckcool.params.ActuatorParams`) and rate limits, and
moves held for ``T_s`` (10 s), the first one rate-limited against the simulator's initial
command (:meth:`truckcool.control.nmpc.problem.NMPCProblem.first_move_box`). The model is the
plant's own (``[circuit]``, not ``[controller_circuit]``): the optimum knows the truth.

Transcription (direct multiple shooting on the ``T_s`` grid):

* **Variables**, per interval ``k = 0..N-1`` in stage order: the move ``u_k`` (scaled to [0, 1]
  over each actuator's range, as the NMPC scales it) and, for ``k >= 1``, the state ``x_k`` at
  the interval's start (``x_0`` is the run's initial state, a constant).
* **Dynamics**: ``x_{k+1} = Phi(x_k, D_k, u_k)``, ``Phi`` = ``T_s`` of the plant's own 1 s
  Rosenbrock steps (:func:`truckcool.thermal.integrator.substeps_expr`, one substep per
  second, each second with its own 1 Hz disturbances ``D_k``), so the replay through the
  simulator reproduces the states to round-off.
* **Cost**: ``sum_k K1 max(T_cl1(x_k) - T_ref, 0)^2 + K2 L_k (P_fan + P_pump)(u_k)`` with
  ``L_k`` the interval's length in seconds (the last interval may be shorter): exactly
  :func:`truckcool.control.cost.closed_loop_cost` of the replayed run. The state at the end
  of the run enters no stage, so the last interval has no dynamics.
* **Constraints**: boxes, ``|u_k - u_{k-1}| <= d_max`` (linear), the first move's box.

Solved by IPOPT (MUMPS, adaptive barrier) with exact gradients and Jacobians and a Lagrangian
Hessian that is exact or (default) leaves out the state-state block of the intervals'
curvature, as the NMPC's SQP does. The interval's value, Jacobian and curvature are one
function each (the 1 s step rolled with ``mapaccum``), compiled once
(:func:`truckcool.codegen.library`, disk-cached) and mapped over the intervals; the NLP's
sparse derivatives are assembled from their blocks, so one iteration costs a few compiled
interval evaluations per interval and one sparse factorisation.
:class:`OptimumController` replays the solution through the simulator like any controller.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from truckcool.actuators import fan_power_expr, pump_power_expr
from truckcool.codegen import library
from truckcool.control.base import DISTURBANCE_NAMES, Command, Controller, Measurement
from truckcool.control.cost import energy_term, temperature_term
from truckcool.control.nmpc.config import NMPCConfig
from truckcool.control.nmpc.problem import SETTINGS_NAMES, NMPCProblem, settings_vector
from truckcool.control.nmpc.solvers import SolveError
from truckcool.params import Params
from truckcool.thermal.circuit import N_X, STATE_INDEX, model
from truckcool.thermal.integrator import substeps_expr

N_D = len(DISTURBANCE_NAMES)
T_CL1 = STATE_INDEX["t_cl1_c"]
N_Z = N_X + 2  # one interval's variables (state, move)


class _CompiledOnDemand(dict):
    """The interval functions by name, each compiled on first use (a fresh clone compiles
    only what its Hessian option needs); ``<name>_uncompiled`` gives the symbolic one."""

    def __init__(self, symbolic: dict[str, ca.Function]):
        super().__init__()
        self._symbolic = symbolic

    def __missing__(self, key: str) -> ca.Function:
        if key.endswith("_uncompiled"):
            return self._symbolic[key.removesuffix("_uncompiled")]
        self[key] = fun = _compiled_fd(self._symbolic[key])
        return fun


@lru_cache(maxsize=4)
def interval_functions(ts_steps: int) -> dict[str, ca.Function]:
    """Functions of one ``ts_steps``-second interval of the plant's 1 s step (compiled on use).

    ``phi(x, D, u, p, q) -> x_next`` with ``D`` (5, ts_steps) the 1 Hz disturbances and ``u``
    the scaled move; ``jac(x, D, u, p, q) -> d x_next / d(x, u)`` (5 x 7);
    ``hess(x, D, u, p, q, lam) -> d2 (lam' x_next) / d(x, u)^2`` (7 x 7, dense);
    ``stage(x, u, q, len_s) -> (l, grad l (7), hess l (7 x 7))``: the stage cost of Eq. 35.
    The interval is the plant's one-second step rolled ``ts_steps`` times (``mapaccum``), so
    the generated code holds one copy of the step and compiles in well under a minute.
    """
    xs, us, ps = (ca.SX.sym("x", N_X), ca.SX.sym("u", N_X + 2), ca.SX.sym("p", model().p.numel()))
    step_1s = ca.Function("opt_step_1s", [xs, us, ps], [substeps_expr(xs, us, ps, 1.0, 1)],
                          {"cse": True})
    x, d, u = ca.MX.sym("x", N_X), ca.MX.sym("d", N_D, ts_steps), ca.MX.sym("u", 2)
    p, q = ca.MX.sym("p", model().p.numel()), ca.MX.sym("q", len(SETTINGS_NAMES))
    lam = ca.MX.sym("lam", N_X)
    lb, rng = q[3:5], q[5:7]
    n_rpm = lb + u * rng
    # the plant's own step: one Rosenbrock substep per second, the move held
    x_next = step_1s.mapaccum("opt_roll", ts_steps)(
        x, ca.vertcat(d, ca.repmat(n_rpm, 1, ts_steps)), p)[:, -1]
    z = ca.vertcat(x, u)
    h_zu = ca.jacobian(ca.gradient(ca.dot(lam, x_next), z), u)  # (7, 2)
    fns = {
        "phi": ca.Function("opt_phi", [x, d, u, p, q], [x_next]),
        "jac": ca.Function("opt_phi_jac", [x, d, u, p, q], [ca.densify(ca.jacobian(x_next, z))]),
        "hess": ca.Function("opt_phi_hess", [x, d, u, p, q, lam],
                            [ca.densify(ca.hessian(ca.dot(lam, x_next), z)[0])]),
        # without the state-state block: the columns along u only (two directions, not seven)
        "hess_u": ca.Function("opt_phi_hess_u", [x, d, u, p, q, lam], [ca.densify(ca.blockcat(
            [[ca.MX.zeros(N_X, N_X), h_zu[:N_X, :]], [h_zu[:N_X, :].T, h_zu[N_X:, :]]]))]),
        "stage": _stage_function(),
    }
    return _CompiledOnDemand(fns)


def _compiled_fd(fun: ca.Function) -> ca.Function:
    """``fun`` compiled (:func:`truckcool.codegen.library`), declaring finite differences.

    IPOPT's set-up differentiates the NLP's own expressions once to build a graph it never
    evaluates (``calc_lam_*`` off; the solve takes every derivative from :meth:`OptimumProblem.
    nlp_functions`), and a compiled function without derivatives would stop it there.
    """
    lib = library(fun)
    return fun if lib is None else ca.external(fun.name(), str(lib), {"enable_fd": True})


def _stage_function() -> ca.Function:
    """``stage(x, u, q, len_s) -> (l, grad l, hess l)`` over z = (x, u): Eq. 35's stage."""
    x, u = ca.SX.sym("x", N_X), ca.SX.sym("u", 2)
    q, length_s = ca.SX.sym("q", len(SETTINGS_NAMES)), ca.SX.sym("len_s")
    k1, k2, t_ref, lb, rng = q[0], q[1], q[2], q[3:5], q[5:7]
    n_rpm = lb + u * rng
    act = _Fields({n: q[SETTINGS_NAMES.index(n)] for n in SETTINGS_NAMES[7:]})
    power_w = fan_power_expr(n_rpm[0], act) + pump_power_expr(n_rpm[1], act)
    stage = (temperature_term(x[T_CL1], k1, t_ref, fmax=ca.fmax)
             + energy_term(length_s * power_w, k2))
    hess_l, grad_l = ca.hessian(stage, ca.vertcat(x, u))
    return ca.Function("opt_stage", [x, u, q, length_s],
                       [stage, ca.densify(grad_l), ca.densify(hess_l)], {"cse": True})


class _Fields:
    """Attribute access to the power coefficients inside the settings vector."""

    def __init__(self, values: dict[str, Any]):
        self.__dict__.update(values)


@dataclass
class OptimumSolution:
    """The solved whole-cycle OCP.

    Attributes
    ----------
    moves_rpm : numpy.ndarray, shape (N, 2)
        The optimal [fan, pump] command of every interval, rpm.
    states_c : numpy.ndarray, shape (N, 5)
        The predicted state at the start of every interval (row 0: the initial state), degC.
    j_total : float
        The optimal cost (Eq. 35 summed over the run).
    status : str
        IPOPT's return status.
    iterations : int
    solve_s : float
        Wall time of the solve (set-up and IPOPT), s.
    timings_s : dict
        ``setup_s`` (NLP build) and IPOPT's wall times by function (``nlp_hess_l``,
        ``nlp_jac_g``, ..., ``total``), s.
    """

    moves_rpm: np.ndarray
    states_c: np.ndarray
    j_total: float
    status: str
    iterations: int
    solve_s: float
    timings_s: dict[str, float]

    def summary(self) -> dict[str, Any]:
        """The solve's figures under the run summary's ``optimum_*`` keys."""
        return {"optimum_status": self.status, "optimum_iterations": self.iterations,
                "optimum_solve_s": self.solve_s, "optimum_j_predicted": self.j_total}


class OptimumProblem:
    """The whole-cycle OCP of one run: disturbances, initial state, configuration.

    Parameters
    ----------
    d : numpy.ndarray, shape (n, 5)
        The run's 1 Hz disturbances (``DISTURBANCE_NAMES`` order), ``n - 1`` one-second
        intervals.
    x0_c : array_like, shape (5,)
        Initial state, degC.
    nmpc : NMPCConfig
        Weights, reference, sample time and rate limits (those of the NMPC it is compared to).
    params : Params
        The plant's circuit and the actuators.
    hessian : {"no-state-curvature", "exact"}
        The Lagrangian Hessian given to IPOPT: exact, or (default) without the state-state
        block of the intervals' curvature, as the NMPC's SQP (the columns along the move need
        two directional derivatives instead of seven; on Long Haul the same optimum to 1e-9
        in 19 iterations instead of 18, 2.4x less time in the Hessian). Gradients and
        Jacobians are exact either way, so the solution satisfies the exact KKT conditions.
    threads : int
        Threads that evaluate the intervals' Jacobians and curvatures (the same numbers on
        any number; 2 threads: Long Haul 6.3 -> 3.5 s on this 2-core machine).
    """

    def __init__(self, d: np.ndarray, x0_c, nmpc: NMPCConfig, params: Params,
                 hessian: str = "no-state-curvature", threads: int = 1):
        if int(threads) < 1:
            raise ValueError(f"threads must be at least 1, got {threads}")
        # the intervals' Jacobians and curvatures are independent: evaluated on threads
        self._parallel = ("serial",) if int(threads) == 1 else ("thread", int(threads))
        if hessian not in ("exact", "no-state-curvature", "gauss-newton"):
            raise ValueError(f"hessian must be 'exact' or 'no-state-curvature', got {hessian!r}")
        self.hessian = hessian
        self.d = np.asarray(d, float)
        self.x0 = np.asarray(x0_c, float).reshape(N_X)
        self.nmpc, self.params = nmpc, params
        self.ts = int(round(nmpc.ts_s))
        n_int = self.d.shape[0] - 1
        if n_int < 1:
            raise ValueError("the run needs at least one 1 s interval")
        self.n = -(-n_int // self.ts)  # intervals, the last one possibly shorter
        self.length_s = np.full(self.n, float(self.ts))
        self.length_s[-1] = n_int - self.ts * (self.n - 1)
        # the NMPC's own ranges, scaling, rate limits and first-move box
        self.ocp = NMPCProblem(nmpc.model_copy(update={"prediction_horizon": 1,
                                                       "control_horizon": 1}), params)
        self.rate_w = self.ocp.rate_rpm / self.ocp.range_rpm
        self.p = params.circuit.to_vector()
        self.q = settings_vector(nmpc, params.actuators)
        self.fns = interval_functions(self.ts)
        # D_k of the intervals with dynamics (k = 0..N-2): (5, ts * (N-1))
        self.d_grid = self.d[: self.ts * (self.n - 1)].T.copy()

    # ----- variable layout: w = [u_0, x_1, u_1, x_2, u_2, ..., x_{N-1}, u_{N-1}]
    @property
    def n_w(self) -> int:
        """Number of decision variables: the first move, then a state and a move per interval."""
        return 2 + (self.n - 1) * N_Z

    def u_index(self) -> np.ndarray:
        """(N, 2) positions of the moves in ``w``."""
        return np.vstack([np.arange(2)] + [2 + (k - 1) * N_Z + N_X + np.arange(2)
                                           for k in range(1, self.n)])

    def x_index(self) -> np.ndarray:
        """(N - 1, 5) positions of the states x_1..x_{N-1} in ``w``."""
        return np.array([2 + (k - 1) * N_Z + np.arange(N_X) for k in range(1, self.n)],
                        int).reshape(-1, N_X)

    def pack(self, moves_w: np.ndarray, states_c: np.ndarray) -> np.ndarray:
        """``w`` from scaled moves (N, 2) and node states (N, 5) (row 0 ignored)."""
        w = np.empty(self.n_w)
        w[self.u_index()] = moves_w
        w[self.x_index()] = states_c[1:]
        return w

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(scaled moves (N, 2), node states (N, 5) with the initial state first)."""
        w = np.asarray(w, float).ravel()
        return w[self.u_index()], np.vstack([self.x0, w[self.x_index()]])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Boxes of ``w``: moves in [0, 1] (first rate-limited from the initial command)."""
        lbw, ubw = np.full(self.n_w, -np.inf), np.full(self.n_w, np.inf)
        ui = self.u_index()
        lbw[ui], ubw[ui] = 0.0, 1.0
        first_lo, first_hi = self.ocp.first_move_box(self.initial_command_rpm())
        lbw[ui[0]], ubw[ui[0]] = first_lo[:2], first_hi[:2]
        return lbw, ubw

    def initial_command_rpm(self) -> np.ndarray:
        """The command the simulator applies before the first sample (least cooling)."""
        act = self.params.actuators
        return np.array(act.clip_rpm(0.0, 0.0))

    # ----- the NLP
    def _blocks(self):
        """Symbols and the mapped interval evaluations the NLP's functions share."""
        n, w = self.n, ca.MX.sym("w", self.n_w)
        ui, xi = self.u_index(), self.x_index()
        u_all = ca.reshape(w[ui.ravel().tolist()], 2, n)
        x_nodes = ca.reshape(w[xi.ravel().tolist()], N_X, n - 1) if n > 1 else ca.MX(N_X, 0)
        x_all = ca.horzcat(ca.DM(self.x0), x_nodes)
        fns = self.fns
        p, q = ca.DM(self.p), ca.DM(self.q)
        lengths = ca.DM(self.length_s).T
        stage_l, stage_g, stage_h = fns["stage"].map(n, "serial")(x_all, u_all, q, lengths)
        if n > 1:
            d_grid = ca.DM(self.d_grid)
            x_prev, u_prev = x_all[:, : n - 1], u_all[:, : n - 1]
            phi = fns["phi"].map(n - 1, "serial")(x_prev, d_grid, u_prev, p, q)
            dyn = (x_nodes - phi, (x_prev, d_grid, u_prev, p, q))
        else:
            dyn = None
        return w, u_all, stage_l, stage_g, stage_h, dyn

    def nlp_functions(self) -> tuple[dict, dict]:
        """The NLP dict and IPOPT's ``grad_f``, ``jac_g`` and ``hess_lag`` (exact, sparse).

        Constraint order: the dynamics gaps ``x_{k+1} - Phi_k`` (5 each, k = 0..N-2), then the
        rate rows ``u_k - u_{k-1}`` (2 each, k = 1..N-1).
        """
        n = self.n
        w, u_all, stage_l, stage_g, stage_h, dyn = self._blocks()
        ui, xi = self.u_index(), self.x_index()
        f = ca.sum2(stage_l)
        rate = ca.vec(u_all[:, 1:] - u_all[:, :-1]) if n > 1 else ca.MX(0, 1)
        g = ca.vertcat(ca.vec(dyn[0]) if dyn else ca.MX(0, 1), rate)
        n_dyn = N_X * (n - 1)
        # gradient of f: stage 0 only through u_0 (x_0 is a constant); w is stage-ordered
        # ([u_0, (x_k, u_k) for k >= 1]), so the stage gradients are in w's order
        order = np.concatenate([[N_X, N_X + 1]] + [np.arange(N_Z) + N_Z * k
                                                   for k in range(1, n)])
        grad_f = ca.vec(stage_g)[order.tolist()]
        # Jacobian of g from triplets (row, col, source index into vals)
        rows, cols, src = [], [], []
        n_jac = N_X * N_Z * (n - 1)
        one, minus_one = n_jac, n_jac + 1
        if dyn:
            jac = self.fns["jac"].map(n - 1, *self._parallel)(*dyn[1])  # (5, 7 (N-1))
            vals = ca.vertcat(-ca.vec(jac), 1.0, -1.0)
            for k in range(n - 1):
                r0 = N_X * k
                zcols = (np.concatenate([xi[k - 1], ui[k]]) if k >= 1
                         else np.concatenate([np.full(N_X, -1), ui[0]]))
                for j in range(N_Z):
                    if zcols[j] < 0:
                        continue
                    for i in range(N_X):
                        rows.append(r0 + i), cols.append(zcols[j])
                        src.append(N_X * N_Z * k + N_X * j + i)
                for i in range(N_X):
                    rows.append(r0 + i), cols.append(xi[k][i]), src.append(one)
            for k in range(1, n):
                for a in range(2):
                    r = n_dyn + 2 * (k - 1) + a
                    rows += [r, r]
                    cols += [ui[k][a], ui[k - 1][a]]
                    src += [one, minus_one]
        else:
            vals = ca.MX(ca.DM([1.0, -1.0]))
        jac_g = _sparse(vals, rows, cols, src, g.numel(), self.n_w)
        # Hessian of the Lagrangian: block diagonal, one 7 x 7 block per stage (2 x 2 first)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", g.numel())
        blocks = lam_f * stage_h  # (7, 7 N)
        if dyn and self.hessian != "gauss-newton":
            lam_dyn = ca.reshape(lam_g[:n_dyn], N_X, n - 1)
            h_fn = self.fns["hess" if self.hessian == "exact" else "hess_u"]
            h_dyn = h_fn.map(n - 1, *self._parallel)(*dyn[1], lam_dyn)
            blocks = blocks - ca.horzcat(h_dyn, ca.MX.zeros(N_Z, N_Z))
        rows, cols, src = [], [], []
        for k in range(n):
            base = 0 if k == 0 else 2 + (k - 1) * N_Z
            first = N_X if k == 0 else 0
            for j in range(first, N_Z):
                for i in range(first, j + 1):
                    rows.append(base + i - first), cols.append(base + j - first)
                    src.append(N_Z * N_Z * k + N_Z * j + i)
        hess = _sparse(ca.vec(blocks), rows, cols, src, self.n_w, self.n_w)
        x_names = ["x", "p"]
        par = ca.MX.sym("p", 0)
        fns = {
            "grad_f": ca.Function("opt_grad_f", [w, par], [f, grad_f], x_names,
                                  ["f", "grad_f_x"]),
            "jac_g": ca.Function("opt_jac_g", [w, par], [g, jac_g], x_names, ["g", "jac_g_x"]),
            "hess_lag": ca.Function("opt_hess_lag", [w, par, lam_f, lam_g], [hess],
                                    [*x_names, "lam_f", "lam_g"], ["hess_gamma_x_x"]),
        }
        return {"x": w, "f": f, "g": g, "p": par}, fns

    def constraint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lbg, ubg): the dynamics gaps closed, the rate rows within the limits."""
        n_dyn = N_X * (self.n - 1)
        rate = np.tile(self.rate_w, self.n - 1)
        return (np.concatenate([np.zeros(n_dyn), -rate]),
                np.concatenate([np.zeros(n_dyn), rate]))

    # ----- guesses
    def guess_from_moves(self, moves_rpm: np.ndarray) -> np.ndarray:
        """A start point from moves (N, 2) in rpm: clipped to the boxes, states simulated."""
        rng = self.ocp.range_rpm
        moves_w = np.clip((np.asarray(moves_rpm, float) - self.ocp.lb_rpm) / rng, 0.0, 1.0)
        lbw, ubw = self.bounds()
        moves_w[0] = np.clip(moves_w[0], lbw[:2], ubw[:2])
        return self.pack(moves_w, self.simulate_nodes(moves_w))

    def simulate_nodes(self, moves_w: np.ndarray) -> np.ndarray:
        """States (N, 5) at the interval starts under scaled moves (N, 2) (the OCP's Phi)."""
        if self.n == 1:
            return self.x0[None, :]
        roll = self.fns["phi"].mapaccum("opt_roll", self.n - 1)
        xs = roll(self.x0, self.d_grid, np.asarray(moves_w, float)[: self.n - 1].T,
                  self.p, self.q)
        return np.vstack([self.x0, np.asarray(xs).T])

    def to_rpm(self, moves_w: np.ndarray) -> np.ndarray:
        """Moves in rpm from scaled moves (N, 2)."""
        return self.ocp.lb_rpm + np.asarray(moves_w, float) * self.ocp.range_rpm


def _sparse(vals: ca.MX, rows, cols, src, n_rows: int, n_cols: int) -> ca.MX:
    """The sparse MX matrix with entries ``vals[src]`` at (``rows``, ``cols``)."""
    rows, cols, src = np.asarray(rows, int), np.asarray(cols, int), np.asarray(src, int)
    order = np.lexsort((rows, cols))  # compressed-column order
    sp = ca.Sparsity.triplet(n_rows, n_cols, rows[order].tolist(), cols[order].tolist())
    if sp.nnz() != len(rows):
        raise ValueError("duplicate entries in a sparse pattern")
    return ca.MX(sp, vals[src[order].tolist()])


def solve_optimum(problem: OptimumProblem, w0: np.ndarray, *, tol: float = 1e-8,
                  max_iter: int = 500, print_level: int = 0,
                  ipopt_options: dict[str, Any] | None = None) -> OptimumSolution:
    """Solve the whole-cycle OCP with IPOPT from ``w0``.

    Parameters
    ----------
    problem : OptimumProblem
        The transcription (intervals, bounds, rate limits, cost).
    w0 : numpy.ndarray
        Start point in the problem's variable layout (``problem.n_w`` values).
    tol, max_iter : float, int
        IPOPT's tolerance and iteration limit.
    print_level : int
        IPOPT's output level (0: silent).
    ipopt_options : dict, optional
        Further IPOPT options.

    Returns
    -------
    OptimumSolution
        The optimal variables, J, status, iterations and solve time.

    Raises
    ------
    SolveError
        IPOPT did not report a converged solution: an unconverged solve is never a result.
    """
    t0 = time.perf_counter()
    nlp, fns = problem.nlp_functions()
    opts = {"ipopt": {"tol": tol, "max_iter": max_iter, "print_level": print_level,
                      "sb": "yes", "mu_strategy": "adaptive", **(ipopt_options or {})},
            "print_time": False, "error_on_fail": False, "calc_lam_p": False,
            "calc_lam_x": False, **fns}
    solver = ca.nlpsol("optimum", "ipopt", nlp, opts)
    t_setup = time.perf_counter() - t0
    lbw, ubw = problem.bounds()
    lbg, ubg = problem.constraint_bounds()
    try:
        sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
    except RuntimeError as err:
        raise SolveError(f"IPOPT: {' '.join(str(err).split())[:200]}") from err
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    if not stats.get("success", False):
        raise SolveError(f"the whole-cycle optimum did not converge: IPOPT {status} after "
                         f"{stats.get('iter_count', '?')} iterations")
    moves_w, states = problem.unpack(np.asarray(sol["x"]).ravel())
    timings = {k.removeprefix("t_wall_"): float(v) for k, v in stats.items()
               if k.startswith("t_wall_")}
    return OptimumSolution(problem.to_rpm(moves_w), states, float(sol["f"]), status,
                           int(stats.get("iter_count", 0)), time.perf_counter() - t0,
                           {"setup_s": t_setup, **timings})


WARM_STARTS: tuple[str, ...] = ("pi", "rb", "nmpc")
"""Closed-loop runs the optimum may start from: their 10 s commands, states simulated."""


class OptimumController(Controller):
    """The whole-cycle optimum replayed through the simulator: an open-loop controller.

    It returns the planned move of each ``T_s`` sample whatever it measures, and records how
    far the simulated state is from the state the OCP predicted there
    (``optimum_replay_err_k``: the replay check). Build it with :func:`plan_optimum`.

    Parameters
    ----------
    solution : OptimumSolution
        The solved OCP (moves and predicted states on the ``T_s`` grid).
    ts_s : float
        The sample time of the plan, s.
    """

    name = "optimum"

    def __init__(self, solution: OptimumSolution, ts_s: float):
        self.solution = solution
        self.sample_time_s = float(ts_s)
        self.reset()

    def reset(self) -> None:
        """Back to the plan's first move; forget the replay errors."""
        self._replay_err_k = 0.0

    def step(self, meas: Measurement) -> Command:
        """The planned move of this sample (rpm)."""
        k = int(round(meas.t_s / self.sample_time_s))
        sol = self.solution
        if k >= len(sol.moves_rpm):
            raise IndexError(f"the plan has {len(sol.moves_rpm)} moves, sample {k} asked for")
        err = float(np.max(np.abs(np.asarray(meas.x, float) - sol.states_c[k])))
        self._replay_err_k = max(self._replay_err_k, err)
        n_fan, n_pump = sol.moves_rpm[k]
        return Command(float(n_fan), float(n_pump))

    def diagnostics(self) -> dict[str, Any]:
        """The solve's status, iterations and time, and the replay error (K)."""
        return {**self.solution.summary(), "optimum_replay_err_k": self._replay_err_k}


def plan_optimum(d: np.ndarray, x0_c, nmpc: NMPCConfig, params: Params, *,
                 guess_moves_rpm: np.ndarray | None = None, tol: float = 1e-8,
                 max_iter: int = 500, hessian: str = "no-state-curvature", threads: int = 1
                 ) -> OptimumController:
    """Solve the whole-cycle OCP of a run and return its replaying controller.

    Parameters
    ----------
    d, x0_c, nmpc, params
        As :class:`OptimumProblem`.
    guess_moves_rpm : numpy.ndarray, shape (N, 2), optional
        The start point's moves (e.g. a closed-loop run's 10 s commands); the states are
        simulated from them. Default: both actuators at the middle of their ranges.
    tol, max_iter
        IPOPT's tolerance and iteration limit.
    hessian, threads
        The Lagrangian Hessian IPOPT is given and the threads that evaluate the intervals
        (:class:`OptimumProblem`).

    Returns
    -------
    OptimumController
        Replays the optimal moves at the T_s samples (its ``solution`` holds J, status,
        iterations and solve time).

    Raises
    ------
    SolveError
        The solve did not converge.
    """
    problem = OptimumProblem(d, x0_c, nmpc, params, hessian=hessian, threads=threads)
    if guess_moves_rpm is None:
        guess_moves_rpm = np.tile(problem.ocp.lb_rpm + 0.5 * problem.ocp.range_rpm,
                                  (problem.n, 1))
    w0 = problem.guess_from_moves(guess_moves_rpm)
    return OptimumController(solve_optimum(problem, w0, tol=tol, max_iter=max_iter), nmpc.ts_s)


def sampled_moves(commands_rpm: np.ndarray, ts_s: float) -> np.ndarray:
    """The commands (n, 2) of a 1 Hz run at the ``T_s`` samples (0, T_s, 2 T_s, ...).

    Parameters
    ----------
    commands_rpm : numpy.ndarray, shape (N, 2)
        Fan and pump command of every second, rpm.
    ts_s : float
        Sample time of the moves, s.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        The commands at the samples, rpm (a warm start of the optimum).
    """
    step = int(round(ts_s))
    n_int = len(commands_rpm) - 1
    return np.asarray(commands_rpm, float)[np.arange(0, max(n_int, 1), step)]
