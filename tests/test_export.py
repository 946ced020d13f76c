"""The exported C NMPC and its FMU are the Python controller: same commands, same closed loop.

The package is exported and built once per session (about a minute: the generated cost,
gradient and Hessian are 1.7 MB of C at -O2).
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from synthetic_disturbances import synthetic_frame
from truckcool.cli.main import main
from truckcool.control.base import Command, Measurement
from truckcool.control.nmpc import NMPCConfig, NMPCController, NMPCProblem
from truckcool.export.cbind import CNMPCController, RecordingController, write_replay
from truckcool.export.nmpc_c import ARENA_BYTES, build, export_nmpc
from truckcool.params import Params
from truckcool.simulation import simulate

X0 = np.full(5, 45.0)


@pytest.fixture(scope="session")
def exported(tmp_path_factory):
    info = export_nmpc(tmp_path_factory.mktemp("nmpc-c"), NMPCProblem())
    build(info.out_dir)
    return info


@pytest.fixture(scope="session")
def frame_2h():
    return synthetic_frame(7200, 38.0, seed=3)


@pytest.fixture(scope="session")
def python_run(frame_2h):
    rec = RecordingController(NMPCController())
    result = simulate(rec, frame_2h, x0=X0)
    return result, rec.records


def _c_controller(info):
    return CNMPCController(info.out_dir / "libtc_nmpc.so", info.structure[0], info.preview_s)


def test_harness_replays_a_recorded_2h_run_within_1e_6_rpm(exported, python_run):
    _, records = python_run
    assert len(records) == 720
    replay = write_replay(exported.out_dir / "replay.txt", records)
    run = subprocess.run([str(exported.out_dir / "tc_nmpc_test"), str(replay), "1e-6"],
                         capture_output=True, text=True)
    figures = dict(line.split() for line in run.stdout.splitlines())
    assert run.returncode == 0, run.stdout + run.stderr
    assert float(figures["max_deviation_rpm"]) <= 1e-6
    assert int(figures["samples"]) == 720
    assert int(figures["arena_peak_bytes"]) < ARENA_BYTES


def test_c_in_the_closed_loop_gives_the_python_energy(exported, frame_2h, python_run):
    result_py, _ = python_run
    ctrl = _c_controller(exported)
    result_c = simulate(ctrl, frame_2h, x0=X0)
    e_py, e_c = result_py.summary["e_cs_kwh_per_km"], result_c.summary["e_cs_kwh_per_km"]
    assert e_c == pytest.approx(e_py, rel=1e-6)
    assert np.max(np.abs(result_c.inputs[:, 5:] - result_py.inputs[:, 5:])) <= 1e-6
    assert e_py > 0 and ctrl.statuses.count(0) > 600  # a real run, mostly converged solves


def test_fallbacks_follow_the_python_rules(exported):
    """Failed solves (non-finite measurements): shifted plan c - 1 times, then the ramp."""
    py, c = NMPCController(), _c_controller(exported)
    preview = synthetic_frame(200, 40.0, seed=5)[
        ["q_loss_m_w", "q_loss_aux_w", "v_kmh", "mdot_oil_kg_s", "t_amb_c"]].to_numpy()
    x = np.array([70.0, 75.0, 60.0, 52.0, 47.0])
    last = Command(800.0, 2500.0)
    statuses = []
    for k in range(10):
        xk = x if k < 2 else np.full(5, np.nan)
        meas = Measurement(10.0 * k, xk, preview[0], preview[:120], last)
        cmd_py, cmd_c = py.step(meas), c.step(meas)
        assert cmd_c == pytest.approx(cmd_py, abs=1e-6)
        statuses.append(c.statuses[-1])
        last = cmd_py
    n_c = py.problem.c
    assert statuses[2:2 + n_c - 1] == [2] * (n_c - 1) and statuses[2 + n_c - 1:] == [3] * 3
    assert py.fallback_counts == {"shifted_plan": n_c - 1, "safe_command": 3}


def test_runtime_settings_reproduce_another_weight_set_and_model(exported):
    """One build, other weights, rates and model parameters: the Python controller's commands."""
    config = NMPCConfig(k1=60.0, k2=0.025, d_fan_max_rpm=400.0)
    params = Params().with_circuit(m_oil_kg=3.0)
    py = NMPCController(config, params)
    c = CNMPCController(exported.out_dir / "libtc_nmpc.so", exported.structure[0],
                        exported.preview_s, problem=py.problem)
    default_c = _c_controller(exported)
    frame = synthetic_frame(600, 40.0, seed=7)
    rec = RecordingController(py)
    simulate(rec, frame, x0=np.full(5, 50.0))
    worst = differs = 0.0
    for meas, cmd in rec.records:
        worst = max(worst, np.max(np.abs(np.subtract(c.step(meas), cmd))))
        differs = max(differs, np.max(np.abs(np.subtract(default_c.step(meas), cmd))))
    assert worst <= 1e-6
    assert differs > 1.0  # the exported defaults would have given other commands


def test_the_step_does_not_touch_the_heap(exported):
    """No object of the library but the harness refers to malloc, calloc, realloc or free."""
    objects = [p for p in exported.out_dir.rglob("*.o")]
    assert len(objects) >= 4
    out = subprocess.run(["nm", "-u", *map(str, objects)], capture_output=True, text=True,
                         check=True).stdout
    undefined = {line.split()[-1] for line in out.splitlines() if line.strip().startswith("U")}
    assert not undefined & {"malloc", "calloc", "realloc", "free"}
    assert "tc_arena_malloc" in undefined  # DAQP's allocations go to the arena


def test_fmu_validates_and_runs_in_the_closed_loop_like_python(exported, frame_2h, python_run):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    from truckcool.export.fmu import FMUController, build_nmpc_fmu

    fmu = build_nmpc_fmu(exported)
    assert validate_fmu(str(fmu)) == []
    # FMPy's own master runs it (constant inputs, 6 samples)
    res = fmpy.simulate_fmu(str(fmu), stop_time=60.0, output_interval=10.0,
                            output=["n_fan_rpm", "n_pump_rpm", "status"])
    assert np.all(res["status"] <= 1) and np.all(res["n_pump_rpm"] >= 1400 - 1e-9)
    ctrl = FMUController(fmu, exported.structure[0], exported.preview_s)
    try:
        result_f = simulate(ctrl, frame_2h, x0=X0)
    finally:
        ctrl.close()
    result_py, _ = python_run
    assert result_f.summary["e_cs_kwh_per_km"] == pytest.approx(
        result_py.summary["e_cs_kwh_per_km"], rel=1e-6)
    assert np.max(np.abs(result_f.inputs[:, 5:] - result_py.inputs[:, 5:])) <= 1e-6


def test_cli_writes_the_sources(tmp_path):
    out = tmp_path / "c"
    assert main(["export", "nmpc", "--out", str(out), "--no-build"]) == 0
    assert {"tc_nmpc.h", "tc_nmpc.c", "tc_nmpc_casadi.c", "Makefile", "tc_nmpc_test.c"} <= {
        p.name for p in out.iterdir()}
    assert (out / "daqp" / "LICENSE").is_file()
    assert "TC_NMPC_C 6" in (out / "tc_nmpc_dims.h").read_text()


def test_cli_refuses_a_reference_mode_config(tmp_path, capsys):
    cfg = tmp_path / "run.toml"
    cfg.write_text('[nmpc]\nmode = "reference"\n')
    assert main(["export", "nmpc", "--config", str(cfg), "--out", str(tmp_path / "c"),
                 "--no-build"]) == 2
    assert "only the fast SQP exports" in capsys.readouterr().err
