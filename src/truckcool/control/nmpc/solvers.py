"""The fast solver of the NMPC problem (and the result and error types all solvers share).

Solvers take an :class:`~truckcool.control.nmpc.problem.NMPCProblem` and solve it for one sample:
``solve(w_guess, x0, d, lbw, ubw) -> SolveResult``; a solve that does not reach a solution raises
:class:`SolveError` (the controller then falls back, :mod:`.controller`).

Fast SQP. Iterations evaluate compiled code through ctypes
(:class:`~truckcool.buffered.BufferedFunction`, the controller model's parameters and the
settings bound once per problem): the cost J with its exact gradient
(reverse mode), and when needed its Hessian (forward sensitivities and an adjoint sweep over the
intervals, less the state-state curvature; the energy's diagonal floored at zero curvature);
each solves the 12-variable QP (box + rate constraints) with DAQP (dual active set) and
backtracks on J (Armijo) when the full step does not decrease it. Iterates stay feasible
(linear constraints, feasible start), so J is the merit function. It stops when no move
changes by more than ``sqp_tol`` of its range. Warm start: the previous plan shifted by one
step (``truckcool.control.nmpc.controller._warm_start``).
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np

from truckcool.buffered import BufferedFunction
from truckcool.control.nmpc.problem import NMPCProblem

ARMIJO_C = 1e-4
MAX_BACKTRACKS = 20
HESSIAN_REFRESH_RATIO = 0.2
"""Re-evaluate the Hessian when a step is longer than this fraction of the one before."""
REGULARIZATION = 1e-3
"""Smallest eigenvalue of the QP Hessian (J is O(1e2..1e3) per unit of scaled move): keeps the
QP strictly convex where neither term has curvature (fan at 0 rpm, T_cl1 below the reference);
it only shapes steps, the converged point is the KKT point of the true problem."""


class SolveError(RuntimeError):
    """A solve that failed: the message says which stage and why."""


@dataclass
class SolveResult:
    """Scaled moves ``w``, cost ``j``, iterations and whether the tolerance was met."""

    w: np.ndarray
    j: float
    iterations: int
    converged: bool


class FastSQP:
    """Newton-type SQP on compiled code with a dense QP per iteration (fast mode).

    The QP Hessian is J's Hessian less the state-state curvature of the intervals (forward
    sensitivities plus a backward adjoint sweep through the Rosenbrock intervals,
    :func:`~truckcool.control.nmpc.problem.ocp_functions`; 0.15-0.3 % of the exact Hessian's
    norm off it, tests/test_nmpc_problem.py bounds it at 0.5 %), made positive definite by
    flooring its eigenvalues; the energy's concave corner (fan below 8.7 %) is floored at zero
    curvature. The Hessian costs several gradients, so it is evaluated at the warm start and
    again only when convergence is slow: after a backtracking line search, or when a step is
    longer than ``HESSIAN_REFRESH_RATIO`` times the one before. The fixed point is the KKT
    point of the true problem whatever the Hessian (the gradient is exact).
    """

    def __init__(self, problem: NMPCProblem):
        self.problem = problem
        cfg = problem.config
        self.max_iter, self.tol = cfg.sqp_max_iter, cfg.sqp_tol
        # the model parameters and settings are bound once; calls copy w, x0 and d only
        fixed = {3: problem.p_circuit, 4: problem.q_settings}
        fn = problem.functions
        self._sqp = BufferedFunction(fn.sqp, fixed)
        self._grad = BufferedFunction(fn.grad, fixed)
        self._cost = BufferedFunction(fn.cost, fixed)
        self._a = np.ascontiguousarray(problem.a_rate)
        self._sense = np.zeros(problem.n_w + self._a.shape[0], dtype=np.int32)
        self.reset()

    def reset(self) -> None:
        """Zero the Hessian-evaluation counter (the solver keeps no other state)."""
        self.hessian_evaluations = 0

    def set_circuit(self, p_circuit: np.ndarray) -> None:
        """Predict with another circuit parameter vector from the next solve on (no compile)."""
        for fun in (self._sqp, self._grad, self._cost):
            fun.set_input(3, p_circuit)

    def solve(self, w_guess, x0, d, lbw, ubw) -> SolveResult:
        """Iterate from the feasible point nearest ``w_guess`` until the step is below tol."""
        pr = self.problem
        w = pr.project(w_guess, lbw, ubw)
        j, g, h = self._eval_hessian(w, x0, d)
        rate = pr.rate_w
        last_step = np.inf
        for it in range(1, self.max_iter + 1):
            aw = self._a @ w
            upper = np.concatenate([ubw - w, rate - aw])
            lower = np.concatenate([lbw - w, -rate - aw])
            step, _, flag, _ = daqp.solve(_positive_definite(h), g, self._a, upper, lower,
                                          self._sense)
            if flag < 1 or not np.all(np.isfinite(step)):
                raise SolveError(f"QP solver DAQP failed (exit flag {flag}) at SQP iteration {it}")
            size = float(np.max(np.abs(step)))
            if size <= self.tol:
                return SolveResult(w + step, j, it, True)
            slope = float(g @ step)
            alpha = 1.0
            w_new = w + step
            j_new, g_new = self._eval_gradient(w_new, x0, d)
            backtracks = 0
            while not (np.isfinite(j_new) and j_new <= j + ARMIJO_C * alpha * slope):
                backtracks += 1
                if backtracks > MAX_BACKTRACKS:
                    raise SolveError(f"line search found no decrease at SQP iteration {it}")
                alpha *= 0.5
                w_new = w + alpha * step
                j_new = float(_evaluate(self._cost, w_new, x0, d)[0][0])
            if backtracks or (it > 1 and size > HESSIAN_REFRESH_RATIO * last_step):
                j_new, g_new, h = self._eval_hessian(w_new, x0, d)
            w, j, g, last_step = w_new, j_new, g_new, size
        return SolveResult(w, j, self.max_iter, False)

    def _eval_hessian(self, w, x0, d):
        j, g, _ = _evaluate(self._sqp, w, x0, d)
        h = self._sqp.matrix(2)
        _finite("cost, gradient or Hessian", j, g, h)
        self.hessian_evaluations += 1
        # copies: the buffers are overwritten by the next call
        return float(j[0]), g.copy(), h.copy(order="K")

    def _eval_gradient(self, w, x0, d):
        j, g = _evaluate(self._grad, w, x0, d)
        _finite("cost or gradient", j, g)
        return float(j[0]), g.copy()


def _positive_definite(b: np.ndarray) -> np.ndarray:
    """``b`` if its Cholesky factor exists with margin, else its eigenvalues floored."""
    b = 0.5 * (b + b.T)
    floor = REGULARIZATION * max(1.0, float(np.max(np.abs(np.diag(b)))) * 1e-6)
    try:
        np.linalg.cholesky(b - floor * np.eye(b.shape[0]))
        return b
    except np.linalg.LinAlgError:
        try:
            lam, vec = np.linalg.eigh(b)
        except np.linalg.LinAlgError as err:  # LAPACK did not converge: a numerical failure
            raise SolveError(f"QP Hessian eigendecomposition failed: {err}") from err
        return (vec * np.maximum(lam, floor)) @ vec.T


def _evaluate(fun, *args):
    """Call a compiled OCP function; its error status is a solver failure, not a bug."""
    try:
        return fun(*args)
    except RuntimeError as err:
        raise SolveError(f"evaluation of {fun.fun.name()} failed: {err}") from err


def _finite(where: str, *arrays) -> None:
    for a in arrays:
        if not np.all(np.isfinite(a)):
            raise SolveError(f"non-finite {where}")
