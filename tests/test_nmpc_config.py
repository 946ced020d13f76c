"""NMPCConfig: the paper's defaults, and nonsense refused with one-line errors."""

from __future__ import annotations

import pytest

from truckcool.control.nmpc import NMPCConfig
from truckcool.errors import InputError
from truckcool.params import validate_section


def test_defaults_are_tables_8_and_9():
    cfg = NMPCConfig()
    assert (cfg.ts_s, cfg.prediction_horizon, cfg.control_horizon) == (10.0, 12, 6)
    assert (cfg.k1, cfg.k2, cfg.t_ref_c) == (50.0, 0.02, 48.0)
    assert (cfg.d_fan_max_rpm, cfg.d_pump_max_rpm) == (514.0, 1400.0)
    assert cfg.mode == "fast" and cfg.preview_s == 120


def test_every_quantity_documents_unit_and_source():
    for row in NMPCConfig.describe():
        assert row["unit"] and row["source"] and row["doc"], row["name"]


@pytest.mark.parametrize(("table", "key"), [
    ({"control_horizon": 13}, "nmpc.control_horizon"),
    ({"prediction_horizon": 4, "control_horizon": 5}, "nmpc.control_horizon"),
    ({"k1": -1.0}, "nmpc.k1"),
    ({"k2": -0.02}, "nmpc.k2"),
    ({"ts_s": 2.5}, "nmpc.ts_s"),
    ({"ts_s": 0}, "nmpc.ts_s"),
    ({"d_pump_max_rpm": 0.0}, "nmpc.d_pump_max_rpm"),
    ({"mode": "quick"}, "nmpc.mode"),
    ({"prediction_horizon": 12.5}, "nmpc.prediction_horizon"),
    ({"k1": float("nan")}, "nmpc.k1"),
])
def test_nonsense_is_refused_in_one_line(table, key):
    with pytest.raises(InputError) as err:
        validate_section(NMPCConfig, table, source="run.toml", section="nmpc")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("run.toml: ") and key in msg


def test_unknown_key_suggests_the_right_one():
    with pytest.raises(InputError, match="did you mean 'control_horizon'"):
        validate_section(NMPCConfig, {"control_horizont": 6}, source="run.toml", section="nmpc")


def test_horizon_study_configurations_are_valid():
    # Table 6 of the paper: (Ts, p, c)
    for ts, p, c in [(5, 12, 6), (5, 24, 6), (10, 12, 6), (2, 60, 6), (10, 24, 6)]:
        cfg = validate_section(NMPCConfig, {"ts_s": float(ts), "prediction_horizon": p,
                                            "control_horizon": c}, section="nmpc")
        assert cfg.preview_s == ts * p


@pytest.mark.parametrize("key", ("n_fan_min_rpm", "n_fan_max_rpm", "n_pump_min_rpm",
                                 "n_pump_max_rpm"))
def test_actuator_ranges_in_nmpc_say_where_they_moved(key):
    # The actuator ranges have one owner, [actuators]; an old [nmpc] key is a one-line error
    # naming the key and the section it moved to.
    with pytest.raises(InputError) as err:
        validate_section(NMPCConfig, {key: 5000.0}, source="run.toml", section="nmpc")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("run.toml: ")
    assert key in msg and "[actuators]" in msg


def test_run_file_with_an_old_nmpc_range_key_fails_naming_file_key_and_section(tmp_path):
    from truckcool.simulation.cases import load_run_config
    path = tmp_path / "run.toml"
    path.write_text("[nmpc]\nk1 = 40.0\nn_pump_max_rpm = 5000.0\n")
    with pytest.raises(InputError) as err:
        load_run_config(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    assert "n_pump_max_rpm" in msg and "[actuators]" in msg
    path.write_text("[actuators]\nn_pump_max_rpm = 5000.0\n")  # where it belongs
    cfg = load_run_config(path)
    assert cfg.controller_params.actuators.n_pump_max_rpm == 5000.0
