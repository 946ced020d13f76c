"""The NMPC behind the common controller interface, with fallbacks and timing.

Every ``ts_s`` seconds the simulator calls :meth:`NMPCController.step`; the controller reduces
the 1 Hz preview to the prediction grid, rate-limits the first move from the command applied
over the last interval, solves from the previous plan shifted by one step and returns the first
move. Failures never end a run:

1. a solve that raises, returns non-finite values or an infeasible plan falls back to the
   previous plan shifted by one step (it satisfied the same model, bounds and rates one sample
   ago) -- while that plan still has moves of its own left, i.e. for up to c - 1 failures in a
   row;
2. after that, or when there is no previous plan, to the safe command: fan and pump ramped
   towards their maximum at the largest allowed rate. Full cooling protects the power
   electronics and the coolant limit (T_cl1 <= 60 degC) whatever the heat load does, and
   costs at most about 2.6 kW of actuator power while the solver is failing; ramping keeps the
   rate limits the actuators are specified for.

Every fallback is counted (:meth:`NMPCController.diagnostics`; by kind in ``fallback_counts``).

Offset-free mode (``NMPCConfig.offset_free``, not in the paper). The controller's model may be
wrong (a resistance or a radiator correlation 20 % off): its plan is then biased, over- or
under-cooling at every sample. With this option the controller keeps an estimate ``b`` of an
additive heat into the coolant node (the disturbance model ``CircuitParams.q_bias_cl1_w``):
after each sample it compares the measured T_cl1 with what it predicted for that instant,
turns the difference into the heat that would explain it over one sample, ``m_cl1 c_cl
(T_meas - T_pred) / T_s``, adds ``bias_gain`` of that to ``b`` (an integrator: the estimate
stops moving when the predictions are right) and predicts with ``b`` from then on. The
parameters are runtime inputs of the compiled problem, so this costs no compile, one
prediction per sample.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from truckcool.buffered import BufferedFunction
from truckcool.control.base import Command, Controller, Measurement
from truckcool.control.nmpc.config import NMPCConfig
from truckcool.control.nmpc.problem import T_CL1, NMPCProblem
from truckcool.control.nmpc.reference import ReferenceIPOPT
from truckcool.control.nmpc.solvers import FastSQP, SolveError
from truckcool.params import CircuitParams, Params
from truckcool.thermal.circuit import N_X

# Only what a failing solve raises: the solvers turn their numerical failures (QP, line
# search, non-finite values, a compiled function's error status, IPOPT) into SolveError.
# Anything else (TypeError, IndexError, a ValueError from a wrong preview shape) is a bug and
# must surface, not become a silent fallback.
_SOLVE_FAILURES = (SolveError,)


class NMPCController(Controller):
    """Nonlinear MPC of fan and pump speed (paper Eqs. 35-36, Tables 8-9).

    Parameters
    ----------
    config : NMPCConfig, optional
        Problem and solver settings (default: the paper's, fast mode).
    params : Params, optional
        The controller's prediction model (default: the paper's Appendix A values); it may
        differ from the plant's for model-mismatch studies.
    """

    name = "nmpc"

    def __init__(self, config: NMPCConfig | None = None, params: Params | None = None):
        self.config = config or NMPCConfig()
        self.params = params or Params()
        self.problem = NMPCProblem(self.config, self.params)
        solver_cls = FastSQP if self.config.mode == "fast" else ReferenceIPOPT
        self.solver = solver_cls(self.problem)
        self.sample_time_s = float(self.config.ts_s)
        self.preview_s = self.problem.preview_s
        self._bias_index = CircuitParams.names().index("q_bias_cl1_w")
        self._predict = None
        if self.config.offset_free:
            fn = self.problem.functions
            self._predict = BufferedFunction(fn.predict, {3: self.problem.p_circuit,
                                                          4: self.problem.q_settings})
        self.reset()

    def reset(self) -> None:
        """Forget the plan, the solver's memory, the timings and the counters."""
        self.solver.reset()
        self._plan: np.ndarray | None = None
        self._failures_in_row = 0
        self._solve_s: list[float] = []
        self._cpu_s: list[float] = []
        self.iterations: list[int] = []
        self.unconverged_steps = 0  # iteration limit reached; the feasible best plan is applied
        self.fallback_counts = {"shifted_plan": 0, "safe_command": 0}
        self.last_error: str | None = None
        self.bias_w = float(self.params.circuit.q_bias_cl1_w)
        self.bias_history_w: list[float] = []
        self._t_cl1_predicted: float | None = None
        if self._predict is not None:  # offset-free: start again from the model's own bias
            self._set_bias(self.bias_w)

    def _set_bias(self, bias_w: float) -> None:
        p = self.problem.p_circuit.copy()
        p[self._bias_index] = bias_w
        self.problem.p_circuit[:] = p
        self.solver.set_circuit(p)
        if self._predict is not None:
            self._predict.set_input(3, p)

    def _update_bias(self, x0: np.ndarray) -> None:
        """Offset-free: move the coolant-heat estimate by the last one-step T_cl1 error."""
        if self._t_cl1_predicted is None or not np.isfinite(x0[T_CL1]):
            return
        c = self.params.circuit
        heat_cap_j_per_k = c.m_cl1_kg * (c.c_cl_slope * x0[T_CL1] + c.c_cl_intercept_j_per_kg_k)
        error_k = float(x0[T_CL1]) - self._t_cl1_predicted
        step_w = self.config.bias_gain * heat_cap_j_per_k * error_k / self.config.ts_s
        lim = self.config.bias_limit_w
        self.bias_w = float(np.clip(self.bias_w + step_w, -lim, lim))
        self._set_bias(self.bias_w)

    def step(self, meas: Measurement) -> Command:
        """Solve the OCP at this sample and return its first move (rpm)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        pr = self.problem
        last = np.asarray(meas.last_command, float)
        if not np.all(np.isfinite(last)):
            last = pr.lb_rpm.copy()
        lbw, ubw = pr.first_move_box(last)
        guess = None if self._plan is None else _warm_start(self._plan)
        guess = guess if guess is not None else pr.to_w(np.tile(np.clip(last, pr.lb_rpm,
                                                                             pr.ub_rpm), (pr.c, 1)))
        x0 = np.asarray(meas.x, float)
        if self._predict is not None:
            self._update_bias(x0)
        try:
            d = pr.disturbance_grid(meas.preview)
            if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(d))):
                raise SolveError("non-finite measurement or preview")
            result = self.solver.solve(guess, x0, d, lbw, ubw)
            w = pr.project(result.w, lbw, ubw)  # removes round-off at active bounds
            if not (np.all(np.isfinite(result.w))
                    and pr.is_feasible(result.w, lbw, ubw, tol=1e-6)):
                raise SolveError("solver returned a non-finite or infeasible plan")
            self.iterations.append(result.iterations)
            self.unconverged_steps += not result.converged
            self._failures_in_row = 0
        except _SOLVE_FAILURES as err:
            self.last_error = f"{type(err).__name__}: {err}"
            w = self._fallback(last, lbw, ubw)
        self._plan = w
        if self._predict is not None:
            self.bias_history_w.append(self.bias_w)
            self._t_cl1_predicted = None
            if np.all(np.isfinite(x0)) and np.all(np.isfinite(meas.preview)):
                xs = self._predict(w, x0, pr.disturbance_grid(meas.preview))[0]
                self._t_cl1_predicted = float(xs[N_X + T_CL1])  # column 1, column-major
        n_fan, n_pump = pr.to_rpm(w)[0]
        self._solve_s.append(time.perf_counter() - t0)
        self._cpu_s.append(time.thread_time() - c0)
        return Command(float(n_fan), float(n_pump))

    def _fallback(self, last, lbw, ubw) -> np.ndarray:
        pr = self.problem
        self._failures_in_row += 1
        if self._plan is not None and self._failures_in_row < pr.c:
            self.fallback_counts["shifted_plan"] += 1
            # The previous plan as it was computed, one step on (its held move repeated).
            moves = self._plan.reshape(-1, 2)
            return pr.project(np.vstack([moves[1:], moves[-1:]]).ravel(), lbw, ubw)
        self.fallback_counts["safe_command"] += 1
        # Ramp to full cooling: every move one rate step further towards the maximum.
        ramp = np.minimum(pr.ub_rpm, np.clip(last, pr.lb_rpm, pr.ub_rpm)
                          + np.outer(np.arange(1, pr.c + 1), pr.rate_rpm))
        return pr.project(pr.to_w(ramp), lbw, ubw)

    @property
    def fallbacks(self) -> int:
        """Samples at which the solve failed and a fallback command was applied."""
        return sum(self.fallback_counts.values())

    def cpu_ms(self) -> np.ndarray:
        """CPU time of every ``step`` call, ms (wall time less preemption by other processes)."""
        return np.asarray(self._cpu_s) * 1e3

    def diagnostics(self) -> dict[str, Any]:
        """Solve-time statistics (ms, whole ``step`` call), steps, fallbacks, real-time factor."""
        ms = np.asarray(self._solve_s) * 1e3
        if ms.size == 0:
            stats = dict.fromkeys(("mean", "p50", "p99", "max"), float("nan"))
        else:
            stats = {"mean": float(ms.mean()), "p50": float(np.percentile(ms, 50)),
                     "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}
        return {
            "nmpc_solve_ms_mean": stats["mean"],
            "nmpc_solve_ms_p50": stats["p50"],
            "nmpc_solve_ms_p99": stats["p99"],
            "nmpc_solve_ms_max": stats["max"],
            "nmpc_steps": int(ms.size),
            "nmpc_fallbacks": self.fallbacks,
            "rtf": stats["mean"] / 1e3 / self.sample_time_s,
            **({"nmpc_bias_w_mean": float(np.mean(self.bias_history_w)),
                "nmpc_bias_w_final": self.bias_w}
               if self.config.offset_free and self.bias_history_w else {}),
        }


def _warm_start(w: np.ndarray) -> np.ndarray:
    """The next solve's initial guess: drop the applied move, keep the others where they act.

    Moves 1..c-2 move up by one; the held tail (last move) stays the tail, and the new
    single-interval move before it repeats the old one before the tail (not the tail): optimal
    plans have their own value there, and this cuts the first SQP step several-fold.
    """
    moves = np.asarray(w, float).reshape(-1, 2)
    if moves.shape[0] < 3:
        return np.vstack([moves[1:], moves[-1:]]).ravel()
    return np.vstack([moves[1:-1], moves[-2:-1], moves[-1:]]).ravel()
