"""Studies without simulation: scenario identity and fingerprints, the store, the pools,
the paper's tables as transcribed, and the report builders on hand-made records."""

from __future__ import annotations

import json
import math
import os

import pandas as pd
import pytest

from truckcool.cli.main import main
from truckcool.errors import InputError
from truckcool.report import paper
from truckcool.report.tables import component_table, energy_table, results_frame
from truckcool.studies import (
    TABLE6_CONFIGS,
    TABLE7_CONFIGS,
    ExecutionConfig,
    Scenario,
    StudyFiles,
    StudyStore,
    compare_scenarios,
    fingerprint,
    horizon_scenarios,
    weight_scenarios,
)
from truckcool.studies.executor import open_pool
from truckcool.studies.inputs import resolve_inputs
from truckcool.studies.scenario import ScenarioInputs
from truckcool.studies.store import write_atomic
from truckcool.studies.task import Outcome, decimate


def _inputs(params: str | None = None, cycle: bytes | None = None, ver: str = "1.0") -> ScenarioInputs:
    return ScenarioInputs(params_text=params, params_name="p.toml",
                          cycle_file=None if cycle is None else ("LongHaul.vdri", cycle), version=ver)


# ---------------------------------------------------------------- scenarios and fingerprints

def test_scenario_id_depends_on_spec_only():
    a = Scenario.make("selv-like", 40, "nmpc", nmpc={"k1": 50, "k2": 0.02}, label="x")
    b = Scenario.make("selv-like", 40.0, "nmpc", nmpc={"k2": 0.02, "k1": 50.0}, label="y")
    assert a.scenario_id == b.scenario_id  # order of overrides and label do not matter
    c = Scenario.make("selv-like", 40, "nmpc", nmpc={"k1": 10, "k2": 0.02})
    d = Scenario.make("selv-like", 40, "nmpc", nmpc={"k1": 50, "k2": 0.02}, duration_s=60)
    assert len({a.scenario_id, c.scenario_id, d.scenario_id}) == 3
    assert a.scenario_id.startswith("selv-like_40C_nmpc_")
    assert Scenario.from_spec(json.loads(json.dumps(a.spec()))) == a


def test_fingerprint_covers_params_version_and_cycle_content():
    s = Scenario.make("vecto-long-haul", 35, "pi")
    base = fingerprint(s, _inputs("x = 1", b"cycle"))
    assert fingerprint(s, _inputs("x = 1", b"cycle")) == base
    assert fingerprint(s, _inputs("x = 2", b"cycle")) != base
    assert fingerprint(s, _inputs(None, b"cycle")) != base
    assert fingerprint(s, _inputs("x = 1", b"cycle2")) != base
    assert fingerprint(s, _inputs("x = 1", b"cycle", ver="1.1")) != base
    assert fingerprint(Scenario.make("vecto-long-haul", 30, "pi"), _inputs("x = 1", b"cycle")) != base


@pytest.mark.parametrize("kwargs, fragment", [
    ({"controller": "lqr"}, "unknown controller 'lqr'"),
    ({"controller": "pi", "nmpc": {"k1": 5}}, "NMPC overrides given for controller 'pi'"),
    ({"controller": "nmpc", "nmpc": {"horizon": 5}}, "unknown NMPC setting 'horizon'"),
    ({"controller": "rb", "duration_s": 0}, "must be a positive number"),
    ({"controller": "rb", "ambient_c": 300}, "outside -40..60"),
])
def test_bad_scenarios_are_refused(kwargs, fragment):
    args = {"cycle": "selv-like", "ambient_c": 30, **kwargs}
    with pytest.raises(InputError, match=fragment):
        Scenario.make(args.pop("cycle"), args.pop("ambient_c"), args.pop("controller"), **args)


def test_paper_studies_as_scenarios():
    matrix = compare_scenarios()
    assert len(matrix) == 27 and len({s.scenario_id for s in matrix}) == 27
    assert {(s.cycle, s.ambient_c, s.controller) for s in matrix} == {
        (c, a, k) for c in ("selv-like", "vecto-long-haul", "vecto-urban-delivery")
        for a in (30.0, 35.0, 40.0) for k in ("rb", "pi", "nmpc")}
    hor = horizon_scenarios()
    assert [(o["ts_s"], o["prediction_horizon"], o["control_horizon"])
            for o in (s.nmpc_overrides() for s in hor)] == [
        (5, 12, 6), (5, 24, 6), (10, 12, 6), (2, 60, 6), (10, 24, 6)]
    assert all(isinstance(s.nmpc_overrides()["prediction_horizon"], int) for s in hor)
    assert [h.test for h in TABLE6_CONFIGS] == ["T1", "T2", "T3", "T4", "T5"]
    w = weight_scenarios()
    assert [(s.nmpc_overrides() or {}).get("k1") for s in w] == [10, 50, 200, 50, 50, 10, 200,
                                                                 None, None]
    assert [s.controller for s in w[-2:]] == ["pi", "rb"]
    assert len(weight_scenarios(baselines=False)) == len(TABLE7_CONFIGS) == 7
    assert all(s.cycle == "selv-like" and s.ambient_c == 40.0 for s in hor + w)


def test_longest_scenarios_are_submitted_first():
    short_nmpc = Scenario.make("selv-like", 40, "nmpc", duration_s=100)
    t4 = Scenario.make("selv-like", 40, "nmpc", nmpc={"ts_s": 2, "prediction_horizon": 60},
                       duration_s=100)
    rb = Scenario.make("selv-like", 40, "rb", duration_s=100)
    assert t4.estimated_cost() > short_nmpc.estimated_cost() > rb.estimated_cost()


# ---------------------------------------------------------------- paper transcription

@pytest.mark.parametrize("cycle", sorted(paper.ENERGY_TABLES))
def test_transcribed_energy_tables_agree_with_their_printed_reductions(cycle):
    slips = []
    for (amb, ctrl), row in paper.ENERGY_TABLES[cycle].items():
        if ctrl == "nmpc":
            assert row.reduction_pct is None
            continue
        e_b, e_n = row.e_cs_kwh_per_km, paper.ENERGY_TABLES[cycle][(amb, "nmpc")].e_cs_kwh_per_km
        # the paper computed from unrounded energies: allow e_CS rounded to 5 decimals
        tol = 100 * 0.5e-5 * (1 / e_b + e_n / e_b**2) + 0.006
        if abs(paper.reduction_pct(e_b, e_n) - row.reduction_pct) > tol:
            slips.append((amb, ctrl))
    # the one inconsistency of the printed tables: Table 14, 30 degC, RB (66.90 vs 65.33 %)
    assert slips == ([(30.0, "rb")] if cycle == "vecto-long-haul" else [])


def test_weight_table_marks_only_k1_10_k2_008_as_violating():
    violators = [k for k, r in paper.WEIGHT_TABLE.items() if r.t_cl1_max_c > 60.0]
    assert violators == [(10.0, 0.08)]
    # e_CS = E_CS / distance: every row implies the same ~550 km SeLv distance (SPEC 7)
    for r in paper.WEIGHT_TABLE.values():
        assert r.e_cs_kwh / r.e_cs_kwh_per_km == pytest.approx(550, rel=0.05)


# ---------------------------------------------------------------- inputs

def test_inputs_refuse_unknown_cycle_and_missing_files(tmp_path, monkeypatch):
    monkeypatch.delenv("TRUCKCOOL_CYCLES_DIR", raising=False)
    with pytest.raises(InputError, match="unknown cycle 'selv'; valid: selv-like"):
        resolve_inputs(StudyFiles(), ["selv"])
    with pytest.raises(InputError, match="pass --cycles-dir"):
        resolve_inputs(StudyFiles(), ["vecto-long-haul"])
    with pytest.raises(InputError, match="cannot read cycle 'vecto-urban-delivery'"):
        resolve_inputs(StudyFiles(cycles_dir=tmp_path), ["vecto-urban-delivery"])
    with pytest.raises(InputError, match="nope.toml: cannot read parameter file"):
        resolve_inputs(StudyFiles(params_file=tmp_path / "nope.toml"), ["selv-like"])


def test_a_bad_run_configuration_is_refused_before_anything_runs(tmp_path, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text("[circuit]\nm_oil_kgg = 3.0\n")
    out = tmp_path / "study"
    assert main(["compare", "--out", str(out), "--cycles", "selv-like", "--config", str(cfg),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "run.toml" in err and "m_oil_kgg" in err and "did you mean 'm_oil_kg'" in err
    assert not out.exists()


def test_inputs_read_content_so_an_edited_cycle_changes_the_fingerprint(tmp_path):
    (tmp_path / "LongHaul.vdri").write_text("<s>,<v>,<grad>,<stop>\n0,0,0,1\n")
    s = Scenario.make("vecto-long-haul", 30, "rb")
    fp1 = fingerprint(s, resolve_inputs(StudyFiles(cycles_dir=tmp_path), [s.cycle])[s.cycle])
    (tmp_path / "LongHaul.vdri").write_text("<s>,<v>,<grad>,<stop>\n0,0,0,2\n")
    fp2 = fingerprint(s, resolve_inputs(StudyFiles(cycles_dir=tmp_path), [s.cycle])[s.cycle])
    assert fp1 != fp2


# ---------------------------------------------------------------- store

def _outcome(sid: str, fp: str, status: str = "ok", **summary) -> Outcome:
    ts = pd.DataFrame({"t_s": [0.0, 1.0], "s_m": [0.0, 20.0], "t_cl1_c": [30.0, 30.5]})
    return Outcome(scenario_id=sid, fingerprint=fp, status=status, summary=summary,
                   timeseries=ts if status == "ok" else None, error=None if status == "ok"
                   else "RuntimeError: boom", traceback=None, worker="h:1", started_utc="t0",
                   finished_utc="t1", task_wall_s=0.1)


def test_store_done_only_for_ok_records_with_the_same_fingerprint(tmp_path):
    store = StudyStore(tmp_path)
    store.prepare()
    store.write_outcome(_outcome("a", "fp1", energy_kwh=1.0, x=float("nan")), {"cycle": "c"}, "")
    store.write_outcome(_outcome("b", "fp1", status="error"), {"cycle": "c"}, "")
    assert store.is_done("a", "fp1") and not store.is_done("a", "fp2")
    assert not store.is_done("b", "fp1") and not store.is_done("missing", "fp1")
    rec = store.read_record("a")
    assert rec["summary"]["x"] is None  # NaN stored as JSON null, the file stays valid JSON
    assert store.read_timeseries(rec)["t_cl1_c"].tolist() == [30.0, 30.5]
    # a later failure of the same scenario removes its stale time series
    store.write_outcome(_outcome("a", "fp2", status="error"), {"cycle": "c"}, "")
    assert not store.timeseries_path("a").exists()


def test_atomic_writes_leave_no_temporary_files_and_prepare_removes_stale_ones(tmp_path):
    target = tmp_path / "scenarios" / "x.json"
    write_atomic(target, b"{}")
    write_atomic(target, b'{"a": 1}')
    assert json.loads(target.read_text()) == {"a": 1}
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.json"]
    (target.parent / ".y.json.abc.tmp").write_text("half")  # what a killed writer leaves
    StudyStore(tmp_path).prepare()
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.json"]


def test_one_runner_at_a_time_holds_a_study_directory(tmp_path):
    store = StudyStore(tmp_path)
    with store.lock():
        with pytest.raises(InputError, match=f"another run \\(pid {os.getpid()}\\)"):
            with StudyStore(tmp_path).lock():
                pass
    with store.lock():  # released on exit
        pass


def test_decimate_keeps_first_and_last_rows_and_known_columns():
    n = 10_001
    ts = pd.DataFrame({"t_s": range(n), "s_m": range(n), "t_cl1_c": [40.0] * n, "junk": 0})
    small = decimate(ts, max_rows=1000)
    assert len(small) <= 1001 and list(small.columns) == ["t_s", "s_m", "t_cl1_c"]
    assert small["t_s"].iloc[0] == 0 and small["t_s"].iloc[-1] == n - 1


# ---------------------------------------------------------------- pools

def _square(x: int, power: int) -> int:
    if x < 0:
        raise ValueError("negative")
    return x**power


@pytest.mark.parametrize("jobs", [1, 2])
def test_local_pools_run_every_task_once_and_surface_errors(jobs):
    with open_pool(ExecutionConfig(jobs=jobs), n_tasks=5) as pool:
        futs = {pool.submit(_square, x, pool.share(2)): x for x in (3, 1, -1, 2, 4)}
        got, errors = {}, []
        for f in pool.as_completed(futs):
            try:
                got[futs[f]] = f.result()
            except ValueError as err:
                errors.append(str(err))
    assert got == {3: 9, 1: 1, 2: 4, 4: 16} and errors == ["negative"]
    assert ("serial" in pool.description) == (jobs == 1)


def test_jobs_must_be_positive():
    with pytest.raises(InputError, match="--jobs 0"):
        ExecutionConfig(jobs=0)


# ---------------------------------------------------------------- report builders

def _record(cycle, amb, ctrl, e, t_max=55.0, status="ok", **extra):
    summary = {"e_cs_kwh_per_km": e, "energy_kwh": e * 100, "t_cl1_mean_c": 50.0,
               "t_cl1_max_c": t_max, **{f"{k}_{s}_c": v for k in ("t_aux", "t_cl2", "t_m", "t_oil")
                                         for s, v in (("mean", 50.0), ("max", 55.0))}, **extra}
    return {"scenario_id": f"{cycle}_{amb}_{ctrl}", "label": ctrl, "status": status,
            "error": None if status == "ok" else "InputError: bad", "fingerprint": "f",
            "spec": {"cycle": cycle, "ambient_c": amb, "controller": ctrl, "nmpc": {},
                     "duration_s": None},
            "summary": summary if status == "ok" else {}}


def test_energy_table_reduction_is_relative_to_each_baseline():
    recs = [_record("selv-like", 40.0, "nmpc", 0.03), _record("selv-like", 40.0, "pi", 0.04),
            _record("selv-like", 40.0, "rb", 0.06, t_max=60.5)]
    df = results_frame(recs)
    lines = energy_table(df, "selv-like", [40.0], ["nmpc", "pi", "rb"]).splitlines()
    cells = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:]]
    assert cells[0][1:4] == ["NMPC", "0.03000", "-"]
    assert cells[1][3] == "25.00"          # (0.04 - 0.03) / 0.04
    assert cells[2][3] == "50.00"          # (0.06 - 0.03) / 0.06
    assert cells[2][5] == "60.50 !"        # T_cl1 max above 60 degC is flagged
    assert cells[1][6] == "0.03640" and cells[1][7] == "11.14"  # paper Table 12 beside ours


def test_component_table_flags_limits_and_failed_runs_show_up():
    hot = _record("vecto-long-haul", 35.0, "pi", 0.01, t_oil_max_c=90.0)
    failed = _record("vecto-long-haul", 35.0, "nmpc", 0.0, status="error")
    df = results_frame([hot, failed])
    comp = component_table(df, "vecto-long-haul", [35.0], ["pi", "nmpc"])
    assert "90.0 !" in comp and "| Limit |" in comp and "<110" in comp
    energy = energy_table(df, "vecto-long-haul", [35.0], ["pi", "nmpc"])
    assert "FAILED: InputError: bad" in energy
    assert set(df["status"]) == {"ok", "error"} and math.isnan(df["e_cs_kwh_per_km"].iloc[1])


# ---------------------------------------------------------------- CLI bad input

@pytest.mark.parametrize("args, fragment", [
    (["--cycles", "selv-like,nowhere"], "unknown cycle 'nowhere'"),
    (["--ambients", "30,hot"], "--ambients 'hot': not a number"),
    (["--controllers", "pi,mpc"], "--controllers 'mpc': unknown controller"),
    (["--jobs", "0"], "--jobs 0"),
    (["--duration", "1"], "--duration 1: need at least 2 s"),
])
def test_compare_refuses_bad_options_with_one_line_and_writes_nothing(tmp_path, capsys, args,
                                                                      fragment):
    out = tmp_path / "study"
    assert main(["compare", "--out", str(out), "--no-progress", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and fragment in err and "\n" not in err
    assert not out.exists()


def test_a_study_directory_keeps_its_kind(tmp_path, capsys):
    StudyStore(tmp_path).write_manifest({"kind": "horizons", "scenarios": []})
    assert main(["compare", "--out", str(tmp_path), "--cycles", "selv-like"]) == 2
    assert "holds a 'horizons' study" in capsys.readouterr().err


def test_horizons_refuses_an_unknown_table6_test(tmp_path, capsys):
    assert main(["study", "horizons", "--out", str(tmp_path / "h"), "--only", "T1,T9"]) == 2
    err = capsys.readouterr().err
    assert "--only 'T9': not a Table 6 test; valid: T1, T2, T3, T4, T5" in err
    assert not (tmp_path / "h").exists()


# ---------------------------------------------------------------- per-scenario parameters

def test_parameter_overrides_are_validated_and_part_of_the_identity():
    base = Scenario.make("selv-like", 40, "pi")
    hot = Scenario.make("selv-like", 40, "pi", params={"circuit.r_aux_cl_k_per_w": 1.5e-3})
    assert hot.scenario_id != base.scenario_id
    assert Scenario.from_spec(json.loads(json.dumps(hot.spec()))) == hot
    with pytest.raises(InputError, match="did you mean 'r_aux_cl_k_per_w'"):
        Scenario.make("selv-like", 40, "pi", params={"circuit.r_aux_cl_k_per_ww": 1e-3})
    with pytest.raises(InputError, match="circuit.m_oil_kg = -1.0"):
        Scenario.make("selv-like", 40, "pi", params={"circuit.m_oil_kg": -1.0})
    with pytest.raises(InputError, match="section one of circuit, actuators, controller_circuit"):
        Scenario.make("selv-like", 40, "pi", params={"nmpc.k1": 3.0})
    light = Scenario.make("selv-like", 40, "pi", params={"vehicle.m_payload_kg": 10000.0})
    assert light.scenario_id != base.scenario_id  # payload sweeps through the vehicle table
    with pytest.raises(InputError, match="vehicle.m_payload_kg = -5.0"):
        Scenario.make("selv-like", 40, "pi", params={"vehicle.m_payload_kg": -5.0})


def test_study_config_text_and_scenario_overrides_go_through_the_one_schema():
    from truckcool.simulation import run_config_from_text

    study = "[simulation]\ninitial_state_c = [60.0, 58.0, 57.0, 52.0, 50.0]\n" \
            "[circuit]\nm_oil_kg = 3.0\nm_cl1_kg = 20.0\n"
    cfg = run_config_from_text(study, overrides=(("circuit.m_oil_kg", 4.5),
                                                 ("controller_circuit.m_oil_kg", 3.0)))
    assert cfg.simulation.initial_state_c == (60.0, 58.0, 57.0, 52.0, 50.0)
    assert (cfg.circuit.m_oil_kg, cfg.circuit.m_cl1_kg) == (4.5, 20.0)
    # the controller's model follows the plant except where pinned
    assert (cfg.controller_circuit.m_oil_kg, cfg.controller_circuit.m_cl1_kg) == (3.0, 20.0)
    nested = "[estimator.sensors]\nnoise_std_k = 0.1\n[nmpc]\nmode = \"fast\"\n"
    cfg = run_config_from_text(nested, overrides=(("estimator.sensors.noise_std_k", 0.5),))
    assert cfg.estimator.sensors.noise_std_k == 0.5
    with pytest.raises(InputError, match=r"bench.toml: unknown key 'circuit.m_oil'"):
        run_config_from_text("[circuit]\nm_oil = 1.0\n", source="bench.toml")


def test_integer_overrides_stay_integers_and_types_are_checked():
    sc = Scenario.make("selv-like", 40, "pi", params={"actuators.fan_sets": 3})
    assert dict(sc.params)["actuators.fan_sets"] == 3
    assert isinstance(dict(sc.params)["actuators.fan_sets"], int)
    # a float field given an int is stored as a float: the same scenario id either way
    a = Scenario.make("selv-like", 40, "pi", params={"vehicle.m_payload_kg": 20000})
    b = Scenario.make("selv-like", 40, "pi", params={"vehicle.m_payload_kg": 20000.0})
    assert a.scenario_id == b.scenario_id
    with pytest.raises(InputError, match="actuators.fan_sets = 2.5"):
        Scenario.make("selv-like", 40, "pi", params={"actuators.fan_sets": 2.5})
    # cross-field checks of the schema apply to a scenario's overrides too
    with pytest.raises(InputError, match="n_pump_min_rpm .* must be below n_pump_max_rpm"):
        Scenario.make("selv-like", 40, "pi", params={"actuators.n_pump_min_rpm": 6000.0})
