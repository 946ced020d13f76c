"""The NMPC in the closed loop of the simulator: limits, behaviour, failures, reporting."""

from __future__ import annotations

import numpy as np
import pytest

from synthetic_disturbances import synthetic_frame
from truckcool.control.base import Command, Measurement
from truckcool.control.nmpc import NMPCConfig, NMPCController, SolveError
from truckcool.params import Params
from truckcool.simulation import simulate

DIAGNOSTIC_KEYS = {"nmpc_solve_ms_mean", "nmpc_solve_ms_p50", "nmpc_solve_ms_p99",
                   "nmpc_solve_ms_max", "nmpc_steps", "nmpc_fallbacks", "rtf"}


@pytest.fixture(scope="module")
def controller() -> NMPCController:
    return NMPCController()


@pytest.fixture(scope="module")
def hot_run(controller):
    frame = synthetic_frame(1800, 38.0, seed=1)
    return simulate(controller, frame, x0=np.full(5, 45.0)), controller.diagnostics()


def _commands(result):
    return result.inputs[:, 5:][::10]  # one row per 10 s sample


def test_interface(controller):
    assert controller.name == "nmpc"
    assert controller.sample_time_s == 10.0
    assert controller.preview_s == 120


def test_bounds_and_rate_limits_hold_every_sample(hot_run):
    result, _ = hot_run
    cmd = _commands(result)
    assert np.all(cmd[:, 0] >= 0) and np.all(cmd[:, 0] <= 2570 + 1e-6)
    assert np.all(cmd[:, 1] >= 1400 - 1e-6) and np.all(cmd[:, 1] <= 5600 + 1e-6)
    steps = np.abs(np.diff(np.vstack([[0.0, 1400.0], cmd]), axis=0))
    assert np.all(steps[:, 0] <= 514 + 1e-6) and np.all(steps[:, 1] <= 1400 + 1e-6)


def test_diagnostics_report_exactly_the_agreed_keys(hot_run):
    result, diag = hot_run
    assert set(diag) == DIAGNOSTIC_KEYS
    assert diag["nmpc_steps"] == 180 and diag["nmpc_fallbacks"] == 0
    assert diag["nmpc_solve_ms_p50"] <= diag["nmpc_solve_ms_p99"] <= diag["nmpc_solve_ms_max"]
    assert diag["rtf"] == pytest.approx(diag["nmpc_solve_ms_mean"] / 1e3 / 10.0)
    assert result.summary["nmpc_steps"] == 180


def test_hot_circuit_cools_cheapest_first_and_holds_t_cl1_near_48(hot_run):
    result, _ = hot_run
    cmd = _commands(result)
    t_cl1 = result.states_c[::10, 3]
    # Until the coolant approaches 48 degC nothing is spent beyond the pump floor.
    cold = t_cl1 < 46.0
    assert cold.sum() > 3
    np.testing.assert_allclose(cmd[cold], np.tile([0.0, 1400.0], (cold.sum(), 1)), atol=1e-3)
    # The fan (cheaper per watt rejected at low speed) comes on before the pump leaves 1400 rpm.
    fan_on = int(np.argmax(cmd[:, 0] > 1.0))
    pump_up = int(np.argmax(cmd[:, 1] > 1401.0))
    assert 0 < fan_on < pump_up
    # Under ~20 kW at 38 degC the violation is traded against energy: a few kelvin at most.
    assert result.states_c[:, 3].max() < 52.0


def test_cold_circuit_keeps_the_energy_minimum():
    # Far below 48 degC only the energy term counts: fan off, pump at its 1400 rpm floor.
    ctrl = NMPCController()
    preview = np.tile([1000.0, 5000.0, 50.0, 0.3, 20.0], (120, 1))
    meas = Measurement(0.0, np.full(5, 25.0), preview[0], preview, Command(1028.0, 4200.0))
    cmd = ctrl.step(meas)
    assert cmd.n_fan_rpm == pytest.approx(514.0, abs=1e-3)  # down by one rate step
    assert cmd.n_pump_rpm == pytest.approx(2800.0, abs=1e-3)
    for _ in range(3):
        meas = Measurement(0.0, np.full(5, 25.0), preview[0], preview, cmd)
        cmd = ctrl.step(meas)
    assert cmd == pytest.approx(Command(0.0, 1400.0), abs=1e-3)


class _FailingSolver:
    """Wraps the real solver; fails (raise or NaN) at the listed call numbers."""

    def __init__(self, solver, raise_at=(), nan_at=()):
        self.solver, self.raise_at, self.nan_at, self.calls = solver, set(raise_at), set(nan_at), 0

    def reset(self):
        self.calls = 0
        self.solver.reset()

    def solve(self, *args):
        self.calls += 1
        if self.calls in self.raise_at:
            raise SolveError("injected failure")
        result = self.solver.solve(*args)
        if self.calls in self.nan_at:
            result.w = np.full_like(result.w, np.nan)
        return result


def test_injected_failures_fall_back_and_are_counted():
    ctrl = NMPCController()
    # call 1 fails: no plan yet -> safe command; 20, 21 (raise, NaN): shifted plan twice;
    # 40..46: 5 shifted plans (c - 1), then the safe command for the remaining 2.
    raise_at = {1, 20, 40, 41, 42, 43, 44, 45, 46}
    ctrl.solver = _FailingSolver(ctrl.solver, raise_at=raise_at, nan_at={21})
    frame = synthetic_frame(900, 38.0, seed=2)
    result = simulate(ctrl, frame, x0=np.full(5, 50.0))
    diag = ctrl.diagnostics()
    assert diag["nmpc_steps"] == 90
    assert diag["nmpc_fallbacks"] == 10 == result.summary["nmpc_fallbacks"]
    assert ctrl.fallback_counts == {"shifted_plan": 7, "safe_command": 3}
    cmd = _commands(result)
    # safe command at the first sample: one rate step towards full cooling from (0, 1400)
    np.testing.assert_allclose(cmd[0], [514.0, 2800.0])
    # after c - 1 shifted plans, the safe command ramps up within the rate limits
    steps = np.abs(np.diff(cmd, axis=0))
    assert np.all(steps[:, 0] <= 514 + 1e-6) and np.all(steps[:, 1] <= 1400 + 1e-6)
    # samples 39..43 fail with a plan left (shifted), 44 and 45 ramp to full cooling
    assert np.all(cmd[44] >= cmd[43] - 1e-9) and np.all(cmd[45] >= cmd[44] - 1e-9)
    assert np.all(cmd[45] > cmd[43]) or np.all(cmd[45] == [2570.0, 5600.0])
    assert np.all(np.isfinite(result.states_c))


def test_non_finite_measurement_falls_back_instead_of_crashing(controller):
    controller.reset()
    preview = np.tile([1000.0, 15000.0, 50.0, 0.3, 35.0], (120, 1))
    good = Measurement(0.0, np.full(5, 50.0), preview[0], preview, Command(0.0, 1400.0))
    first = controller.step(good)
    bad = Measurement(10.0, np.array([50.0, np.nan, 50.0, 50.0, 50.0]), preview[0], preview,
                      first)
    cmd = controller.step(bad)
    assert np.isfinite(cmd.n_fan_rpm) and np.isfinite(cmd.n_pump_rpm)
    assert controller.diagnostics()["nmpc_fallbacks"] == 1
    assert "non-finite" in controller.last_error


def test_controller_model_is_its_own_params():
    # The controller predicts with the params it was given, not the plant's.
    from truckcool.control.nmpc import NMPCProblem
    from truckcool.thermal import Plant
    weak = Params().with_circuit(a1_rad=0.8 * Params().circuit.a1_rad)
    pr = NMPCProblem(NMPCConfig(prediction_substeps=10, prediction_horizon=2,
                                control_horizon=1), weak)
    preview = np.tile([2000.0, 18000.0, 40.0, 0.3, 38.0], (20, 1))
    x0 = np.full(5, 55.0)
    pred = pr.predict_rpm([[1500.0, 3000.0]], x0, preview)
    u = np.hstack([preview, np.tile([1500.0, 3000.0], (20, 1))])
    np.testing.assert_allclose(pred[-1], Plant(weak).simulate(x0, u, 1.0)[-1], atol=1e-9)
    assert abs(pred[-1, 4] - Plant().simulate(x0, u, 1.0)[-1, 4]) > 0.05


@pytest.mark.slow
def test_mismatched_controller_runs_on_the_nominal_plant():
    weak = Params().with_circuit(a1_rad=0.8 * Params().circuit.a1_rad)
    ctrl = NMPCController(params=weak)
    result = simulate(ctrl, synthetic_frame(900, 38.0, seed=1), x0=np.full(5, 50.0))
    assert ctrl.diagnostics()["nmpc_fallbacks"] == 0
    assert np.all(np.isfinite(result.states_c))


@pytest.mark.slow
def test_other_horizons_run(controller):
    ctrl = NMPCController(NMPCConfig(ts_s=5.0, prediction_horizon=24, control_horizon=6))
    assert ctrl.preview_s == 120 and ctrl.sample_time_s == 5.0
    result = simulate(ctrl, synthetic_frame(300, 38.0, seed=4), x0=np.full(5, 50.0))
    assert ctrl.diagnostics()["nmpc_steps"] == 60 and ctrl.diagnostics()["nmpc_fallbacks"] == 0
    assert np.all(np.isfinite(result.states_c))


def test_previous_command_outside_the_ranges_is_handled():
    # A pump reported at 0 rpm (below its 1400 rpm floor) pins the first move at the floor;
    # one above the ranges starts from the range limits. No fallback either way.
    ctrl = NMPCController()
    preview = np.tile([2000.0, 18000.0, 40.0, 0.3, 38.0], (120, 1))
    x = np.full(5, 52.0)
    cmd = ctrl.step(Measurement(0.0, x, preview[0], preview, Command(0.0, 0.0)))
    assert cmd.n_pump_rpm == pytest.approx(1400.0) and 0.0 <= cmd.n_fan_rpm <= 514.0 + 1e-9
    cmd = ctrl.step(Measurement(10.0, x, preview[0], preview, Command(3000.0, 7000.0)))
    assert cmd.n_pump_rpm == pytest.approx(5600.0) and 2486.0 - 1e-9 <= cmd.n_fan_rpm <= 2570.0
    assert ctrl.diagnostics()["nmpc_fallbacks"] == 0


def test_a_bug_in_the_solver_surfaces_while_a_solver_failure_falls_back(monkeypatch):
    """Failures are not bugs: only SolveError triggers the fallback (issue 13, item 5)."""
    import numpy as np
    import pytest

    from truckcool.control import Command, Measurement
    from truckcool.control.nmpc import NMPCConfig, NMPCController, SolveError

    ctrl = NMPCController(NMPCConfig(prediction_horizon=3, control_horizon=2,
                                     prediction_substeps=1))
    x = np.array([55.0, 54.0, 56.0, 49.0, 47.0])
    d = np.array([3000.0, 15000.0, 60.0, 0.4, 35.0])
    meas = Measurement(0.0, x, d, np.tile(d, (ctrl.preview_s, 1)), Command(1000.0, 3000.0))

    def failing(*args, **kwargs):
        raise SolveError("QP solver DAQP failed")

    monkeypatch.setattr(ctrl.solver, "solve", failing)
    ctrl.step(meas)
    assert ctrl.fallbacks == 1
    for bug in (TypeError("bad call"), ValueError("bad shape"), IndexError("off by one"),
                RuntimeError("not a solver failure")):
        def buggy(*args, _bug=bug, **kwargs):
            raise _bug

        monkeypatch.setattr(ctrl.solver, "solve", buggy)
        with pytest.raises(type(bug)):
            ctrl.step(meas)
    # a wrong preview shape is the caller's bug, not a solver failure
    monkeypatch.undo()
    with pytest.raises(ValueError, match="preview must have shape"):
        ctrl.step(Measurement(0.0, x, d, np.zeros((5, 3)), Command(1000.0, 3000.0)))


def test_offset_free_nmpc_undoes_a_model_error(tmp_path):
    """With R_aux,cl 20 % low in its model, the plain NMPC over-cools (more energy, a cooler
    coolant); the offset-free one estimates the coolant heat it mispredicts and comes back to
    the nominal trade-off, and without a model error it changes next to nothing."""
    from truckcool.simulation import run_case

    def run(toml: str, name: str):
        path = tmp_path / f"{name}.toml"
        path.write_text(toml)
        return run_case("selv-like", 35.0, "nmpc", params_file=path,
                        duration_s=3 * 3600).summary

    wrong = "[controller_circuit]\nr_aux_cl_k_per_w = 6.0e-4\n"
    nominal, plain = run("", "nominal"), run(wrong, "plain")
    fixed = run(wrong + "[nmpc]\noffset_free = true\n", "fixed")
    exact = run("[nmpc]\noffset_free = true\n", "exact")
    e0, t0 = nominal["energy_kwh"], nominal["t_cl1_mean_c"]
    assert plain["energy_kwh"] > 1.03 * e0 and plain["t_cl1_mean_c"] < t0 - 0.1  # over-cools
    assert abs(fixed["energy_kwh"] - e0) < 0.3 * abs(plain["energy_kwh"] - e0)
    assert abs(fixed["t_cl1_mean_c"] - t0) < 0.3 * abs(plain["t_cl1_mean_c"] - t0)
    assert fixed["nmpc_bias_w_mean"] < -1000.0  # the model over-predicts the coolant heat
    assert exact["energy_kwh"] == pytest.approx(e0, rel=0.005)
    assert abs(exact["nmpc_bias_w_mean"]) < 200.0
