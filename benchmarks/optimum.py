"""Whole-cycle optimum: solve times of truckcool's transcription against a plain one.

truckcool's (:mod:`truckcool.control.optimum`): multiple shooting on the 10 s grid, compiled
interval functions mapped over the intervals, sparse derivatives assembled from their blocks,
IPOPT. The plain transcription, measured in the same run on the same problem and start point:
the same variables and constraints written as one CasADi MX graph of the uncompiled interval
(the 1 s step rolled over 10 s), CasADi's own AD for the Jacobian and the exact Hessian, IPOPT
with default options. Both must reach the same J (printed).

Usage::

    python benchmarks/optimum.py [--cycles vecto-long-haul,vecto-urban-delivery,selv-like]
        [--ambient 35] [--plain-duration 1800] [--skip-plain]

The plain transcription runs on the first ``--plain-duration`` seconds of each cycle only (the
whole selv-like day takes several minutes with it), and truckcool's on the same shortened
cycle beside it; then truckcool's on each whole cycle.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from truckcool.control.optimum import (
    N_X,
    OptimumProblem,
    interval_functions,
    sampled_moves,
    solve_optimum,
)
from truckcool.cycles import load_cycle
from truckcool.simulation.cases import make_controller
from truckcool.simulation.config import load_run_config
from truckcool.simulation.loop import disturbance_matrix, initial_state, simulate
from truckcool.vehicle import build_disturbances


def _setup(cycle: str, ambient_c: float, duration_s: float | None):
    cfg = load_run_config()
    dist = build_disturbances(load_cycle(cycle), ambient_c, vehicle_params=cfg.vehicle)
    if duration_s is not None:
        attrs = dict(dist.attrs)
        dist = dist[dist["t_s"] <= duration_s].reset_index(drop=True)
        dist.attrs.update(attrs)
    x0 = initial_state(dist)
    warm = simulate(make_controller("pi", cfg), dist, params=cfg.params, x0=x0)
    guess = sampled_moves(warm.inputs[:, 5:7], cfg.nmpc.ts_s)
    return cfg, disturbance_matrix(dist), x0, guess


def plain_solve(pr: OptimumProblem, w0: np.ndarray) -> tuple[float, int, float, str]:
    """The same NLP as one MX graph of the uncompiled interval, CasADi AD, exact Hessian."""
    t0 = time.perf_counter()
    fns = interval_functions(pr.ts)
    phi = fns["phi_uncompiled"]
    stage = fns["stage_uncompiled"]
    n = pr.n
    w = ca.MX.sym("w", pr.n_w)
    u_all = ca.reshape(w[pr.u_index().ravel().tolist()], 2, n)
    x_nodes = ca.reshape(w[pr.x_index().ravel().tolist()], N_X, n - 1)
    x_all = ca.horzcat(ca.DM(pr.x0), x_nodes)
    f = ca.sum2(stage.map(n)(x_all, u_all, ca.DM(pr.q), ca.DM(pr.length_s).T)[0])
    gaps = x_nodes - phi.map(n - 1)(x_all[:, :-1], ca.DM(pr.d_grid), u_all[:, :-1],
                                    ca.DM(pr.p), ca.DM(pr.q))
    g = ca.vertcat(ca.vec(gaps), ca.vec(u_all[:, 1:] - u_all[:, :-1]))
    solver = ca.nlpsol("plain", "ipopt", {"x": w, "f": f, "g": g},
                       {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8},
                        "print_time": False})
    lbw, ubw = pr.bounds()
    lbg, ubg = pr.constraint_bounds()
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
    st = solver.stats()
    return float(sol["f"]), int(st["iter_count"]), time.perf_counter() - t0, st["return_status"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", default="vecto-long-haul,vecto-urban-delivery,selv-like")
    ap.add_argument("--ambient", type=float, default=35.0)
    ap.add_argument("--plain-duration", type=float, default=1800.0)
    ap.add_argument("--skip-plain", action="store_true")
    ap.add_argument("--threads", type=int, default=2,
                    help="threads of truckcool's interval evaluations (the plain one: 1)")
    args = ap.parse_args()
    print(f"{'cycle':24} {'run':>22} {'intervals':>9} {'iter':>5} {'solve (s)':>10} "
          f"{'J':>14}  status")
    for cycle in args.cycles.split(","):
        runs = [] if args.skip_plain else [("plain", args.plain_duration),
                                           ("truckcool", args.plain_duration)]
        runs.append(("truckcool", None))
        for how, duration in runs:
            cfg, d, x0, guess = _setup(cycle, args.ambient, duration)
            pr = OptimumProblem(d, x0, cfg.nmpc, cfg.params,
                                threads=1 if how == "plain" else args.threads)
            w0 = pr.guess_from_moves(guess)
            if how == "plain":
                j, it, secs, status = plain_solve(pr, w0)
            else:
                t0 = time.perf_counter()
                sol = solve_optimum(pr, w0)
                j, it, secs, status = (sol.j_total, sol.iterations, time.perf_counter() - t0,
                                       sol.status)
            span = "whole cycle" if duration is None else f"first {duration:g} s"
            print(f"{cycle:24} {how + ', ' + span:>22} {pr.n:>9} {it:>5} {secs:>10.2f} "
                  f"{j:>14.6f}  {status}", flush=True)


if __name__ == "__main__":
    main()
