"""Surrogate maps (shipped, regenerable, replaceable), their validation, the EMS and the loads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from truckcool.errors import InputError
from truckcool.vehicle import ComponentData, VehicleParams, build_disturbances
from truckcool.vehicle.ems import fc_power_per_unit_w, run_ems
from truckcool.vehicle.maps import (
    DATA_DIR,
    load_fc_aux_heat,
    load_inverter_loss_map,
    load_motor_loss_map,
    load_torque_limits,
    read_fc_aux_heat,
    read_loss_map,
    read_torque_limits,
)
from truckcool.vehicle.surrogates import SurrogateParams, write_surrogates


def _within_limits(n, m):
    lim = load_torque_limits()
    return (m <= lim.m_max_nm(n) + 1e-9) & (m >= lim.m_min_nm(n) - 1e-9)


def test_shipped_files_are_what_the_generator_writes(tmp_path):
    for p in write_surrogates(tmp_path):
        assert p.read_bytes() == (DATA_DIR / p.name).read_bytes(), p.name


def test_motor_map_peak_efficiency_and_limits():
    mm = load_motor_loss_map()
    n, m = np.meshgrid(mm.n_rpm[mm.n_rpm >= 100], mm.m_nm, indexing="ij")
    ok = _within_limits(n, m) & (m != 0)
    eta = mm.efficiency(n, m)[ok]
    assert 0.95 <= np.nanmax(eta) <= 0.965  # SPEC 3: peak 95-96 %
    lim = load_torque_limits()
    omega = 3000 * np.pi / 30
    assert lim.m_max_nm(3000) * omega == pytest.approx(251.6e3, rel=1e-3)  # constant power
    assert lim.m_max_nm(500) == pytest.approx(lim.m_max_nm(0))  # constant torque below base
    assert 2 * lim.m_max_nm(3000) * omega * 0.93 == pytest.approx(468e3, rel=2e-3)


def test_inverter_losses_one_to_two_percent_at_high_load():
    inv, mot = load_inverter_loss_map(), load_motor_loss_map()
    lim = load_torque_limits()
    for n in (1000.0, 1500.0, 2500.0):
        m = float(lim.m_max_nm(n))
        p_el = m * n * np.pi / 30 + float(mot(n, m))
        assert 0.01 <= float(inv(n, m)) / p_el <= 0.02
    assert float(inv(0.0, 0.0)) == 0.0


def test_fc_aux_heat_curve():
    fc = load_fc_aux_heat()
    assert float(fc(0.0)) == 0.0
    assert float(fc(80e3)) == pytest.approx(7600.0)
    assert np.all(np.diff(fc.q_w) > 0)


def test_ems_rule_and_battery_balance():
    vp = VehicleParams()
    assert fc_power_per_unit_w(vp.soc_fc_full, vp) == pytest.approx(80e3)
    assert fc_power_per_unit_w(0.0, vp) == pytest.approx(80e3)
    assert fc_power_per_unit_w(vp.soc_fc_zero, vp) == 0.0
    socs = np.linspace(0, 1, 51)
    assert np.all(np.diff(fc_power_per_unit_w(socs, vp)) <= 0)  # lower SoC -> more power
    # a constant 100 kW demand: SoC by hand for the first seconds, then it settles where the
    # fuel cells cover the demand
    soc, p_fc, end = run_ems(np.full(40000, 100e3), vp)
    assert soc[1] == pytest.approx(vp.soc_initial + 60e3 / vp.battery_usable_j)
    assert p_fc[-1] == pytest.approx(100e3, rel=1e-3)
    assert end == pytest.approx(vp.soc_fc_zero - 100e3 / 160e3 * (vp.soc_fc_zero - vp.soc_fc_full),
                                abs=1e-3)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


MAP_OK = "n_m_rpm,m_m_nm,p_loss_w\n0,-10,1\n0,10,1\n100,-10,2\n100,10,2\n"
BAD_MAPS = {
    "efficiency above 1": (MAP_OK.replace("100,10,2", "100,10,-2"), 5, "efficiency > 1"),
    "hole": ("n_m_rpm,m_m_nm,p_loss_w\n0,-10,1\n0,10,1\n100,-10,2\n", 4, "hole in the grid"),
    "speed axis": ("n_m_rpm,m_m_nm,p_loss_w\n100,-10,1\n100,10,1\n0,-10,2\n0,10,2\n", 4,
                   "non-monotonic speed axis"),
    "torque axis": ("n_m_rpm,m_m_nm,p_loss_w\n0,10,1\n0,-10,1\n100,10,2\n100,-10,2\n", 3,
                    "non-monotonic torque axis"),
    "text": (MAP_OK.replace("100,10,2", "100,10,two"), 5, "is not a number"),
    "nan": (MAP_OK.replace("100,10,2", "100,10,NaN"), 5, "not a finite number"),
    "missing column": ("n_m_rpm,m_m_nm\n0,1\n", 1, "missing column p_loss_w"),
    "empty": ("", None, "empty file"),
}


@pytest.mark.parametrize("case", sorted(BAD_MAPS))
def test_malformed_maps_refused(tmp_path, case):
    text, line, words = BAD_MAPS[case]
    p = _write(tmp_path / "map.csv", text)
    with pytest.raises(InputError) as err:
        read_loss_map(p)
    msg = str(err.value)
    assert "\n" not in msg and words in msg
    assert msg.startswith(f"{p}:{line}: " if line else f"{p}: ")


def test_malformed_curves_refused(tmp_path):
    p = _write(tmp_path / "lim.csv", "n_m_rpm,m_max_nm,m_min_nm\n0,100,-100\n10,100,5\n")
    with pytest.raises(InputError, match=r"lim.csv:3: positive recuperation limit"):
        read_torque_limits(p)
    q = _write(tmp_path / "fc.csv", "p_fc_net_w,q_aux_heat_w\n0,0\n1000,2000\n")
    with pytest.raises(InputError, match=r"fc.csv:3: .*efficiency > 1"):
        read_fc_aux_heat(q)
    r = _write(tmp_path / "fc2.csv", "p_fc_net_w,q_aux_heat_w\n0,0\n0,10\n")
    with pytest.raises(InputError, match=r"fc2.csv:3: non-monotonic power axis"):
        read_fc_aux_heat(r)


def test_user_maps_replace_the_surrogates(tmp_path):
    sp = SurrogateParams(k_cu_w_per_nm2=4e-3, fc_heat_exponent=1.0)
    write_surrogates(tmp_path, sp)
    comp = ComponentData.load(motor_loss=tmp_path / "motor_loss_map.csv",
                              fc_aux_heat=tmp_path / "fc_aux_heat.csv")
    c = _ramp_cycle()
    base = build_disturbances(c, 30.0)
    mine = build_disturbances(c, 30.0, components=comp)
    loaded = base["m_m_nm"].abs() > 100
    assert np.all(mine["q_loss_m_w"][loaded] > base["q_loss_m_w"][loaded])
    lin = 7600 * mine["p_fc_w"] / 2 / 80e3 * 2
    assert np.allclose(mine["q_loss_fc_aux_w"], lin, rtol=1e-6, atol=1e-6)


def _ramp_cycle():
    from truckcool.cycles import Cycle

    s = np.array([0.0, 1.0, 3000.0, 6000.0])
    return Cycle(name="ramp", kind="distance", s_m=s, v_kmh=np.array([0, 80, 40, 0.0]),
                 grade_pct=np.array([0, 2.0, -3.0, 0]), stop_s=np.array([1, 0, 0, 1.0]))


@pytest.mark.parametrize("name, target_kw", [("vecto-long-haul", 18.3),
                                             ("vecto-urban-delivery", 14.1)])
def test_mean_aux_load_near_the_paper(name, target_kw, vecto_dir):
    df = build_disturbances(name, 35.0, cycles_dir=vecto_dir)
    assert df["q_loss_aux_w"].mean() / 1e3 == pytest.approx(target_kw, rel=0.15)
    assert df["soc"].between(0, 1).all()


def test_selv_like_loads_and_soc_window():
    df = build_disturbances("selv-like", 35.0)
    assert df["soc"].between(0.0, 1.0).all()
    # the load the paper implies (18.8 kW) needs the fuel cells near full power all 9.7 h, more
    # energy than the battery can take; what is reached is bounded by that
    e = df.attrs["energy_kwh"]
    assert e["fuel_cells"] <= e["battery_discharge"] * -1 + e["motor_shaft"] + e[
        "motor_losses"] + e["inverter_losses"] + e["other_consumers"] + 1e-6
    assert 12.0 <= df["q_loss_aux_w"].mean() / 1e3 <= 18.8
