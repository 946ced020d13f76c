"""Parameter files: every documented error is a one-line InputError; defaults round-trip."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from pydantic import ValidationError

from truckcool.errors import InputError
from truckcool.params import (
    ActuatorParams,
    CircuitParams,
    Params,
    load_params,
    params_to_toml,
)


def _load_error(tmp_path, text: str, name: str = "bad.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_params(path)
    msg = str(info.value)
    assert "\n" not in msg, "an InputError is one line"
    assert msg.startswith(f"{path}: "), "the message names the file first"
    return msg


def test_unknown_key_names_file_key_value_and_suggests(tmp_path):
    msg = _load_error(tmp_path, "[circuit]\nm_m_kgg = 938.0\n")
    assert "unknown key 'circuit.m_m_kgg'" in msg
    assert "938.0" in msg
    assert "did you mean 'm_m_kg'?" in msg


def test_unknown_key_without_close_match_lists_the_valid_keys(tmp_path):
    msg = _load_error(tmp_path, "[actuators]\nzzzz = 1.0\n")
    assert "unknown key 'actuators.zzzz'" in msg
    assert "valid keys:" in msg and "n_pump_max_rpm" in msg


def test_string_for_a_float_is_refused(tmp_path):
    msg = _load_error(tmp_path, '[circuit]\nm_m_kg = "938.14"\n')
    assert "circuit.m_m_kg = '938.14'" in msg and "valid number" in msg


def test_boolean_for_a_float_is_refused(tmp_path):
    msg = _load_error(tmp_path, "[circuit]\nm_oil_kg = true\n")
    assert "circuit.m_oil_kg = True" in msg


def test_integer_for_a_float_is_accepted(tmp_path):
    # Writing "1005" for 1005.0 is normal in a hand-written TOML file.
    path = tmp_path / "ok.toml"
    path.write_text("[circuit]\nc_p_air_j_per_kg_k = 1005\n")
    value = load_params(path).circuit.c_p_air_j_per_kg_k
    assert value == 1005.0 and isinstance(value, float)


# Every positive physical quantity of the documented kinds: masses, resistances, areas, flow
# coefficients, conductances, heat capacities, lengths, viscosities.
POSITIVE = [n for n in CircuitParams.names()
            if re.search(r"(^m_.*_kg$|^r_|_m2$|^k_pump|^a[12]_(phx|rad)$|^air_a0|^g_wall|"
                         r"^c_p_|^c_aux|_intercept|^d_h_|^mu_|^lambda_|^rho_oil)", n)]


def test_positive_list_covers_the_documented_kinds():
    for name in ("m_m_kg", "m_oil_kg", "m_cl2_kg", "r_m_oil_k_per_w", "r_aux_cl_k_per_w",
                 "a_m_m2", "a_air_m2", "s_cl_m2", "k_pump_l_per_rev", "a1_phx", "a2_rad",
                 "air_a0_kg_s", "g_wall_phx_w_per_k", "mu_cl_pa_s"):
        assert name in POSITIVE


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", (0.0, -1.5))
def test_zero_or_negative_physical_quantity_is_refused(tmp_path, name, value):
    msg = _load_error(tmp_path, f"[circuit]\n{name} = {value!r}\n")
    assert f"circuit.{name} = {value!r}" in msg
    assert "greater than 0" in msg


def test_radiator_count_below_one_is_refused(tmp_path):
    msg = _load_error(tmp_path, "[circuit]\nradiator_count = 0.5\n")
    assert "circuit.radiator_count = 0.5" in msg and "greater than or equal to 1" in msg


@pytest.mark.parametrize("name", ("n_fan_rated_rpm", "n_pump_max_rpm", "n_fan_max_rpm"))
def test_zero_actuator_speed_is_refused(tmp_path, name):
    msg = _load_error(tmp_path, f"[actuators]\n{name} = 0.0\n")
    assert f"actuators.{name} = 0.0" in msg


@pytest.mark.parametrize("literal", ("nan", "inf", "-inf"))
@pytest.mark.parametrize(("section", "name"), (("circuit", "m_oil_kg"),
                                               ("circuit", "air_a1_kg_s_per_kmh"),
                                               ("actuators", "fan_c3_w")))
def test_nan_and_inf_are_refused(tmp_path, section, name, literal):
    msg = _load_error(tmp_path, f"[{section}]\n{name} = {literal}\n")
    assert f"{section}.{name} = {literal}" in msg
    assert "finite" in msg or "greater than 0" in msg


def test_unknown_section_is_refused_with_the_valid_ones(tmp_path):
    msg = _load_error(tmp_path, "[circuitt]\nm_m_kg = 900.0\n")
    assert "unknown section [circuitt]" in msg and "circuit, actuators" in msg


def test_section_that_is_not_a_table_is_refused(tmp_path):
    msg = _load_error(tmp_path, "circuit = 3\n")
    assert "[circuit] must be a table" in msg


def test_malformed_toml_names_the_line(tmp_path):
    msg = _load_error(tmp_path, "[circuit]\nm_m_kg = = 1\n")
    assert "not valid TOML" in msg and "line 2" in msg


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(InputError, match=r"nowhere\.toml: file not found$"):
        load_params(path)


def test_integer_field_refuses_a_float(tmp_path):
    msg = _load_error(tmp_path, "[actuators]\nfan_sets = 2.5\n")
    assert "actuators.fan_sets = 2.5" in msg


def test_other_sections_can_be_left_to_the_caller(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[nmpc]\nhorizon = 12\n\n[circuit]\nm_oil_kg = 3.0\n")
    assert load_params(path, sections=("nmpc",)).circuit.m_oil_kg == 3.0
    with pytest.raises(InputError, match="unknown section"):
        load_params(path)


def test_empty_file_gives_the_defaults(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("")
    assert load_params(path) == Params()


def test_round_trip_of_defaults(tmp_path):
    path = tmp_path / "defaults.toml"
    path.write_text(params_to_toml(Params(), header="truckcool defaults\nsecond line"))
    assert load_params(path) == Params()


def test_round_trip_of_changed_values_is_exact(tmp_path, rng):
    base = Params()
    scale = rng.uniform(0.5, 2.0, len(CircuitParams.names()))
    circuit = CircuitParams.from_vector(base.circuit.to_vector() * scale)
    actuators = ActuatorParams(**{**base.actuators.model_dump(), "fan_sets": 3,
                                  "pump_c3_w_per_rpm3": 1.234567890123e-9})
    params = Params(circuit=circuit, actuators=actuators)
    path = tmp_path / "changed.toml"
    path.write_text(params_to_toml(params))
    back = load_params(path)
    assert back == params
    np.testing.assert_array_equal(back.circuit.to_vector(), circuit.to_vector())


def test_params_are_immutable_and_documented():
    c = CircuitParams()
    with pytest.raises(ValidationError):  # frozen instance
        c.m_m_kg = 1.0  # type: ignore[misc]
    for cls in (CircuitParams, ActuatorParams):
        for row in cls.describe():
            assert row["unit"] and row["source"] and row["doc"], row["name"]
            assert math.isfinite(float(row["default"]))


def test_vector_layout_round_trip():
    c = CircuitParams()
    v = c.to_vector()
    assert v.shape == (len(CircuitParams.names()),)
    assert CircuitParams.from_vector(v) == c
    c2 = CircuitParams.from_vector([1e-3, 2.0], base=c, names=("r_aux_cl_k_per_w", "m_oil_kg"))
    assert (c2.r_aux_cl_k_per_w, c2.m_oil_kg, c2.m_m_kg) == (1e-3, 2.0, c.m_m_kg)
