"""The cost of Eq. 35, written once: hand calculations and its use on finished runs."""

from __future__ import annotations

import numpy as np
import pytest

from truckcool.control.cost import closed_loop_cost, stage_cost


def test_stage_cost_by_hand():
    assert stage_cost(50.0, 1000.0, k1=50.0, k2=0.02, t_ref_c=48.0) == pytest.approx(
        50.0 * 4.0 + 20.0)
    assert stage_cost(47.0, 1000.0, k1=50.0, k2=0.02, t_ref_c=48.0) == pytest.approx(20.0)


def test_closed_loop_cost_samples_temperature_and_integrates_energy():
    n = 35  # 34 one-second intervals: stages at 0, 10, 20, 30 (the last one 4 s long)
    t = np.arange(n, dtype=float)
    t_cl1 = 48.0 + 0.1 * t  # 48.0, 49.0, 50.0, 51.0 at the stage starts
    power = np.where(t < 10, 500.0, 1500.0)
    j = closed_loop_cost(t, t_cl1, power, k1=50.0, k2=0.02, t_ref_c=48.0, ts_s=10.0)
    assert j["j_temp"] == pytest.approx(50.0 * (0.0 + 1.0 + 4.0 + 9.0))
    energy_j = 10 * 500.0 + 24 * 1500.0  # every interval counted once, the last row not
    assert j["j_energy"] == pytest.approx(0.02 * energy_j)
    assert j["j_total"] == pytest.approx(j["j_temp"] + j["j_energy"])


def test_every_run_summary_has_the_cost_and_the_time_above_the_reference():
    from truckcool.simulation import run_case

    s = run_case("selv-like", 40.0, "pi", duration_s=1200).summary
    assert s["j_total"] == pytest.approx(s["j_temp"] + s["j_energy"])
    # K2 x E_CS: the energy term is the run's energy, exactly
    assert s["j_energy"] == pytest.approx(0.02 * s["energy_kwh"] * 3.6e6, rel=1e-12)
    assert 0.0 <= s["t_cl1_above_ref_s"] <= s["duration_s"]
