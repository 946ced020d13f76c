"""Test data: seeded synthetic disturbances, for exercising the NMPC quickly and independently.

The vehicle model (:func:`truckcool.vehicle.build_disturbances`) is the project's real source of
disturbances; this helper of the test suite (imported by the tests as ``synthetic_disturbances``,
pytest puts this folder on the path) gives the NMPC's tests short, varied, reproducible drives
without the cycle files: stops, town and rural segments with the vehicle's own road forces and
gearbox (:mod:`truckcool.vehicle.longitudinal`), traction-dependent motor losses and a slowly
varying fuel-cell auxiliary heat, all at 1 Hz.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from truckcool.actuators import oil_mass_flow_kg_s
from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.vehicle import VehicleParams
from truckcool.vehicle.longitudinal import motor_speed_rpm, road_forces_n


def synthetic_disturbances(duration_s: int, ambient_c: float, seed: int = 0,
                           q_aux_mean_w: float = 16000.0) -> np.ndarray:
    """A (duration_s, 5) 1 Hz disturbance series in ``DISTURBANCE_NAMES`` order.

    Parameters
    ----------
    duration_s : int
        Length, s.
    ambient_c : float
        Constant ambient temperature, degC.
    seed : int
        Seed of the random segments and loads.
    q_aux_mean_w : float
        Mean fuel-cell auxiliary heat, W (SPEC 6 implies 14-19 kW on the paper's cycles).
    """
    rng = np.random.default_rng(seed)
    n = int(duration_s)
    target = np.empty(n)
    grade = np.empty(n)
    k = 0
    while k < n:
        kind = rng.choice(3, p=[0.2, 0.35, 0.45])
        length = int(rng.integers(20, 120) if kind == 0 else rng.integers(120, 900))
        v = 0.0 if kind == 0 else (rng.uniform(20, 50) if kind == 1 else rng.uniform(60, 85))
        target[k:k + length] = v
        grade[k:k + length] = 0.0 if kind == 0 else rng.uniform(-0.03, 0.06)
        k += length
    v_ms = np.zeros(n)
    for i in range(1, n):  # accelerate at 0.5 m/s2, brake at 1 m/s2 towards the target
        dv = target[i] / 3.6 - v_ms[i - 1]
        v_ms[i] = v_ms[i - 1] + np.clip(dv, -1.0, 0.5)
    accel = np.gradient(v_ms)
    v_kmh = v_ms * 3.6
    vp = VehicleParams()
    n_motor_rpm = motor_speed_rpm(v_ms, vp)
    force_n = road_forces_n(v_ms, accel, 100.0 * grade, vp)["f_total_n"]
    p_motor_w = np.abs(force_n * v_ms) / 2  # two motors share the wheel power
    q_loss_m_w = np.where(v_ms > 0.1, 400.0 + 0.045 * p_motor_w, 0.0)
    t = np.arange(n)
    wander = np.cumsum(rng.normal(0, 40.0, n))
    q_aux_w = np.clip(q_aux_mean_w * (1 + 0.25 * np.sin(2 * np.pi * t / 1800.0))
                      + wander - wander.mean(), 3000.0, 30000.0)
    return np.column_stack([q_loss_m_w, q_aux_w, v_kmh,
                            oil_mass_flow_kg_s(n_motor_rpm), np.full(n, float(ambient_c))])


def synthetic_frame(duration_s: int, ambient_c: float, seed: int = 0, **kwargs) -> pd.DataFrame:
    """:func:`synthetic_disturbances` as the DataFrame :func:`truckcool.simulation.simulate`
    takes (``t_s`` and the ``DISTURBANCE_NAMES`` columns)."""
    d = synthetic_disturbances(duration_s, ambient_c, seed, **kwargs)
    frame = pd.DataFrame(d, columns=list(DISTURBANCE_NAMES))
    frame.insert(0, "t_s", np.arange(d.shape[0], dtype=float))
    frame.attrs["cycle"] = f"synthetic-{seed}"
    return frame
