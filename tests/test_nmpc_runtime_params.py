"""The NMPC's model parameters, weights and actuator ranges are runtime inputs of code compiled
once per structure (issue 10 item 2, issue 13 items 1-2)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

from synthetic_disturbances import synthetic_disturbances
from truckcool import buffered
from truckcool.actuators import fan_power_w, pump_power_w
from truckcool.control.base import Command, Measurement
from truckcool.control.nmpc import NMPCConfig, NMPCController, NMPCProblem
from truckcool.control.nmpc.problem import OCPFunctions
from truckcool.control.nmpc.solvers import FastSQP
from truckcool.params import ActuatorParams, Params

SMALL = {"prediction_horizon": 3, "control_horizon": 2, "prediction_substeps": 1}


def _other_params() -> Params:
    base = Params().circuit
    return Params().with_circuit(m_oil_kg=3.0, r_aux_cl_k_per_w=1.2 * base.r_aux_cl_k_per_w)


WARM_X_C = [75.5, 70.5, 65.5, 50.5, 47.5]  # T_cl1 above 48 degC: the pump move is interior
LOAD = [2500.0, 22000.0, 40.0, 0.3, 38.0]
LAST = Command(1200.0, 3000.0)


def _measurement(x_c=WARM_X_C, last=LAST) -> Measurement:
    preview = np.tile(LOAD, (120, 1))
    return Measurement(0.0, np.asarray(x_c, float), preview[0], preview, last)


_COUNT_SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    import numpy as np
    from truckcool.codegen import cache_dir
    from truckcool.control.base import Command, Measurement
    from truckcool.control.nmpc import NMPCConfig, NMPCController
    from truckcool.params import Params
    small = dict(prediction_horizon=3, control_horizon=2, prediction_substeps=1)
    base = Params().circuit
    setups = [(NMPCConfig(**small), Params()),
              (NMPCConfig(k1=80.0, k2=0.03, **small),
               Params().with_circuit(m_oil_kg=3.0,
                                     r_aux_cl_k_per_w=0.8 * base.r_aux_cl_k_per_w))]
    preview = np.tile(LOAD, (30, 1))
    moves = []
    for cfg, params in setups[: int(sys.argv[1])]:
        ctrl = NMPCController(cfg, params)
        cmd = ctrl.step(Measurement(0.0, np.array(WARM_X_C), preview[0], preview,
                                    Command(1200.0, 3000.0)))
        moves.append([cmd.n_fan_rpm, cmd.n_pump_rpm])
    libs = sorted(p.name for p in Path(cache_dir()).glob("nmpc_*.so"))
    print(json.dumps({"libs": libs, "moves": moves}))
""")


def _count_run(tmp_path, n_problems: int) -> dict:
    cache = tmp_path / f"cache{n_problems}"
    env = {**os.environ, "TRUCKCOOL_CACHE_DIR": str(cache)}
    script = f"LOAD, WARM_X_C = {LOAD!r}, {WARM_X_C!r}\n{_COUNT_SCRIPT}"
    out = subprocess.run([sys.executable, "-c", script, str(n_problems)], env=env,
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(os.environ.get("TRUCKCOOL_NO_COMPILE", "") not in ("", "0")
                    or not (shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")),
                    reason="needs a C compiler")
def test_new_parameters_and_weights_do_not_recompile(tmp_path):
    # Fresh caches in fresh processes: the nmpc_* libraries one controller compiles, and those
    # two controllers with different circuit parameters and weights compile.
    one = _count_run(tmp_path, 1)
    two = _count_run(tmp_path, 2)
    assert len(one["libs"]) >= 3  # sqp, grad, cost
    assert two["libs"] == one["libs"]
    # ... and the second controller is not the first one again: its parameters reach the code
    assert np.max(np.abs(np.subtract(*two["moves"]))) > 1.0


def _baked(problem: NMPCProblem) -> NMPCProblem:
    """``problem`` with its parameters and settings baked into the functions as constants and
    its runtime inputs poisoned (NaN): a problem built for that one parameter set."""
    fn = problem.functions
    p, q = ca.DM(problem.p_circuit), ca.DM(problem.q_settings)
    args = [fn.w, fn.x0, fn.d, fn.p, fn.q]

    def bake(f: ca.Function) -> ca.Function:
        out = f(fn.w, fn.x0, fn.d, p, q)
        out = out if isinstance(out, tuple) else (out,)
        return ca.Function(f"{f.name()}_baked", args, list(out))

    baked = NMPCProblem(problem.config, problem.params)
    baked.functions = OCPFunctions(bake(fn.cost), bake(fn.grad), bake(fn.sqp),
                                   bake(fn.sqp_exact), fn.phi, bake(fn.predict),
                                   fn.w, fn.x0, fn.d, fn.p, fn.q, fn.j)
    baked.p_circuit = np.full_like(problem.p_circuit, np.nan)
    baked.q_settings = np.full_like(problem.q_settings, np.nan)
    return baked


def test_runtime_parameters_give_the_move_of_a_problem_built_for_them(monkeypatch):
    cfg = NMPCConfig(k1=80.0, k2=0.03, t_ref_c=47.0, **SMALL)
    params = _other_params().model_copy(
        update={"actuators": ActuatorParams(n_pump_max_rpm=5200.0, n_fan_min_rpm=100.0)})
    first = NMPCController(NMPCConfig(**SMALL))  # builds the shared functions for defaults
    runtime = NMPCController(cfg, params)
    assert runtime.problem.functions is first.problem.functions
    meas = _measurement()
    cmd = runtime.step(meas)
    monkeypatch.setattr(buffered, "_library", lambda fun: None)  # baked ones in CasADi's VM
    baked = NMPCController(cfg, params)
    baked.problem = _baked(runtime.problem)
    baked.solver = FastSQP(baked.problem)
    want = baked.step(meas)
    assert baked.fallbacks == 0 and runtime.fallbacks == 0
    assert abs(cmd.n_fan_rpm - want.n_fan_rpm) < 1e-9
    assert abs(cmd.n_pump_rpm - want.n_pump_rpm) < 1e-9
    # the defaults move differently from the same state: the parameters reach the code
    default = first.step(meas)
    assert abs(default.n_fan_rpm - cmd.n_fan_rpm) + abs(default.n_pump_rpm - cmd.n_pump_rpm) > 1.0


@pytest.mark.parametrize("change", ["m_oil_kg", "r_aux_cl", "k1", "k2"])
def test_each_parameter_changes_the_solution(change):
    base_cfg, params = NMPCConfig(**SMALL), Params()
    cfg = base_cfg
    if change == "m_oil_kg":
        params = params.with_circuit(m_oil_kg=3.0)
    elif change == "r_aux_cl":
        params = params.with_circuit(r_aux_cl_k_per_w=1.2 * params.circuit.r_aux_cl_k_per_w)
    else:
        cfg = NMPCConfig(**{**SMALL, change: 1.5 * getattr(base_cfg, change)})
    a, b = NMPCProblem(base_cfg), NMPCProblem(cfg, params)
    assert a.functions is b.functions  # one build per structure
    preview = synthetic_disturbances(600, 38.0, seed=3)[300:330]
    x0 = np.array([85.0, 75.0, 70.0, 54.0, 50.0])
    d = a.disturbance_grid(preview)
    w = np.linspace(0.2, 0.8, a.n_w)
    ja, ga, _ = (np.asarray(v) for v in a.functions.sqp(*a.args(w, x0, d)))
    jb, gb, _ = (np.asarray(v) for v in b.functions.sqp(*b.args(w, x0, d)))
    assert np.max(np.abs(gb - ga)) > 1e-6 * np.max(np.abs(ga))


def test_cost_by_hand_with_other_weights_and_actuators():
    # The settings vector's layout, checked against numpy: weights, reference, ranges and the
    # power coefficients all taken from the config and ActuatorParams.
    act = ActuatorParams(n_fan_min_rpm=200.0, n_fan_max_rpm=2400.0, n_pump_min_rpm=1600.0,
                         n_pump_max_rpm=5000.0, fan_c1_w=0.9, pump_c3_w_per_rpm3=5e-9)
    params = Params(actuators=act)
    cfg = NMPCConfig(k1=70.0, k2=0.025, t_ref_c=47.0, **SMALL)
    pr = NMPCProblem(cfg, params)
    np.testing.assert_array_equal(pr.lb_rpm, [200.0, 1600.0])
    np.testing.assert_array_equal(pr.ub_rpm, [2400.0, 5000.0])
    preview = synthetic_disturbances(600, 38.0, seed=3)[300:330]
    moves = np.array([[900.0, 3000.0], [1300.0, 4100.0]])
    x0 = np.array([85.0, 75.0, 70.0, 54.0, 50.0])
    xs = pr.predict_rpm(moves, x0, preview)
    u = np.array([moves[min(i, pr.c - 1)] for i in range(pr.p + 1)])
    power_w = fan_power_w(u[:, 0], params) + pump_power_w(u[:, 1], params)
    expected = np.sum(cfg.k1 * np.maximum(xs[:, 3] - cfg.t_ref_c, 0) ** 2
                      + cfg.k2 * cfg.ts_s * power_w)
    assert pr.cost_rpm(moves, x0, preview) == pytest.approx(expected, rel=1e-12)


def test_pump_range_of_the_actuators_bounds_the_nmpc():
    # ActuatorParams owns the range: a 5000 rpm pump limit is never planned or commanded,
    # even hot, where the NMPC wants full cooling (it sits at the new limit).
    params = Params(actuators=ActuatorParams(n_pump_max_rpm=5000.0))
    ctrl = NMPCController(params=params)
    cmd = Command(2570.0, 5000.0)
    for _ in range(4):
        cmd = ctrl.step(_measurement(np.full(5, 60.0), last=cmd))
        assert cmd.n_pump_rpm <= 5000.0 + 1e-9
        assert np.all(ctrl.problem.to_rpm(ctrl._plan)[:, 1] <= 5000.0 + 1e-9)
    assert ctrl.fallbacks == 0
    assert cmd.n_pump_rpm == pytest.approx(5000.0, abs=1e-6)
