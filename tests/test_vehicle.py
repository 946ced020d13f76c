"""Backward longitudinal model, gearbox, torque split, brake, energy balance, disturbances."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from truckcool.actuators import oil_mass_flow_kg_s
from truckcool.cycles import Cycle
from truckcool.errors import InputError
from truckcool.params import validate_section
from truckcool.vehicle import COLUMNS, VehicleParams, build_disturbances, drive
from truckcool.vehicle.longitudinal import (
    GearState,
    gear_sequence,
    motor_operation,
    road_forces_n,
    wheel_speed_rpm,
)
from truckcool.vehicle.maps import load_torque_limits

VP = VehicleParams()


def test_forces_by_hand():
    v, a, grade = 20.0, 0.3, 4.0
    f = road_forces_n(np.array([v]), np.array([a]), np.array([grade]), VP)
    alpha = math.atan(0.04)
    m = 41000.0
    assert f["f_roll_n"][0] == pytest.approx(0.0059 * m * 9.81 * math.cos(alpha))
    assert f["f_grade_n"][0] == pytest.approx(m * 9.81 * math.sin(alpha))
    assert f["f_aero_n"][0] == pytest.approx(0.5 * 0.583 * 9.9441 * 1.1839 * 400.0)
    assert f["f_acc_n"][0] == pytest.approx((1.1 * 11000 + 30000) * 0.3)
    # standing still: held by the brake, no force at all
    still = road_forces_n(np.zeros(1), np.zeros(1), np.array([5.0]), VP)
    assert still["f_total_n"][0] == 0.0
    assert wheel_speed_rpm(20.0, VP) == pytest.approx(60 * 20 / (2 * math.pi * 0.4923))


def test_gear_logic_with_hysteresis():
    g = GearState(VP)
    seq = [g.update(v) for v in (0, 10, 20, 20.1, 30, 50, 50.1, 47, 45, 44.9, 30, 16, 15, 14.9, 18)]
    assert seq == [1, 1, 1, 2, 2, 2, 3, 3, 3, 2, 2, 2, 2, 1, 1]
    # between the thresholds the gear depends on the history (hysteresis)
    up = gear_sequence(np.array([0, 25, 55, 48]), VP)
    down = gear_sequence(np.array([0, 25, 48]), VP)
    assert up[-1] == 3 and down[-1] == 2


def test_torque_split_limits_and_brake():
    lim = load_torque_limits()
    i3, eta, r = 2.467, 0.93, 0.4923
    v = np.array([0.0, 15.0, 22.0, 22.0, 22.0])  # m/s: 3rd gear from 54 km/h
    f = np.array([0.0, 5e3, 8e3, -4e3, -60e3])
    gear = np.array([1, 3, 3, 3, 3])
    op = motor_operation(v, f, VP, lim.m_max_nm, lim.m_min_nm, gear=gear)
    assert op.m_req_nm[1] == pytest.approx(0.5 * 5e3 * r / (i3 * eta))
    assert op.m_req_nm[3] == pytest.approx(0.5 * -4e3 * r * eta / i3)
    assert op.m_m_nm[3] == op.m_req_nm[3] and op.p_brake_mech_w[3] == pytest.approx(0.0)
    # a hard stop: recuperation clipped at its limit, the rest to the mechanical brake
    n = op.n_m_rpm[4]
    assert op.m_m_nm[4] == pytest.approx(lim.m_min_nm(n))
    p_recup_wheel = -2 * op.m_m_nm[4] * i3 / eta * v[4] / r
    assert op.p_brake_mech_w[4] == pytest.approx(60e3 * v[4] - p_recup_wheel)
    assert op.n_m_rpm[2] == pytest.approx(60 * 22 / (2 * math.pi * r) * i3)


@pytest.fixture(scope="module")
def long_haul(vecto_dir):
    return build_disturbances("vecto-long-haul", 35.0, cycles_dir=vecto_dir), vecto_dir


def test_tractive_energy_equals_force_balance(long_haul):
    _, folder = long_haul
    from truckcool.cycles import load_cycle

    tr = drive(load_cycle("vecto-long-haul", folder))
    v, a = tr.v_m_s, tr.a_m_s2
    f = road_forces_n(v, a, tr.grade_pct, VP)
    ds = np.diff(tr.s_m)
    work = float((f["f_total_n"][:-1] * ds).sum())
    # the integral of the force balance, term by term: kinetic, potential, rolling, aero
    kinetic = 0.5 * VP.m_inertial_kg * (v[-1] ** 2 - v[0] ** 2)
    alpha = np.arctan(tr.grade_pct[:-1] / 100)
    moving = (v[:-1] > 0) | (a[:-1] != 0)
    potential = float((VP.m_total_kg * 9.81 * np.sin(alpha) * ds * moving).sum())
    rolling = float((f["f_roll_n"][:-1] * ds).sum())
    aero = float((f["f_aero_n"][:-1] * ds).sum())
    gross = abs(kinetic) + abs(potential) + rolling + aero
    assert work == pytest.approx(kinetic + potential + rolling + aero, abs=2e-3 * gross)
    # the wheel energy of the per-second samples is the same work within 1 %
    assert float((f["f_total_n"] * v).sum()) == pytest.approx(work, rel=0.01)


def test_disturbances_frame(long_haul):
    df, _ = long_haul
    assert tuple(df.columns) == COLUMNS
    assert isinstance(df.index, pd.RangeIndex) and df.index[0] == 0
    assert np.array_equal(df["t_s"], np.arange(len(df)))
    assert df.attrs["cycle"] == "vecto-long-haul"
    assert df.attrs["distance_km"] == pytest.approx(100.185, rel=0.005)
    assert np.allclose(df["q_loss_aux_w"], df["q_loss_inv_w"] + df["q_loss_fc_aux_w"])
    assert np.allclose(df["mdot_oil_kg_s"], oil_mass_flow_kg_s(df["n_m_rpm"].to_numpy()))
    assert np.all(df["t_amb_c"] == 35.0)
    assert set(df["gear"].unique()) <= {1, 2, 3}
    assert np.all(df[["q_loss_m_w", "q_loss_inv_w", "q_loss_fc_aux_w", "p_brake_mech_w"]] >= 0)
    assert not df.isna().any().any()


def test_energy_conserved_end_to_end(long_haul):
    df, _ = long_haul
    e = df.attrs["energy_kwh"]
    total = e["fuel_cells"] + abs(e["battery_discharge"])
    assert abs(e["soc_residual"]) < 1e-9 * total
    assert abs(e["wheel_residual"]) < 1e-6 * total
    # the battery's energy change is what the fuel cells did not cover
    demand = e["other_consumers"] + e["motor_losses"] + e["inverter_losses"] + e["motor_shaft"]
    assert e["fuel_cells"] + e["battery_discharge"] == pytest.approx(demand)
    assert e["traction_shortfall"] == pytest.approx(0.0, abs=1e-9)


def test_no_energy_created_in_recuperation(long_haul):
    df, _ = long_haul
    p_mech = df["m_m_nm"] * df["n_m_rpm"] * np.pi / 30
    regen = p_mech < 0
    assert regen.sum() > 100
    p_dc = 2 * (p_mech + df["q_loss_m_w"]) + df["q_loss_inv_w"]  # both drives, DC side
    v = df["v_kmh"] / 3.6
    # braking power the motors take at the wheel (before the drivetrain's losses)
    p_wheel_motors = 2 * p_mech / 0.93
    assert np.all(-p_dc[regen] <= -p_wheel_motors[regen] + 1e-9)
    assert np.all(-p_dc[regen] <= -2 * p_mech[regen])
    assert np.all(v[regen] > 0)


def test_soc_stays_in_window(long_haul):
    df, _ = long_haul
    assert df["soc"].between(0.0, 1.0).all()
    assert 0 < df.attrs["soc_end"] < 1


def test_vehicle_params_typed_and_refused():
    assert VehicleParams().m_total_kg == 41000.0
    with pytest.raises(InputError, match="m_veh_kg"):
        validate_section(VehicleParams, {"m_veh_kg": -1.0}, source="v.toml", section="vehicle")
    with pytest.raises(InputError, match="did you mean 'c_w'"):
        validate_section(VehicleParams, {"c_ww": 0.5}, source="v.toml", section="vehicle")
    rows = VehicleParams.describe()
    assert all(r["unit"] and r["source"] for r in rows)


def test_standstill_cycle_has_no_loads():
    c = Cycle(name="idle", kind="time", s_m=np.zeros(60), v_kmh=np.zeros(60),
              grade_pct=np.full(60, 3.0), stop_s=np.zeros(60), t_s=np.arange(60.0))
    df = build_disturbances(c, 30.0)
    assert np.all(df["q_loss_m_w"] == 0) and np.all(df["mdot_oil_kg_s"] == 0)
    assert np.all(df["q_loss_inv_w"] == 0)


def test_time_based_cycle_beyond_the_drive_reports_a_shortfall():
    # 0 -> 90 km/h in 10 s on a 3 % grade: more than 468 kW; the trace is followed as given
    t = np.arange(40.0)
    v = np.clip(t * 9.0, 0, 90.0)
    c = Cycle(name="sprint", kind="time", s_m=np.zeros(40), v_kmh=v, grade_pct=np.full(40, 3.0),
              stop_s=np.zeros(40), t_s=t)
    df = build_disturbances(c, 30.0)
    e = df.attrs["energy_kwh"]
    assert e["traction_shortfall"] > 0
    assert abs(e["wheel_residual"]) < 1e-9 * e["road_work"]
    lim = load_torque_limits()
    assert np.all(df["m_m_nm"] <= lim.m_max_nm(df["n_m_rpm"].to_numpy()) + 1e-9)
