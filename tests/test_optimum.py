"""The whole-cycle optimum: converged, replayed exactly, a lower bound of every controller's J."""

from __future__ import annotations

import json

import numpy as np
import pytest

from truckcool.control.nmpc.solvers import SolveError
from truckcool.control.optimum import OptimumProblem, plan_optimum
from truckcool.simulation import run_case
from truckcool.simulation.config import load_run_config
from truckcool.simulation.loop import disturbance_matrix, initial_state

CYCLE, AMBIENT_C = "vecto-long-haul", 35.0
DURATION_S = 905.0  # 904 one-second intervals: 91 stages, the last one 4 s long


@pytest.fixture(scope="module")
def short_runs(vecto_dir):
    """The optimum and the three feedback controllers on the first 15 min of Long Haul."""
    kw = {"cycles_dir": vecto_dir, "duration_s": DURATION_S}
    return {k: run_case(CYCLE, AMBIENT_C, k, **kw) for k in ("optimum", "nmpc", "pi", "rb")}


def test_replay_matches_the_prediction_and_its_cost(short_runs):
    opt = short_runs["optimum"]
    s = opt.summary
    assert s["optimum_status"] == "Solve_Succeeded" and s["optimum_iterations"] > 0
    # the simulator's states at every 10 s sample are the OCP's predicted ones
    assert 0 < s["optimum_replay_err_k"] < 1e-5  # 0 would mean nothing was compared
    # J of the replay (control.cost, as for every run) is the OCP's optimal value
    assert s["j_total"] == pytest.approx(s["optimum_j_predicted"], rel=1e-7)
    assert s["j_total"] == pytest.approx(s["j_temp"] + s["j_energy"])


def test_optimum_is_a_lower_bound_of_every_controller(short_runs):
    j_opt = short_runs["optimum"].summary["j_total"]
    for kind in ("nmpc", "pi", "rb"):
        assert j_opt < short_runs[kind].summary["j_total"], kind


def test_moves_respect_boxes_and_rate_limits(short_runs):
    cfg = load_run_config()
    res = short_runs["optimum"].result
    moves = res.inputs[:-1:10, 5:7]
    lb, ub = cfg.actuators.lb_rpm, cfg.actuators.ub_rpm
    assert np.all(moves >= lb - 1e-6) and np.all(moves <= ub + 1e-6)
    rate = np.array([cfg.nmpc.d_fan_max_rpm, cfg.nmpc.d_pump_max_rpm])
    steps = np.abs(np.diff(np.vstack([lb, moves]), axis=0))  # the first from the initial command
    assert np.all(steps <= rate * (1 + 1e-6))


def _problem(vecto_dir, duration_s, **nmpc):
    from truckcool.cycles import load_cycle
    from truckcool.vehicle import build_disturbances

    cfg = load_run_config(nmpc_overrides=nmpc or None)
    dist = build_disturbances(load_cycle(CYCLE, vecto_dir), AMBIENT_C, vehicle_params=cfg.vehicle)
    dist = dist[dist["t_s"] <= duration_s].reset_index(drop=True)
    return disturbance_matrix(dist), initial_state(dist), cfg


def test_restart_from_another_guess_reaches_the_same_optimum(vecto_dir):
    d, x0, cfg = _problem(vecto_dir, 600)
    n = OptimumProblem(d, x0, cfg.nmpc, cfg.params).n
    lb, ub = cfg.actuators.lb_rpm, cfg.actuators.ub_rpm
    rng = np.random.default_rng(7)
    guesses = [None, np.tile(ub, (n, 1)), lb + rng.uniform(size=(n, 2)) * (ub - lb)]
    j = [plan_optimum(d, x0, cfg.nmpc, cfg.params, guess_moves_rpm=g).solution.j_total
         for g in guesses]
    # and the exact Hessian (the default leaves out the intervals' state curvature)
    j.append(plan_optimum(d, x0, cfg.nmpc, cfg.params, hessian="exact").solution.j_total)
    assert max(j) - min(j) <= 1e-4 * min(j), j


def test_unconverged_solve_is_an_error(vecto_dir):
    cfg = load_run_config(overrides=[("optimum.ipopt_max_iter", 2)])
    with pytest.raises(SolveError, match="did not converge"):
        run_case(CYCLE, AMBIENT_C, "optimum", cycles_dir=vecto_dir, duration_s=300, config=cfg)


def test_a_lower_reference_costs_more_and_runs_cooler(vecto_dir):
    d, x0, cfg = _problem(vecto_dir, 900)
    hot = load_run_config(nmpc_overrides={"t_ref_c": 47.0})
    sol = [plan_optimum(d, x0, c.nmpc, c.params).solution for c in (cfg, hot)]
    # a lower reference penalises every trajectory more: the optimum costs more, and it
    # runs cooler, so it uses more energy
    assert sol[1].j_total > sol[0].j_total
    assert np.max(sol[1].states_c[:, 3]) < np.max(sol[0].states_c[:, 3])


def test_cli_optimum_writes_the_simulate_files(tmp_path, vecto_dir, capsys):
    from truckcool.cli.main import main

    out = tmp_path / "opt"
    assert main(["optimum", "--cycle", CYCLE, "--ambient", "35", "--duration", "200",
                 "--cycles-dir", str(vecto_dir), "--out", str(out), "--no-html", "--json"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "optimum"
    assert {"j_total", "j_temp", "j_energy", "optimum_status", "optimum_iterations",
            "optimum_solve_s"} <= set(summary)
    assert (out / "timeseries.parquet").is_file()
    capsys.readouterr()
    assert main(["optimum", "--cycle", CYCLE, "--ambient", "95", "--duration", "200",
                 "--cycles-dir", str(vecto_dir), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1
    assert not (tmp_path / "bad").exists()


def _row(controller, j, **extra):
    base = {"status": "ok", "cycle": CYCLE, "ambient_c": AMBIENT_C, "controller": controller,
            "label": controller, "e_cs_kwh_per_km": 0.01, "t_cl1_mean_c": 45.0,
            "t_cl1_max_c": 48.0, "j_total": j, "energy_kwh": 1.0, "wall_s": 1.0}
    return {**base, **extra}


def test_tables_get_j_and_the_gap_to_the_optimum_only_when_it_ran():
    import pandas as pd

    from truckcool.report.tables import energy_table, horizons_markdown

    rows = [_row("nmpc", 105.0), _row("pi", 120.0), _row("optimum", 100.0)]
    with_opt = energy_table(pd.DataFrame(rows), CYCLE, [AMBIENT_C], ["nmpc", "pi", "optimum"])
    assert "gap to optimum (%)" in with_opt
    nmpc_line = next(ln for ln in with_opt.splitlines() if "| NMPC |" in ln)
    assert "| 105 | 5.00 |" in nmpc_line
    pi_line = next(ln for ln in with_opt.splitlines() if "| PI (paper) |" in ln)
    assert "| 120 | 20.00 |" in pi_line
    without = energy_table(pd.DataFrame(rows[:2]), CYCLE, [AMBIENT_C], ["nmpc", "pi"])
    assert "gap to optimum" not in without
    # Table 6: the optimum is the reference row; another T_s sums J on another grid
    hz = [_row("nmpc", 103.0, label="T3", nmpc_ts_s=10.0, nmpc_prediction_horizon=12,
               nmpc_control_horizon=6),
          _row("nmpc", 90.0, label="T1", nmpc_ts_s=5.0, nmpc_prediction_horizon=12,
               nmpc_control_horizon=6),
          _row("optimum", 100.0, label="optimum")]
    text = horizons_markdown(pd.DataFrame(hz))
    assert "| 103 | 3.00 |" in next(ln for ln in text.splitlines() if ln.startswith("| T3 "))
    assert "other T_s" in next(ln for ln in text.splitlines() if ln.startswith("| T1 "))
    assert any(ln.startswith("| optimum ") for ln in text.splitlines())


def test_pareto_front_interpolates_at_equal_penalty_and_makes_no_claim_outside():
    import pandas as pd

    from truckcool.studies.pareto import Front, savings

    pts = pd.DataFrame([
        # PI: penalty rises as its energy falls; one dominated point (more energy, more penalty)
        {"family": "pi", "label": "a", "energy_kwh": 10.0, "penalty": 0.0, "above_ref_s": 0,
         "paper_setting": False},
        {"family": "pi", "label": "b", "energy_kwh": 6.0, "penalty": 100.0, "above_ref_s": 50,
         "paper_setting": True},
        {"family": "pi", "label": "c", "energy_kwh": 7.0, "penalty": 150.0, "above_ref_s": 60,
         "paper_setting": False},
        {"family": "pi", "label": "d", "energy_kwh": 4.0, "penalty": 200.0, "above_ref_s": 90,
         "paper_setting": False},
        {"family": "nmpc", "label": "n", "energy_kwh": 4.5, "penalty": 50.0, "above_ref_s": 95,
         "paper_setting": True},
    ])
    front = Front.of(pts[pts["family"] == "pi"])
    assert list(front.penalty) == [0.0, 100.0, 200.0]  # the dominated point left out
    assert front.energy_at(50.0) == pytest.approx(8.0)
    assert np.isnan(front.energy_at(250.0))
    sav = savings(pts).iloc[0]
    # paper-style: against PI at its own setting (6 kWh); at equal penalty: against 8 kWh
    assert sav["saving_paper_pct"] == pytest.approx(25.0)
    assert sav["saving_equal_pct"] == pytest.approx(43.75)
    assert np.isnan(savings(pts, "above_ref_s").iloc[0]["saving_equal_pct"])  # beyond 90 s


def test_threads_change_nothing_but_the_speed(vecto_dir):
    d, x0, cfg = _problem(vecto_dir, 400)
    j = [plan_optimum(d, x0, cfg.nmpc, cfg.params, threads=t).solution for t in (1, 2)]
    assert j[0].iterations == j[1].iterations
    np.testing.assert_allclose(j[0].moves_rpm, j[1].moves_rpm, rtol=0, atol=1e-9)


def test_gap_frame_compares_each_nmpc_run_with_the_optimum_of_its_own_cycle():
    import pandas as pd

    from truckcool.studies.pareto import gap_frame, gap_scenarios

    df = pd.DataFrame([_row("nmpc", 110.0, label="p12 c6 sub2", nmpc_solve_ms_p50=0.8),
                       _row("optimum", 100.0),
                       _row("nmpc", 42.0, cycle="selv-like", label="p12 c6 sub2",
                            nmpc_solve_ms_p50=0.9),
                       _row("optimum", 40.0, cycle="selv-like")])
    gaps = gap_frame(df).set_index("cycle")["gap_pct"]
    assert gaps[CYCLE] == pytest.approx(10.0) and gaps["selv-like"] == pytest.approx(5.0)
    runs = gap_scenarios([CYCLE], AMBIENT_C)
    assert [r.controller for r in runs].count("optimum") == 1
    # the default substeps are not an override, so earlier studies keep their scenario ids
    assert dict(runs[0].nmpc) == {"prediction_horizon": 12, "control_horizon": 6}


def test_a_scenario_may_set_the_prediction_substeps():
    from truckcool.studies.scenario import Scenario

    s = Scenario.make(CYCLE, AMBIENT_C, "nmpc", nmpc={"prediction_substeps": 1})
    assert s.nmpc_overrides() == {"prediction_substeps": 1}
    assert isinstance(s.nmpc_overrides()["prediction_substeps"], int)
