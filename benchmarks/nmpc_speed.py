"""NMPC speed and exactness: the fast controller, the IPOPT reference and a do-mpc peer.

All three solve the same OCP (paper Eqs. 35-36, Tables 8-9) on the same closed-loop scenario
through :func:`truckcool.simulation.simulate`:

* ``fast``: condensed single shooting, Newton-type SQP on compiled code, DAQP QPs;
* ``reference``: the same condensed problem, IPOPT with the exact Hessian, tol 1e-8;
* ``do-mpc``: do-mpc 5's own multiple-shooting transcription of a discrete model whose step is
  the same Rosenbrock interval (states and inputs as NLP variables, IPOPT tol 1e-8); the
  control horizon is built from a time-varying flag (moves after step c hold the last free
  one through an extra "held input" state), the rate limits are nonlinear constraints against
  that state, the disturbances are the time-varying parameters;
* ``do-mpc-coll``: do-mpc's documented default transcription -- the *continuous* model
  (dx/dt of :func:`truckcool.thermal.model`) by orthogonal collocation (Radau, degree 2, one
  finite element per interval), IPOPT tol 1e-8. The same cost (lterm per interval, mterm for
  the last state; the held move's energy of the term after the horizon added to ``nlp_obj``),
  bounds and rate limits (``nlp_cons`` on u_k - u_{k-1}, the first against ``_u_prev``, the
  last applied command), move blocking (``nlp_cons`` equalities u_k = u_{c-1}, k >= c).
  do-mpc's time-varying parameters are constant over an interval, so the disturbance is the
  interval's mean of the 1 Hz preview (not the substep means of the condensed problem).

The closed-loop energy of each peer is printed against the fast solver's, and the fast
solver's mean step time against the faster of the two do-mpc peers.

Then the fast controller runs the whole 9.7 h ``selv-like`` cycle at 40 degC end to end.

Usage::

    .venv/bin/python benchmarks/nmpc_speed.py [--cycle selv-like] [--ambient 40]
        [--duration 7200] [--skip-domp] [--skip-full]

Needs the cycle files (``$TRUCKCOOL_CYCLES_DIR``) and ``do-mpc`` (the ``bench`` extra).
"""

from __future__ import annotations

import argparse
import time
import warnings

import casadi as ca
import numpy as np

from truckcool.actuators import fan_power_expr, pump_power_expr
from truckcool.control.base import Command, Controller, Measurement
from truckcool.control.nmpc import NMPCConfig, NMPCController, NMPCProblem
from truckcool.params import Params
from truckcool.simulation import simulate
from truckcool.vehicle import build_disturbances


class DoMPCController(Controller):
    """The paper's NMPC transcribed by do-mpc (benchmark peer, IPOPT)."""

    name = "nmpc-do-mpc"

    def __init__(self, config: NMPCConfig | None = None, params: Params | None = None):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc
        self.config = cfg = config or NMPCConfig()
        self.params = params or Params()
        self.problem = pr = NMPCProblem(cfg, self.params)
        self.sample_time_s, self.preview_s = cfg.ts_s, pr.preview_s
        act = self.params.actuators
        model = do_mpc.model.Model("discrete", "SX")
        x = model.set_variable("_x", "x", shape=(5, 1))
        held = model.set_variable("_x", "held", shape=(2, 1))
        n = model.set_variable("_u", "n", shape=(2, 1))
        d = model.set_variable("_tvp", "d", shape=(5 * pr.n_sub, 1))
        free = model.set_variable("_tvp", "free")
        u_eff = free * n + (1 - free) * held
        model.set_rhs("x", pr.functions.phi(x, ca.reshape(d, 5, pr.n_sub), u_eff,
                                            ca.DM(pr.p_circuit)))
        model.set_rhs("held", u_eff)
        excess = ca.fmax(x[3] - cfg.t_ref_c, 0)
        model.set_expression("lterm", cfg.k1 * excess**2 + cfg.k2 * cfg.ts_s * (
            fan_power_expr(u_eff[0], act) + pump_power_expr(u_eff[1], act)))
        model.set_expression("mterm", cfg.k1 * excess**2 + cfg.k2 * cfg.ts_s * (
            fan_power_expr(held[0], act) + pump_power_expr(held[1], act)))
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = pr.p
        mpc.settings.t_step = cfg.ts_s
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                                    "ipopt.tol": cfg.ipopt_tol}
        mpc.set_objective(lterm=model.aux["lterm"], mterm=model.aux["mterm"])
        mpc.set_rterm(n=np.zeros(2))
        mpc.bounds["lower", "_u", "n"] = pr.lb_rpm
        mpc.bounds["upper", "_u", "n"] = pr.ub_rpm
        mpc.scaling["_u", "n"] = pr.range_rpm
        mpc.set_nl_cons("rate_up", n - held, ub=pr.rate_rpm)
        mpc.set_nl_cons("rate_down", held - n, ub=pr.rate_rpm)
        self._tvp = mpc.get_tvp_template()
        self._grid = np.zeros((5, pr.p * pr.n_sub))

        def tvp_fun(_t_now):
            for k in range(pr.p + 1):
                i = min(k, pr.p - 1)
                self._tvp["_tvp", k, "d"] = self._grid[:, i * pr.n_sub:(i + 1) * pr.n_sub].T.ravel()
                self._tvp["_tvp", k, "free"] = 1.0 if k < pr.c else 0.0
            return self._tvp

        mpc.set_tvp_fun(tvp_fun)
        mpc.setup()
        self._mpc = mpc
        self.reset()

    def reset(self) -> None:
        self._started = False
        self._solve_s: list[float] = []

    def step(self, meas: Measurement) -> Command:
        t0 = time.perf_counter()
        self._grid = self.problem.disturbance_grid(meas.preview)
        x_full = np.concatenate([meas.x, np.asarray(meas.last_command, float)]).reshape(-1, 1)
        if not self._started:
            self._mpc.x0 = x_full
            self._mpc.u0 = np.asarray(meas.last_command, float).reshape(-1, 1)
            self._mpc.set_initial_guess()
            self._started = True
        u0 = np.asarray(self._mpc.make_step(x_full)).ravel()
        self._solve_s.append(time.perf_counter() - t0)
        return Command(float(u0[0]), float(u0[1]))

    def diagnostics(self) -> dict:
        ms = np.asarray(self._solve_s) * 1e3
        return {"nmpc_solve_ms_mean": float(ms.mean()),
                "nmpc_solve_ms_p50": float(np.percentile(ms, 50)),
                "nmpc_solve_ms_p99": float(np.percentile(ms, 99)),
                "nmpc_solve_ms_max": float(ms.max()), "nmpc_steps": int(ms.size),
                "nmpc_fallbacks": 0, "rtf": float(ms.mean() / 1e3 / self.sample_time_s)}


class DoMPCCollocationController(Controller):
    """The paper's NMPC in do-mpc's default transcription: continuous model, collocation."""

    name = "nmpc-do-mpc-coll"

    def __init__(self, config: NMPCConfig | None = None, params: Params | None = None):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc
        from truckcool.thermal import model as circuit_model

        self.config = cfg = config or NMPCConfig()
        self.params = params or Params()
        self.problem = pr = NMPCProblem(cfg, self.params)
        self.sample_time_s, self.preview_s = cfg.ts_s, pr.preview_s
        act = self.params.actuators
        model = do_mpc.model.Model("continuous", "SX")
        x = model.set_variable("_x", "x", shape=(5, 1))
        n = model.set_variable("_u", "n", shape=(2, 1))
        d = model.set_variable("_tvp", "d", shape=(5, 1))
        model.set_rhs("x", circuit_model().f(x, ca.vertcat(d, n), ca.DM(pr.p_circuit)))
        excess = ca.fmax(x[3] - cfg.t_ref_c, 0)
        power = fan_power_expr(n[0], act) + pump_power_expr(n[1], act)
        model.set_expression("lterm", cfg.k1 * excess**2 + cfg.k2 * cfg.ts_s * power)
        model.set_expression("mterm", cfg.k1 * excess**2)
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = pr.p
        mpc.settings.t_step = cfg.ts_s
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                                    "ipopt.tol": cfg.ipopt_tol}
        mpc.set_objective(lterm=model.aux["lterm"], mterm=model.aux["mterm"])
        mpc.set_rterm(n=np.zeros(2))
        mpc.bounds["lower", "_u", "n"] = pr.lb_rpm
        mpc.bounds["upper", "_u", "n"] = pr.ub_rpm
        mpc.scaling["_u", "n"] = pr.range_rpm
        self._tvp = mpc.get_tvp_template()
        self._d = np.zeros(5 * pr.p)

        def tvp_fun(_t_now):
            for k in range(pr.p + 1):
                self._tvp["_tvp", k, "d"] = self._d[5 * min(k, pr.p - 1):][:5]
            return self._tvp

        mpc.set_tvp_fun(tvp_fun)
        mpc.prepare_nlp()
        scale = ca.DM(pr.range_rpm)

        def u(k):  # opt_x holds the scaled inputs
            return mpc.opt_x["_u", k, 0] * scale

        rate = np.asarray(pr.rate_rpm)
        moves = [u(0) - mpc.opt_p["_u_prev"]] + [u(k) - u(k - 1) for k in range(1, pr.c)]
        for m in moves:
            mpc.nlp_cons.append(m)
            mpc.nlp_cons_lb.append(-rate)
            mpc.nlp_cons_ub.append(rate)
        for k in range(pr.c, pr.p):
            mpc.nlp_cons.append(u(k) - u(pr.c - 1))
            mpc.nlp_cons_lb.append(np.zeros(2))
            mpc.nlp_cons_ub.append(np.zeros(2))
        held = u(pr.p - 1)
        mpc.nlp_obj += cfg.k2 * cfg.ts_s * (fan_power_expr(held[0], act)
                                            + pump_power_expr(held[1], act))
        mpc.create_nlp()
        self._mpc = mpc
        self.reset()

    def reset(self) -> None:
        self._started = False
        self._solve_s: list[float] = []

    def step(self, meas: Measurement) -> Command:
        t0 = time.perf_counter()
        pr = self.problem
        grid = pr.disturbance_grid(meas.preview)  # (5, p n_sub): interval means below
        self._d = grid.reshape(5, pr.p, pr.n_sub).mean(axis=2).T.ravel()
        x0 = np.asarray(meas.x, float).reshape(-1, 1)
        last = np.asarray(meas.last_command, float).reshape(-1, 1)
        if not self._started:
            self._mpc.x0 = x0
            self._mpc.u0 = last
            self._mpc.set_initial_guess()
            self._started = True
        self._mpc.u0 = last  # _u_prev of the first move's rate limit
        u0 = np.asarray(self._mpc.make_step(x0)).ravel()
        self._solve_s.append(time.perf_counter() - t0)
        return Command(float(u0[0]), float(u0[1]))

    diagnostics = DoMPCController.diagnostics


def _run(label: str, controller: Controller, frame) -> dict:
    t0 = time.perf_counter()
    result = simulate(controller, frame)
    s = dict(result.summary)
    s["wall_s"] = time.perf_counter() - t0
    s["label"] = label
    return s


def _row(s: dict, fast: dict) -> str:
    return (f"{s['label']:<10} p50 {s['nmpc_solve_ms_p50']:8.3f}  p99 {s['nmpc_solve_ms_p99']:8.3f}"
            f"  max {s['nmpc_solve_ms_max']:8.3f}  mean {s['nmpc_solve_ms_mean']:8.3f} ms"
            f"  x{s['nmpc_solve_ms_mean'] / fast['nmpc_solve_ms_mean']:7.1f} of fast"
            f"  E_CS {s['energy_kwh']:.5f} kWh ({100 * (s['energy_kwh'] / fast['energy_kwh'] - 1):+.3f} %)"
            f"  T_cl1,max {s['t_cl1_max_c']:.3f} degC ({s['t_cl1_max_c'] - fast['t_cl1_max_c']:+.4f} K)"
            f"  fallbacks {s['nmpc_fallbacks']}  wall {s['wall_s']:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default="selv-like")
    ap.add_argument("--ambient", type=float, default=40.0)
    ap.add_argument("--duration", type=int, default=7200, help="seconds of the cycle to run")
    ap.add_argument("--skip-domp", action="store_true", help="leave out the do-mpc peer")
    ap.add_argument("--skip-full", action="store_true", help="leave out the 9.7 h selv-like run")
    args = ap.parse_args()
    frame = build_disturbances(args.cycle, args.ambient).iloc[: args.duration + 1]
    print(f"scenario: {args.cycle} at {args.ambient} degC, {len(frame) - 1} s "
          f"({(len(frame) - 1) // 10} NMPC steps), Ts 10 s, p 12, c 6")
    t0 = time.perf_counter()
    fast_ctrl = NMPCController()
    ref_ctrl = NMPCController(NMPCConfig(mode="reference"))
    print(f"set-up (build, compile or load cached code): {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    NMPCController(NMPCConfig(k1=60.0, k2=0.025), Params().with_circuit(m_oil_kg=3.0))
    print(f"set-up of a controller with other weights and model parameters: "
          f"{time.perf_counter() - t0:.2f} s (the same compiled code, runtime inputs)")
    fast = _run("fast", fast_ctrl, frame)
    rows = [fast, _run("reference", ref_ctrl, frame)]
    if not args.skip_domp:
        t0 = time.perf_counter()
        peer = DoMPCController()
        print(f"do-mpc set-up: {time.perf_counter() - t0:.1f} s")
        rows.append(_run("do-mpc", peer, frame))
        t0 = time.perf_counter()
        peer_coll = DoMPCCollocationController()
        print(f"do-mpc collocation set-up: {time.perf_counter() - t0:.1f} s")
        rows.append(_run("do-mpc-coll", peer_coll, frame))
    for s in rows:
        print(_row(s, fast))
    peers = [s for s in rows if s["label"].startswith("do-mpc")]
    if peers:
        best = min(peers, key=lambda s: s["nmpc_solve_ms_p50"])
        print(f"fast vs the faster peer ({best['label']}): "
              f"{best['nmpc_solve_ms_p50'] / fast['nmpc_solve_ms_p50']:.1f}x less time per "
              f"step (p50; mean {best['nmpc_solve_ms_mean'] / fast['nmpc_solve_ms_mean']:.1f}x);"
              f" closed-loop energy {100 * (best['energy_kwh'] / fast['energy_kwh'] - 1):+.3f} %")
    cpu = fast_ctrl.cpu_ms()
    print(f"fast, CPU time of the step calls (no preemption): p50 {np.percentile(cpu, 50):.3f}"
          f"  p99 {np.percentile(cpu, 99):.3f}  max {cpu.max():.3f} ms")
    it = np.bincount(fast_ctrl.iterations)
    print("fast SQP iterations per step (count of steps with 0, 1, 2, ...):", it.tolist(),
          f"; steps at the iteration limit: {fast_ctrl.unconverged_steps}")
    if not args.skip_full:
        full = build_disturbances("selv-like", 40.0)
        ctrl = NMPCController()
        t0 = time.perf_counter()
        result = simulate(ctrl, full)
        wall = time.perf_counter() - t0
        s = result.summary
        print(f"selv-like 40 degC, full {len(full) - 1} s, fast NMPC end to end: {wall:.2f} s "
              f"({(len(full) - 1) / wall:.0f}x real time); E_CS {s['energy_kwh']:.3f} kWh, "
              f"e_CS {s['e_cs_kwh_per_km']:.5f} kWh/km, T_cl1 mean/max {s['t_cl1_mean_c']:.2f}/"
              f"{s['t_cl1_max_c']:.2f} degC; solve ms p50 {s['nmpc_solve_ms_p50']:.3f} p99 "
              f"{s['nmpc_solve_ms_p99']:.3f} max {s['nmpc_solve_ms_max']:.3f}; fallbacks "
              f"{s['nmpc_fallbacks']}; rtf {s['rtf']:.2e}")
        cpu = ctrl.cpu_ms()
        print(f"  CPU time of the step calls: p50 {np.percentile(cpu, 50):.3f}  p99 "
              f"{np.percentile(cpu, 99):.3f}  max {cpu.max():.3f} ms")


if __name__ == "__main__":
    main()
