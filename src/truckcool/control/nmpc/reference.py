"""The reference solver: IPOPT with the exact Hessian, to tight tolerance, every sample.

Same problem object, same cost graph as the fast solver, a different algorithm (primal-dual
interior point, tol ``ipopt_tol`` = 1e-8 by default): the yardstick for the fast controller's
exactness (tests/test_nmpc_exactness.py, benchmarks/nmpc_speed.py).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from truckcool.codegen import compiled
from truckcool.control.nmpc.problem import NMPCProblem
from truckcool.control.nmpc.solvers import SolveError, SolveResult


class ReferenceIPOPT:
    """IPOPT with the exact Hessian to tight tolerance every step (reference mode).

    The Hessian and gradient of the condensed cost come from CasADi's AD on the problem's cost
    graph (independent of the fast solver's hand-assembled sensitivities), compiled once to
    native code (disk-cached; the first build of a new configuration takes about two minutes
    of gcc) and handed to IPOPT as ``hess_lag`` and ``grad_f``.
    """

    def __init__(self, problem: NMPCProblem):
        self.problem = problem
        cfg, fn = problem.config, problem.functions
        a = ca.DM(problem.a_rate)
        par = ca.vertcat(fn.x0, ca.vec(fn.d))
        w = ca.MX.sym("w", problem.n_w)
        par_in = ca.MX.sym("p", par.numel())
        x0_in = par_in[:fn.x0.numel()]
        d_in = ca.reshape(par_in[fn.x0.numel():], fn.d.shape[0], fn.d.shape[1])
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", a.shape[0])
        _, _, h_exact = fn.sqp_exact(w, x0_in, d_in)
        hess = ca.Function("nmpc_ref_hess", [w, par_in, lam_f, lam_g],
                           [ca.triu(lam_f * h_exact)], ["x", "p", "lam_f", "lam_g"],
                           ["hess_gamma_x_x"])
        j, g = fn.grad(w, x0_in, d_in)
        grad = ca.Function("nmpc_ref_grad", [w, par_in], [j, g], ["x", "p"], ["f", "grad_f_x"])
        nlp = {"x": fn.w, "p": par, "f": fn.j, "g": a @ fn.w}
        opts = {"ipopt": {"tol": cfg.ipopt_tol, "max_iter": cfg.ipopt_max_iter,
                          "print_level": 0, "sb": "yes"},
                "print_time": False, "error_on_fail": False,
                "hess_lag": compiled(hess), "grad_f": compiled(grad)}
        self._solver = ca.nlpsol("nmpc_reference", "ipopt", nlp, opts)

    def reset(self) -> None:
        """Nothing to forget: every solve starts from the guess it is given."""

    def solve(self, w_guess, x0, d, lbw, ubw) -> SolveResult:
        """Solve from the feasible point nearest ``w_guess``; raise SolveError unless IPOPT
        reports success."""
        pr = self.problem
        w0 = pr.project(w_guess, lbw, ubw)
        par = np.concatenate([np.asarray(x0, float), np.asarray(d, float).T.ravel()])
        sol = self._solver(x0=w0, p=par, lbx=lbw, ubx=ubw, lbg=-pr.rate_w, ubg=pr.rate_w)
        stats = self._solver.stats()
        if not stats.get("success", False):
            raise SolveError(f"IPOPT: {stats.get('return_status', 'unknown status')}")
        w = np.asarray(sol["x"]).ravel()
        return SolveResult(w, float(sol["f"]), int(stats.get("iter_count", 0)), True)
