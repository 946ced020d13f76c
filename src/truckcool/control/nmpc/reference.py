"""The reference solver: IPOPT with the exact Hessian, to tight tolerance, every sample.

Same problem object, same cost graph as the fast solver, a different algorithm (primal-dual
interior point, tol ``ipopt_tol`` = 1e-8 by default): the yardstick for the fast controller's
exactness (tests/test_nmpc_exactness.py, benchmarks/nmpc_speed.py).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from truckcool.codegen import compiled
from truckcool.control.nmpc.problem import NMPCProblem, ocp_functions, rate_matrix
from truckcool.control.nmpc.solvers import SolveError, SolveResult


@lru_cache(maxsize=8)
def _reference_functions(structure: tuple[float, int, int, int]):
    """The IPOPT problem of one structure: (nlp dict, compiled hess_lag, compiled grad_f).

    IPOPT's parameter vector is ``[x0; vec(d); p; q]``: the state, the disturbance grid, the
    circuit parameters and the settings, so one compiled build serves every parameter set.
    """
    fn = ocp_functions(*structure)
    n_w = fn.w.numel()
    c = n_w // 2
    # the rate-limit rows w_j - w_{j-1}, j = 1..c-1, both actuators (NMPCProblem.a_rate)
    a = ca.DM(rate_matrix(c))
    par = ca.vertcat(fn.x0, ca.vec(fn.d), fn.p, fn.q)
    sizes = [fn.x0.numel(), fn.d.numel(), fn.p.numel(), fn.q.numel()]
    w = ca.MX.sym("w", n_w)
    par_in = ca.MX.sym("p", par.numel())
    parts = ca.vertsplit(par_in, list(np.cumsum([0, *sizes])))
    x0_in, d_in, p_in, q_in = parts
    d_in = ca.reshape(d_in, fn.d.shape[0], fn.d.shape[1])
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", a.shape[0])
    _, _, h_exact = fn.sqp_exact(w, x0_in, d_in, p_in, q_in)
    hess = ca.Function("nmpc_ref_hess", [w, par_in, lam_f, lam_g],
                       [ca.triu(lam_f * h_exact)], ["x", "p", "lam_f", "lam_g"],
                       ["hess_gamma_x_x"])
    j, g = fn.grad(w, x0_in, d_in, p_in, q_in)
    grad = ca.Function("nmpc_ref_grad", [w, par_in], [j, g], ["x", "p"], ["f", "grad_f_x"])
    nlp = {"x": fn.w, "p": par, "f": fn.j, "g": a @ fn.w}
    return nlp, compiled(hess), compiled(grad)


class ReferenceIPOPT:
    """IPOPT with the exact Hessian to tight tolerance every step (reference mode).

    The Hessian and gradient of the condensed cost come from CasADi's AD on the problem's cost
    graph (independent of the fast solver's hand-assembled sensitivities), compiled once per
    structure to native code (disk-cached; the first build of a new structure takes about two
    minutes of gcc) and handed to IPOPT as ``hess_lag`` and ``grad_f``. The controller model's
    parameters and the settings are IPOPT parameters, so a new parameter set does not recompile.
    """

    def __init__(self, problem: NMPCProblem):
        self.problem = problem
        cfg = problem.config
        nlp, hess, grad = _reference_functions(problem.structure)
        opts = {"ipopt": {"tol": cfg.ipopt_tol, "max_iter": cfg.ipopt_max_iter,
                          "print_level": 0, "sb": "yes"},
                "print_time": False, "error_on_fail": False,
                "hess_lag": hess, "grad_f": grad}
        self._solver = ca.nlpsol("nmpc_reference", "ipopt", nlp, opts)
        self._fixed = np.concatenate([problem.p_circuit, problem.q_settings])

    def set_circuit(self, p_circuit: np.ndarray) -> None:
        """Predict with another circuit parameter vector from the next solve on (no compile)."""
        n = len(p_circuit)
        self._fixed = np.concatenate([np.asarray(p_circuit, float), self._fixed[n:]])

    def reset(self) -> None:
        """Nothing to forget: every solve starts from the guess it is given."""

    def solve(self, w_guess, x0, d, lbw, ubw) -> SolveResult:
        """Solve from the feasible point nearest ``w_guess``; raise SolveError unless IPOPT
        reports success."""
        pr = self.problem
        w0 = pr.project(w_guess, lbw, ubw)
        par = np.concatenate([np.asarray(x0, float), np.asarray(d, float).T.ravel(),
                              self._fixed])
        try:
            sol = self._solver(x0=w0, p=par, lbx=lbw, ubx=ubw, lbg=-pr.rate_w, ubg=pr.rate_w)
        except RuntimeError as err:  # CasADi: an evaluation inside IPOPT failed
            raise SolveError(f"IPOPT: {' '.join(str(err).split())[:200]}") from err
        stats = self._solver.stats()
        if not stats.get("success", False):
            raise SolveError(f"IPOPT: {stats.get('return_status', 'unknown status')}")
        w = np.asarray(sol["x"]).ravel()
        return SolveResult(w, float(sol["f"]), int(stats.get("iter_count", 0)), True)
