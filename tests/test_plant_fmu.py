"""A plant FMU in truckcool's loop: truckcool's own plant, exported, gives the internal result."""

from __future__ import annotations

import json

import numpy as np
import pytest

from synthetic_disturbances import synthetic_frame
from truckcool.cli.main import main
from truckcool.control.nmpc import NMPCController
from truckcool.control.rule_based import RuleBasedController
from truckcool.errors import InputError
from truckcool.simulation import simulate

pytest.importorskip("fmpy")

from truckcool.export.plant_fmu import FMUPlant, build_plant_fmu  # noqa: E402

X0 = np.full(5, 45.0)


@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory):
    return build_plant_fmu(tmp_path_factory.mktemp("plant"))


@pytest.fixture(scope="module")
def frame():
    return synthetic_frame(900, 38.0, seed=2)


def test_the_plant_fmu_validates(plant_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(plant_fmu)) == []


@pytest.mark.parametrize("make", [NMPCController, RuleBasedController])
def test_simulating_through_the_fmu_gives_the_internal_plant(plant_fmu, frame, make):
    internal = simulate(make(), frame, x0=X0)
    plant = FMUPlant(plant_fmu)
    try:
        through = simulate(make(), frame, x0=X0, plant=plant)
        again = simulate(make(), frame, x0=X0, plant=plant)  # a second run resets the FMU
    finally:
        plant.close()
    assert np.max(np.abs(through.states_c - internal.states_c)) <= 1e-6
    assert np.max(np.abs(again.states_c - internal.states_c)) <= 1e-6
    assert through.summary["energy_kwh"] == pytest.approx(internal.summary["energy_kwh"],
                                                          rel=1e-9)
    assert np.ptp(internal.states_c[:, 3]) > 1.0  # the run moves T_cl1: not a trivial check


def test_map_naming_a_missing_variable_is_one_line(plant_fmu, tmp_path):
    fmu_map = tmp_path / "map.toml"
    fmu_map.write_text('[outputs]\nt_cl1_c = "coolant_temp"\n')
    with pytest.raises(InputError, match=r"map.toml: \[outputs\] t_cl1_c = 'coolant_temp'"):
        FMUPlant(plant_fmu, fmu_map)
    fmu_map.write_text('[outputs]\nt_cl9_c = "x"\n')
    with pytest.raises(InputError, match=r"\[outputs\] t_cl9_c is not a truckcool name"):
        FMUPlant(plant_fmu, fmu_map)


def test_an_fmu_starting_elsewhere_without_initial_state_map_is_refused(plant_fmu, frame,
                                                                       tmp_path):
    fmu_map = tmp_path / "map.toml"
    names = ("t_m_c", "t_oil_c", "t_aux_c", "t_cl1_c", "t_cl2_c")
    fmu_map.write_text("[initial_state]\n" + "".join(f'{n} = "no_{n}"\n' for n in names))
    plant = FMUPlant(plant_fmu, fmu_map)
    try:
        with pytest.raises(InputError, match="starts at"):
            simulate(RuleBasedController(), frame, x0=X0, plant=plant)
    finally:
        plant.close()


def test_cli_simulate_through_the_plant_fmu(plant_fmu, tmp_path, capsys, monkeypatch):
    args = ["simulate", "--controller", "pi", "--duration", "300", "--no-html", "--json"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    internal = json.loads(capsys.readouterr().out)
    assert main([*args, "--out", str(tmp_path / "b"), "--plant-fmu", str(plant_fmu)]) == 0
    through = json.loads(capsys.readouterr().out)
    assert through["energy_kwh"] == pytest.approx(internal["energy_kwh"], rel=1e-9)
    assert through["t_cl1_max_c"] == pytest.approx(internal["t_cl1_max_c"], abs=1e-6)
    assert main([*args, "--out", str(tmp_path / "c"), "--fmu-map", str(tmp_path / "m")]) == 2
    assert "--fmu-map needs --plant-fmu" in capsys.readouterr().err


def test_cli_exports_the_plant_with_the_config_circuit(tmp_path, capsys):
    from fmpy import read_model_description

    cfg = tmp_path / "run.toml"
    cfg.write_text("[circuit]\nm_oil_kg = 3.0\n")
    assert main(["export", "plant", "--config", str(cfg), "--out", str(tmp_path / "p")]) == 0
    fmu = tmp_path / "p" / "truckcool_plant.fmu"
    assert str(fmu) in capsys.readouterr().out
    start = {v.name: v.start for v in read_model_description(str(fmu)).modelVariables}
    assert float(start["p_m_oil_kg"]) == 3.0
