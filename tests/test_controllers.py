"""Rule-based (Table 10) and PI (Table 11) controllers: every documented behaviour pinned."""

import numpy as np
import pytest

from truckcool.control import Command, Measurement, PIController, RuleBasedController


def meas(t_cl1_c: float, t_s: float = 0.0) -> Measurement:
    x = np.array([50.0, 50.0, 55.0, t_cl1_c, t_cl1_c - 1.0])
    d = np.array([1000.0, 10000.0, 60.0, 0.3, 35.0])
    return Measurement(t_s, x, d, np.empty((0, 5)), Command(0.0, 1400.0))


@pytest.mark.parametrize(("t_cl1", "pump_rpm"), [
    (10.0, 1400.0), (25.0, 1400.0), (30.0, 1400.0), (40.0, 3500.0), (50.0, 5600.0),
    (60.0, 5600.0), (90.0, 5600.0),
])
def test_rule_based_pump_ramp(t_cl1, pump_rpm):
    assert RuleBasedController().step(meas(t_cl1)).n_pump_rpm == pytest.approx(pump_rpm)


def test_rule_based_fan_hysteresis_both_ways():
    rb = RuleBasedController()
    rising = [38.0, 42.0, 44.9]
    assert all(rb.step(meas(t)).n_fan_rpm == 0.0 for t in rising)  # off until 45
    on = rb.step(meas(45.0)).n_fan_rpm
    assert on == pytest.approx(0.6 * 2570)  # ramp 40->20 %, 50->100 %: 60 % at 45
    # falling: stays on down to 40 degC, with the ramp's value
    assert rb.step(meas(42.0)).n_fan_rpm == pytest.approx(0.36 * 2570)
    assert rb.step(meas(40.0)).n_fan_rpm == pytest.approx(0.20 * 2570)
    assert rb.step(meas(39.99)).n_fan_rpm == 0.0  # off below 40
    assert rb.step(meas(44.0)).n_fan_rpm == 0.0  # and stays off until 45 again
    rb.reset()
    assert rb.step(meas(44.0)).n_fan_rpm == 0.0


def test_rule_based_fan_floor_and_full_speed():
    rb = RuleBasedController()
    rb.step(meas(46.0))
    for t in np.linspace(40.0, 80.0, 81):
        assert rb.step(meas(float(t))).n_fan_rpm >= 0.2 * 2570 - 1e-9
    assert rb.step(meas(55.0)).n_fan_rpm == pytest.approx(2570.0)
    # the floor acts when the ramp is below 20 % while on: lower the off threshold to see it
    from truckcool.control import RuleBasedSettings
    low = RuleBasedController(RuleBasedSettings(fan_off_c=30.0))
    low.step(meas(46.0))
    assert low.step(meas(35.0)).n_fan_rpm == pytest.approx(0.2 * 2570)


def test_pi_saturates_both_ways():
    pi = PIController()
    hot = pi.step(meas(49.0))
    assert hot == Command(2570.0, 5600.0)
    pi.reset()
    cold = pi.step(meas(45.0))
    assert cold.n_fan_rpm == pytest.approx(0.01 / 100 * 2570)
    assert cold.n_pump_rpm == pytest.approx(1400.0)


def test_pi_pump_saturates_at_smaller_error_than_fan():
    errors = np.linspace(0.0, 0.02, 2001)

    def first_saturating(which):
        for e in errors:
            pi = PIController()
            cmd = pi.step(meas(48.0 + e))
            value = cmd.n_fan_rpm if which == "fan" else cmd.n_pump_rpm
            if value >= (2570.0 if which == "fan" else 5600.0) - 1e-9:
                return e
        return np.inf

    e_pump, e_fan = first_saturating("pump"), first_saturating("fan")
    # from the lower limit: pump (80-20)/43563.933 K, fan (100-0.01)/10000 K
    assert e_pump == pytest.approx(60 / 43563.933, abs=2e-5)
    assert e_fan == pytest.approx(99.99 / 10000, abs=2e-5)
    assert e_pump < e_fan


def test_pi_integrator_stops_winding_while_clamped():
    pi = PIController()
    for _ in range(600):  # ten minutes far above the setpoint, outputs clamped high
        pi.step(meas(55.0))
    assert pi.fan.integrator_pct <= 100.0 and pi.pump.integrator_pct <= 80.0
    assert pi.fan.saturated(7.0) and pi.pump.saturated(7.0)
    # a clamped loop must not keep integrating: state after 600 s equals state after 10 s
    pi2 = PIController()
    for _ in range(10):
        pi2.step(meas(55.0))
    assert pi.fan.integrator_pct == pytest.approx(pi2.fan.integrator_pct)
    # below the setpoint the output leaves saturation at the next sample (no windup delay)
    below = pi.step(meas(47.99))
    assert below.n_pump_rpm < 5600.0 and below.n_fan_rpm < 2570.0


def test_pi_integrates_error_when_unsaturated():
    pi = PIController()
    e = 1e-4  # small enough to leave both loops unsaturated from the lower limit
    cmd1 = pi.step(meas(48.0 + e))
    cmd2 = pi.step(meas(48.0 + e))
    # u = P e + x_i, x_i grows by I Ts e per sample
    assert cmd1.n_fan_rpm == pytest.approx((10000 * e + 0.01) * 25.70)
    assert cmd2.n_fan_rpm - cmd1.n_fan_rpm == pytest.approx(500 * e * 25.70)
    assert cmd2.n_pump_rpm - cmd1.n_pump_rpm == pytest.approx(9759.3904 * e * 70.0)
