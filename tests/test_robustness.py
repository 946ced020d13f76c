"""The robustness study: its conditions, which runs it makes, and how savings are computed."""

from __future__ import annotations

import pandas as pd
import pytest

from truckcool.params import CircuitParams
from truckcool.report.robustness import robustness_frame, robustness_markdown
from truckcool.studies.robustness import conditions, robustness_scenarios


def test_conditions_cover_the_issue_and_only_affected_controllers_run():
    conds = conditions({"m_oil_kg": 8.9, "a1_rad": 0.05})
    names = [c.name for c in conds]
    assert names[:5] == ["nominal", "noisy 10 %", "noisy 30 %", "route", "hold"]
    assert "identified model" in names and "EKF (T_cl1, T_cl2 sensors)" in names
    assert len(conds) == 1 + 4 + 1 + 8 + 1 + 9  # ... and the offset-free NMPC per model error
    mitigation = next(c for c in conds if c.name == "R_aux,cl -20 % + offset-free")
    assert mitigation.affects == ("nmpc",) and mitigation.nmpc == {"offset_free": 1.0}
    base = CircuitParams()
    plus = next(c for c in conds if c.name == "Nu_rad +20 %")
    assert plus.params == {"controller_circuit.a1_rad": pytest.approx(base.a1_rad * 1.2),
                           "controller_circuit.a2_rad": pytest.approx(base.a2_rad * 1.2)}
    runs = robustness_scenarios(["selv-like"], 35.0, {"m_oil_kg": 8.9}, duration_s=60)
    by_cond: dict[str, set] = {}
    for sc in runs:
        by_cond.setdefault(sc.label, set()).add(sc.controller)
    assert by_cond["nominal"] == {"nmpc", "pi", "pi-tuned", "rb"}
    assert by_cond["route"] == {"nmpc"}  # a forecast reaches only the NMPC
    assert by_cond["R_aux,cl -20 %"] == {"nmpc", "pi-tuned"}  # the model's users
    assert by_cond["EKF (T_cl1, T_cl2 sensors)"] == {"nmpc", "pi", "pi-tuned", "rb"}
    assert all(sc.estimator == "ekf" for sc in runs if sc.label.startswith("EKF"))
    off = next(sc for sc in runs if sc.label == "R_aux,cl -20 % + offset-free")
    assert off.nmpc_overrides() == {"offset_free": True}
    assert len({sc.scenario_id for sc in runs}) == len(runs)  # every run distinct


def _row(cycle, label, ctrl, e, t_max=50.0, above=100.0):
    return {"status": "ok", "cycle": cycle, "label": label, "controller": ctrl,
            "energy_kwh": e, "t_cl1_max_c": t_max, "t_cl1_above_ref_s": above}


def test_saving_uses_the_baseline_under_the_same_condition_where_it_ran():
    df = pd.DataFrame([
        _row("c", "nominal", "nmpc", 6.0), _row("c", "nominal", "pi", 10.0),
        _row("c", "nominal", "pi-tuned", 8.0), _row("c", "nominal", "rb", 12.0),
        _row("c", "hold", "nmpc", 7.0),
        _row("c", "R +20 %", "nmpc", 5.0), _row("c", "R +20 %", "pi-tuned", 4.0, above=300.0),
        _row("c", "R +20 % + offset-free", "nmpc", 4.5),
    ])
    f = robustness_frame(df).set_index("condition")
    assert f.loc["nominal", "saving_pct_pi"] == pytest.approx(40.0)
    assert f.loc["hold", "saving_pct_pi-tuned"] == pytest.approx(100 * (1 - 7 / 8))  # nominal PI
    assert f.loc["R +20 %", "saving_pct_pi-tuned"] == pytest.approx(100 * (1 - 5 / 4))  # its own
    assert f.loc["R +20 %", "above_ref_s_pi-tuned"] == 300.0
    assert f.loc["R +20 %", "saving_pct_rb"] == pytest.approx(100 * (1 - 5 / 12))
    # the mitigation row compares with the baselines under its model error
    assert f.loc["R +20 % + offset-free", "saving_pct_pi-tuned"] == pytest.approx(
        100 * (1 - 4.5 / 4))
    md = robustness_markdown(df)
    assert "| hold | 7.000 | 30.0 | 12.5 | 41.7 |" in md


def test_robustness_study_runs_end_to_end(tmp_path, monkeypatch):
    from truckcool.report import build_report
    from truckcool.studies import ExecutionConfig, run_study

    runs = robustness_scenarios(["selv-like"], 35.0, {"r_aux_cl_k_per_w": 8.0e-4},
                                duration_s=40)
    out = tmp_path / "rob"
    result = run_study("robustness", runs, out, execution=ExecutionConfig(jobs=1),
                       progress=False)
    assert not result.failed
    files = build_report(out)
    text = files.tables_md.read_text()
    assert "identified model" in text and "route" in text
    assert any(p.name == "robustness.png" for p in files.figures)
