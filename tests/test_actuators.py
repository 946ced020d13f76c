"""Actuator relations (paper Eqs. 23, 33, 34, 37-39; SPEC 3, 5) against hand calculations."""

from __future__ import annotations

import numpy as np
import pytest

from truckcool.actuators import (
    air_mass_flow_kg_s,
    coolant_mass_flow_kg_s,
    fan_power_w,
    oil_mass_flow_kg_s,
    pump_power_w,
)
from truckcool.params import ActuatorParams, Params


def test_fan_power_at_full_speed_is_about_750_w():
    # Per set: 4e-4 100^3 - 1.04e-2 100^2 + 0.791 100 = 375.1 W; two sets.
    assert fan_power_w(2570.0) == pytest.approx(2 * 375.1, abs=1e-9)
    assert abs(fan_power_w(2570.0) - 750.0) < 1.0


def test_fan_power_by_hand_and_zero_at_rest():
    n = np.array([0.0, 514.0, 1285.0, 2000.0])
    pct = n * 100 / 2570
    hand = 2 * (4e-4 * pct**3 - 1.04e-2 * pct**2 + 0.791 * pct)
    np.testing.assert_allclose(fan_power_w(n), hand, rtol=1e-13, atol=1e-12)
    assert fan_power_w(0.0) == 0.0
    assert np.all(np.diff(fan_power_w(np.linspace(0, 2570, 200))) > 0)


def test_fan_sets_scale_the_power():
    one_set = Params(actuators=ActuatorParams(fan_sets=1))
    assert fan_power_w(2570.0, one_set) == pytest.approx(375.1, abs=1e-9)


@pytest.mark.parametrize(("n_rpm", "p_w"), ((1400.0, 270.0), (5600.0, 1820.0)))
def test_pump_power_passes_the_published_points(n_rpm, p_w):
    assert abs(pump_power_w(n_rpm) - p_w) < 1.0


def test_pump_power_zero_at_rest_and_increasing():
    assert pump_power_w(0.0) == 0.0
    assert np.all(np.diff(pump_power_w(np.linspace(0, 7000, 300))) > 0)


def test_oil_flow_is_0848_kg_s_at_3500_rpm():
    # 60 L/min of oil at 848 kg/m3.
    assert oil_mass_flow_kg_s(3500.0) == pytest.approx(60 / 60000 * 848, rel=1e-14)
    assert oil_mass_flow_kg_s(3500.0) == pytest.approx(0.848, rel=1e-14)
    assert oil_mass_flow_kg_s(0.0) == 0.0
    assert oil_mass_flow_kg_s(-1750.0) == pytest.approx(0.424, rel=1e-14)  # reverse as forward


def test_coolant_flow_by_hand():
    n = np.array([1400.0, 3000.0, 5600.0])
    t_cl1 = np.array([20.0, 48.0, 70.0])
    rho = -0.6154 * t_cl1 + 1072.6
    hand = 0.0327 * n / 60000 * rho  # L/rev x rev/min -> L/min -> m3/s, x kg/m3
    np.testing.assert_allclose(coolant_mass_flow_kg_s(n, t_cl1), hand, rtol=1e-14)
    assert coolant_mass_flow_kg_s(5600.0, 48.0) == pytest.approx(3.1834, abs=1e-4)  # 183 L/min


def test_air_flow_by_hand():
    n_fan = np.array([0.0, 0.0, 1285.0, 2570.0, 2570.0])
    v = np.array([0.0, 80.0, 40.0, 0.0, 85.0])
    fan_share = 1.51977 - 1.15309e-2 * v + 9.07218e-5 * v**2
    ram = 9.12982e-3 * v + 2.02924e-5 * v**2
    hand = n_fan / 2570 * fan_share + ram
    np.testing.assert_allclose(air_mass_flow_kg_s(n_fan, v), hand, rtol=1e-14, atol=1e-15)
    assert air_mass_flow_kg_s(0.0, 0.0) == 0.0  # fan off at standstill: no air flow
    assert air_mass_flow_kg_s(2570.0, 0.0) == pytest.approx(1.51977, rel=1e-14)


def test_air_flow_fit_dips_at_full_fan_near_standstill():
    # A property of the paper's fit worth knowing (not an error): d mdot_air/dv at v = 0 is
    # a1 + b1 = -2.4e-3 kg/(s km/h) at full fan, so ram air does not make up for the fan's
    # falling share until about 21 km/h. Controllers and property tests must not assume the
    # air flow grows with speed at any fan setting.
    v = np.linspace(0, 120, 1201)
    full = air_mass_flow_kg_s(2570.0, v)
    assert full[v == 10.0] < full[0]
    assert np.all(full[v >= 22.0] > full[0])
    # Below 79 % fan speed the air flow rises with speed everywhere.
    assert np.all(np.diff(air_mass_flow_kg_s(0.79 * 2570.0, v)) > 0)
    assert np.all(np.diff(air_mass_flow_kg_s(0.0, v)) > 0)


def test_vectorised_over_arrays_and_scalars():
    assert isinstance(fan_power_w(1000.0), float)
    assert isinstance(coolant_mass_flow_kg_s(3000, 50), float)
    grid = np.linspace(0, 2570, 12).reshape(3, 4)
    out = fan_power_w(grid)
    assert out.shape == (3, 4)
    np.testing.assert_allclose(out.ravel(), [fan_power_w(g) for g in grid.ravel()], rtol=1e-15)
    # Broadcasting of a scalar against an array, and an empty array.
    v = np.array([0.0, 30.0, 90.0])
    np.testing.assert_allclose(air_mass_flow_kg_s(2570.0, v),
                               [air_mass_flow_kg_s(2570.0, vi) for vi in v], rtol=1e-15)
    assert coolant_mass_flow_kg_s(np.array([1400.0, 5600.0]), 40.0).shape == (2,)
    assert pump_power_w(np.array([])).shape == (0,)
    assert oil_mass_flow_kg_s([0.0, 3500.0]).tolist() == pytest.approx([0.0, 0.848])


def test_custom_parameters_are_used():
    params = Params().with_circuit(k_pump_l_per_rev=0.05)
    assert coolant_mass_flow_kg_s(3000.0, 0.0, params) == pytest.approx(0.05 * 3000 / 60000 * 1072.6)
