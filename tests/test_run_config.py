"""The run configuration's one schema, and every controller taking its limits from it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from truckcool.control import Command, Measurement
from truckcool.errors import InputError
from truckcool.simulation import SECTIONS, load_run_config, make_controller, run_config_from_dict


def _meas(t_cl1_c: float) -> Measurement:
    x = np.array([60.0, 60.0, 62.0, t_cl1_c, t_cl1_c - 1.0])
    d = np.array([3000.0, 20000.0, 60.0, 0.3, 40.0])
    return Measurement(0.0, x, d, np.repeat(d[None, :], 120, axis=0), Command(2570.0, 5600.0))


@pytest.fixture
def narrow(tmp_path):
    path = tmp_path / "narrow.toml"
    path.write_text("[actuators]\nn_pump_max_rpm = 5000.0\nn_fan_max_rpm = 2000.0\n")
    return load_run_config(path)


@pytest.mark.parametrize("kind", ["rb", "pi", "pi-tuned"])
def test_feedback_controllers_take_their_limits_from_the_actuators(kind, narrow):
    ctrl = make_controller(kind, narrow)
    for t in (30.0, 47.0, 49.0, 60.0, 80.0):
        cmd = ctrl.step(_meas(t))
        assert 1400.0 - 1e-9 <= cmd.n_pump_rpm <= 5000.0 + 1e-9
        assert 0.0 <= cmd.n_fan_rpm <= 2000.0 + 1e-9
    hot = make_controller(kind, narrow)
    cmd = hot.step(_meas(49.0 if kind == "pi" else 60.0))
    for _ in range(600):  # the tuned PI integrates towards its limit
        hot.step(_meas(60.0))
    # hot: the controllers ask for their highest speeds, which are the actuators' limits
    assert hot.step(_meas(60.0)).n_pump_rpm == pytest.approx(5000.0)
    if kind != "pi-tuned":
        assert cmd.n_pump_rpm == pytest.approx(5000.0)


def test_pi_loop_limits_are_the_actuator_limits_not_table_11s(narrow):
    pi = make_controller("pi", narrow)
    # 5000 rpm of 7000 rated: the loop clamps at 71.4 %, not at Table 11's 80 %
    assert pi.pump.hi_pct == pytest.approx(100.0 * 5000.0 / 7000.0)
    assert pi.fan.hi_pct == pytest.approx(100.0 * 2000.0 / 2570.0)
    e = 1e-4  # unsaturated: the integrator grows towards the actuator's limit ...
    for _ in range(20000):
        pi.step(_meas(48.0 + e))
    assert 60.0 < pi.pump.integrator_pct <= pi.pump.hi_pct
    assert pi.step(_meas(48.0 + e)).n_pump_rpm == pytest.approx(5000.0)
    # ... and never beyond it, so the loop leaves saturation at once below the setpoint
    assert pi.step(_meas(47.99)).n_pump_rpm < 5000.0


def test_rated_speed_of_the_actuators_scales_the_percent_tables(tmp_path):
    path = tmp_path / "rated.toml"
    path.write_text("[actuators]\nn_pump_rated_rpm = 8000.0\nn_pump_max_rpm = 6400.0\n")
    rb = make_controller("rb", load_run_config(path))
    assert rb.step(_meas(40.0)).n_pump_rpm == pytest.approx(0.5 * 8000.0)  # 50 % at 40 degC


def test_controller_tables_reach_the_controllers(tmp_path):
    path = tmp_path / "ctrl.toml"
    path.write_text("[pi]\nt_ref_c = 45.0\n[rule_based]\nfan_on_c = 42.0\nfan_off_c = 38.0\n")
    cfg = load_run_config(path)
    assert make_controller("pi", cfg).settings.t_ref_c == 45.0
    rb = make_controller("rb", cfg)
    assert rb.step(_meas(43.0)).n_fan_rpm > 0.0  # on at 42, not at the paper's 45


@pytest.mark.parametrize(("table", "match"), [
    ({"nmpc": 5}, r"\[nmpc\] must be a table"),
    ({"circuit": [1.0]}, r"\[circuit\] must be a table"),
    ({"actuators": {"n_fan_min_rpm": 3000.0}}, "n_fan_min_rpm .* must be below n_fan_max_rpm"),
    ({"actuators": {"n_pump_max_rpm": 7500.0}}, "must not exceed n_pump_rated_rpm"),
    ({"pi": {"pump_min_pct": 90.0}}, "pump_min_pct .* must be below pump_max_pct"),
    ({"rule_based": {"pump_breakpoints_c": [20.0, 50.0, 30.0, 70.0, 80.0]}},
     "must increase strictly"),
    ({"rule_based": {"fan_output_pct": [0.0, 20.0]}}, "same number"),
    ({"rule_based": {"fan_on_c": 39.0}}, "fan_off_c .* must be below fan_on_c"),
    ({"vehicle": {"soc_fc_full": 0.95}}, "soc_fc_full .* must be below soc_fc_zero"),
    ({"simulation": {"initial_state_c": [40.0, 40.0]}}, "needs 5 temperatures"),
    ({"actuators": {"fan_sets": 2.5}}, "actuators.fan_sets = 2.5"),
])
def test_bad_tables_are_one_line_errors_naming_the_file(table, match):
    with pytest.raises(InputError, match=match) as err:
        run_config_from_dict(table, source="run.toml")
    assert str(err.value).startswith("run.toml: ")
    assert "\n" not in str(err.value)


def test_a_bad_file_through_the_cli_names_the_file_and_exits_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("nmpc = 5\n")
    proc = subprocess.run([sys.executable, "-m", "truckcool.cli.main", "simulate", "--config",
                           str(bad), "--controller", "pi", "--duration", "60",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"error: {bad}: [nmpc] must be a table of "
                                                f"key = value pairs, got nmpc = 5"]
    assert not (tmp_path / "out").exists()


def test_every_section_is_a_documented_typed_table():
    for name, sec in SECTIONS.items():
        assert sec.doc, name
        sec.model()  # every table has complete defaults


def test_importing_truckcool_leaves_the_matplotlib_backend_alone():
    code = ("import matplotlib, pkgutil, importlib, truckcool\n"
            "for m in pkgutil.walk_packages(truckcool.__path__, 'truckcool.'):\n"
            "    importlib.import_module(m.name)\n"
            "print(matplotlib.get_backend())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**__import__("os").environ, "MPLBACKEND": "svg"}, check=True)
    assert proc.stdout.strip().lower() == "svg"


def test_one_json_policy_non_finite_numbers_are_null(tmp_path):
    import ast
    import json
    from pathlib import Path

    import truckcool
    from truckcool.fileio import write_json

    path = write_json(tmp_path / "x.json", {"a": float("inf"), "b": [float("nan"), 1.0]})
    assert json.loads(path.read_text()) == {"a": None, "b": [None, 1.0]}
    # every other module writes JSON through truckcool.fileio (or refuses NaN outright)
    root = Path(truckcool.__file__).parent
    offenders = []
    for py in root.rglob("*.py"):
        if py.name == "fileio.py":
            continue
        for node in ast.walk(ast.parse(py.read_text())):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("dumps", "dump")
                    and getattr(node.func.value, "id", "") == "json"
                    and not any(k.arg == "allow_nan" for k in node.keywords)):
                offenders.append(f"{py.relative_to(root)}:{node.lineno}")
    assert offenders == []
