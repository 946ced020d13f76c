"""Studies with real simulations (``simulation.run_case``) on truncated VECTO cycles:
the comparison CLI end to end, resuming, fingerprint-driven recomputation, failures."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.simulation import SUMMARY_KEYS, run_case
from truckcool.studies import ExecutionConfig, Scenario, StudyFiles, StudyStore, run_study

CYCLES = ("vecto-long-haul", "vecto-urban-delivery")
DURATION_S = 900.0


def _compare(out: Path, cycles_dir: Path, *extra: str) -> list[str]:
    return ["compare", "--out", str(out), "--cycles", ",".join(CYCLES), "--ambients", "30,40",
            "--controllers", "rb,pi", "--duration", f"{DURATION_S:g}", "--cycles-dir",
            str(cycles_dir), "--no-progress", *extra]


def _mtimes(out: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in (out / "scenarios").glob("*.json")}


@pytest.fixture(scope="module")
def cycles_dir_module(vecto_dir) -> Path:
    """The VECTO cycles folder (as the ``cycles_dir`` fixture, for module-scoped use)."""
    return vecto_dir


@pytest.fixture(scope="module")
def study(tmp_path_factory, cycles_dir_module) -> Path:
    """One 8-scenario comparison on two local processes, shared by the tests below."""
    out = tmp_path_factory.mktemp("compare")
    assert main(_compare(out, cycles_dir_module, "--jobs", "2")) == 0
    return out


def test_compare_writes_one_row_per_scenario_with_the_summary_keys(study):
    df = pd.read_csv(study / "results.csv")
    assert len(df) == 8 and df["scenario_id"].is_unique and set(df["status"]) == {"ok"}
    assert set(SUMMARY_KEYS) <= set(df.columns)
    assert {(r.cycle, r.ambient_c, r.controller) for r in df.itertuples()} == {
        (c, a, k) for c in CYCLES for a in (30.0, 40.0) for k in ("rb", "pi")}
    # energy bookkeeping: E_CS = E_pump + E_fan and e_CS = E_CS / distance
    assert (df["energy_kwh"] - df["energy_pump_kwh"] - df["energy_fan_kwh"]).abs().max() < 1e-12
    assert ((df["e_cs_kwh_per_km"] * df["distance_km"] - df["energy_kwh"]).abs() < 1e-12).all()
    assert (df["duration_s"] <= DURATION_S).all() and (df["distance_km"] > 1).all()
    # a warmer ambient never needs less cooling energy, for either controller and cycle
    for (c, k), g in df.groupby(["cycle", "controller"]):
        e = g.set_index("ambient_c")["energy_kwh"]
        assert e[40.0] >= e[30.0], (c, k)


def test_a_study_result_equals_a_direct_run(study, cycles_dir_module):
    rec = json.loads(next((study / "scenarios").glob("vecto-urban-delivery_40C_pi_*.json"))
                     .read_text())
    direct = run_case("vecto-urban-delivery", 40.0, "pi", cycles_dir=cycles_dir_module,
                      duration_s=DURATION_S).summary
    for key in ("energy_kwh", "t_cl1_mean_c", "t_cl1_max_c", "t_m_max_c", "distance_km"):
        assert rec["summary"][key] == pytest.approx(direct[key], rel=1e-12), key


def test_stored_time_series_matches_its_summary(study):
    store = StudyStore(study)
    for rec in store.records():
        ts = store.read_timeseries(rec)
        assert {"t_s", "s_m", "t_cl1_c"} <= set(ts.columns)
        assert ts["s_m"].is_monotonic_increasing
        assert ts["t_s"].iloc[-1] == pytest.approx(rec["summary"]["duration_s"])
        # 900 rows are not decimated: the float32 series reproduces the summary statistics
        assert ts["t_cl1_c"].mean() == pytest.approx(rec["summary"]["t_cl1_mean_c"], abs=1e-3)
        assert ts["t_cl1_c"].max() == pytest.approx(rec["summary"]["t_cl1_max_c"], abs=1e-3)


def test_tables_and_figures_follow_the_paper_layout(study):
    md = (study / "tables.md").read_text()
    for cycle, energy, comp in (("vecto-long-haul", "Table 14", "Table 15"),
                                ("vecto-urban-delivery", "Table 16", "Table 17")):
        assert f"## {cycle}" in md and energy in md and comp in md
    assert md.count("| Limit |") == 2 and "Cycles truncated to 900 s" in md
    for cycle in CYCLES:
        png = study / "figures" / f"tcl1_{cycle}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (study / "tables.md").unlink()
    assert main(["study", "report", str(study), "--no-figures"]) == 0
    assert (study / "tables.md").read_text() == md


def test_rerun_skips_done_scenarios_and_a_changed_config_recomputes_them(study, tmp_path,
                                                                         cycles_dir_module, capsys):
    before = _mtimes(study)
    capsys.readouterr()
    assert main(_compare(study, cycles_dir_module, "--jobs", "1", "--no-figures")) == 0
    assert "0 computed," in " ".join(capsys.readouterr().err.split()) and _mtimes(study) == before
    # new content of the run configuration -> every scenario is recomputed in place
    cfg = tmp_path / "run.toml"
    cfg.write_text("[circuit]\nm_cl1_kg = 30.0\n")
    copy = tmp_path / "copy"
    for sub in ("scenarios", "timeseries"):
        (copy / sub).mkdir(parents=True)
        for p in (study / sub).iterdir():
            (copy / sub / p.name).write_bytes(p.read_bytes())
    for name in ("study.json", "run.json"):
        (copy / name).write_bytes((study / name).read_bytes())
    old = {r["scenario_id"]: r for r in StudyStore(copy).records()}
    # replacing results made with another configuration needs --overwrite (run.json)
    assert main(_compare(copy, cycles_dir_module, "--jobs", "1", "--no-figures",
                         "--config", str(cfg))) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {copy}: was made with a different config.circuit.m_cl1_kg")
    assert "--overwrite" in err and "\n" not in err
    assert {r["scenario_id"]: r for r in StudyStore(copy).records()} == old
    assert main(_compare(copy, cycles_dir_module, "--jobs", "1", "--no-figures",
                         "--config", str(cfg), "--overwrite")) == 0
    assert "8 computed" in " ".join(capsys.readouterr().err.split())
    new = {r["scenario_id"]: r for r in StudyStore(copy).records()}
    assert new.keys() == old.keys()
    assert all(new[i]["fingerprint"] != old[i]["fingerprint"] for i in new)
    # a heavier coolant node changes the temperatures: the rerun really simulated again
    assert any(new[i]["summary"]["t_cl1_max_c"] != old[i]["summary"]["t_cl1_max_c"] for i in new)


def test_a_failing_scenario_is_recorded_and_does_not_stop_the_others(tmp_path, cycles_dir_module):
    good = Scenario.make("vecto-long-haul", 35, "rb", duration_s=300)
    bad = Scenario.make("vecto-long-haul", 35, "pi", duration_s=1.0)  # run_case refuses < 2 s
    files = StudyFiles(cycles_dir=cycles_dir_module)
    run = run_study("compare", [bad, good], tmp_path, files=files,
                    execution=ExecutionConfig(jobs=1), progress=False)
    assert run.computed == [good.scenario_id] and run.failed == [bad.scenario_id]
    rec = StudyStore(tmp_path).read_record(bad.scenario_id)
    assert rec["status"] == "error" and "duration" in rec["error"] and rec["traceback"]
    # rerun: the good one is kept, the failed one is tried again
    again = run_study("compare", [bad, good], tmp_path, files=files,
                      execution=ExecutionConfig(jobs=1), progress=False)
    assert again.skipped == [good.scenario_id] and again.failed == [bad.scenario_id]
    from truckcool.report import build_report

    files_out = build_report(tmp_path, figures=False)
    assert (files_out.n_ok, files_out.n_failed) == (1, 1)
    assert "FAILED: InputError" in (tmp_path / "tables.md").read_text()


HOT_START = "[simulation]\ninitial_state_c = [75.0, 72.0, 70.0, 56.0, 54.0]\n"
"""A hot circuit (T_cl1 8 K above the 48 degC reference) so the NMPC must cool at once."""


def _horizons(tmp_path: Path, *extra: str) -> pd.DataFrame:
    cfg = tmp_path / "hot.toml"
    cfg.write_text(HOT_START)
    out = tmp_path / "horizons"
    assert main(["study", "horizons", "--out", str(out), "--duration", "120", "--config",
                 str(cfg), "--jobs", "2", "--no-progress", *extra]) == 0
    df = pd.read_csv(out / "results.csv").set_index("label")
    assert set(df["status"]) == {"ok"}
    # the override reached the controller: one NLP per sample, 120 s / Ts samples
    for label, row in df[df["controller"] == "nmpc"].iterrows():
        assert abs(row["nmpc_steps"] - 120 / row["nmpc_ts_s"]) <= 1, label
    # the whole-cycle optimum is the reference row (--no-optimum leaves it out)
    assert (df["controller"] == "optimum").sum() == (0 if "--no-optimum" in extra else 1)
    if "optimum" in df.index and "T3" in df.index:  # the same cost on the same 10 s grid
        assert df.loc["optimum", "j_total"] <= df.loc["T3", "j_total"]
    assert (out / "figures" / "energy_vs_compute.png").read_bytes()[:4] == b"\x89PNG"
    return df[df["controller"] == "nmpc"]


def test_horizon_study_applies_the_chosen_table6_configurations(tmp_path, capsys):
    # two configurations keep the default run short (each new (Ts, p) compiles its own NLP)
    df = _horizons(tmp_path, "--only", "T1,T3")
    assert list(df.index) == ["T1", "T3"] and list(df["nmpc_ts_s"]) == [5, 10]
    assert list(df["nmpc_prediction_horizon"]) == [12, 12]
    md = capsys.readouterr().out
    assert "| T1 | 5 | 12 | 6 |" in md and "| 327 | 18.53 |" in md  # paper beside ours


@pytest.mark.slow
def test_horizon_study_runs_all_five_table6_configurations(tmp_path, capsys):
    df = _horizons(tmp_path)
    assert list(df.index) == ["T1", "T2", "T3", "T4", "T5"]
    assert list(df["nmpc_ts_s"]) == [5, 5, 10, 2, 10]
    assert list(df["nmpc_prediction_horizon"]) == [12, 24, 12, 60, 24]
    assert "| T4 | 2 | 60 | 6 |" in capsys.readouterr().out


def test_weight_study_orders_energy_and_temperature_like_the_paper(tmp_path, capsys):
    cfg = tmp_path / "hot.toml"
    cfg.write_text(HOT_START)
    out = tmp_path / "weights"
    assert main(["study", "weights", "--out", str(out), "--duration", "300", "--config",
                 str(cfg), "--jobs", "1", "--no-progress", "--no-figures"]) == 0
    df = pd.read_csv(out / "results.csv")
    assert len(df) == 9 and set(df["status"]) == {"ok"}
    assert list(df["controller"]) == ["nmpc"] * 7 + ["pi", "rb"]
    w = df[df["controller"] == "nmpc"].set_index(["nmpc_k1", "nmpc_k2"])
    # a heavier temperature weight buys a cooler circuit with more energy (paper 3.12) ...
    assert w.loc[(200, 0.02), "energy_kwh"] >= w.loc[(10, 0.02), "energy_kwh"]
    assert w.loc[(200, 0.02), "t_cl1_mean_c"] <= w.loc[(10, 0.02), "t_cl1_mean_c"]
    # ... and a heavier energy weight the opposite
    assert w.loc[(50, 0.08), "energy_kwh"] <= w.loc[(50, 0.005), "energy_kwh"]
    md = capsys.readouterr().out
    assert "0.03640" in md and "61.80" in md and "> 60 degC" in md


def test_a_parameter_sweep_runs_each_scenario_on_its_own_parameters(tmp_path, cycles_dir_module):
    """The Python API's hook for uncertainty studies: per-scenario circuit overrides."""
    cfg = tmp_path / "hot.toml"
    cfg.write_text(HOT_START)
    resistances = (5e-4, 7.5e-4, 1.5e-3)
    scenarios = [Scenario.make("vecto-urban-delivery", 35, "pi", duration_s=600,
                               params={"circuit.r_aux_cl_k_per_w": r}, label=f"R={r:g}")
                 for r in resistances]
    run = run_study("sweep", scenarios, tmp_path / "sweep",
                    files=StudyFiles(params_file=cfg, cycles_dir=cycles_dir_module),
                    execution=ExecutionConfig(jobs=2), progress=False)
    assert len(run.computed) == 3
    summaries = [r["summary"] for r in run.records]
    # the study's [simulation] table survived the merge: every run started hot
    assert all(s["initial_state_c"] == [75.0, 72.0, 70.0, 56.0, 54.0] for s in summaries)
    # a larger aux-to-coolant resistance holds the same heat at a larger temperature drop
    drops = [s["t_aux_mean_c"] - s["t_cl1_mean_c"] for s in summaries]
    assert drops[0] < drops[1] < drops[2]
    from truckcool.report import build_report

    build_report(tmp_path / "sweep", figures=False)
    md = (tmp_path / "sweep" / "tables.md").read_text()
    assert "# Study 'sweep'" in md and "| R=0.0015 |" in md
    df = pd.read_csv(tmp_path / "sweep" / "results.csv")
    assert list(df["param_circuit.r_aux_cl_k_per_w"]) == list(resistances)
