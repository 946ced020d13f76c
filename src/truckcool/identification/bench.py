"""A virtual test bench: the circuit with known parameters run through a roller campaign.

The paper's roller-bench data (DLG Gross-Umstadt, paper 3.7) are not public. This bench stands
in for them: the plant with the "true" parameters (default: Appendix A, ``CircuitParams()``)
is driven through a long mixed-load campaign and its temperatures are "measured" by noisy,
quantised sensors, and the result is written in the same file format a user brings
(:mod:`.dataformat`).

Campaign (default 6 h; a shorter one scales every phase by the same factor): idle, mixed
load, highway, recuperation (UN/ECE R13-style continuous braking: the motors work as
generators at high loss), stand-still soaks, light-load cool-downs (low pump speeds: the
identification window must cover the flows the validation window sees), a UN/ECE R85-style
30 min continuous full-load segment (100-130 min), and in the validation part a cool-down and
a second 30 min full-load block. The plan is :data:`PHASES_6H`. Per second, motor and auxiliary
loads fluctuate around each phase's level (a seeded first-order random process, about +-10 %),
speed changes are ramped at 0.5 m/s^2. Ambient 40 degC for the first 280 min (the
identification window), then falling linearly to 25 degC within 30 min.

Fan and pump follow a thermostat rule of the bench's own (not a truckcool controller): pump
speed linear in the measured T_cl1 from 1400 rpm at 50 degC to 5600 rpm at 70 degC; fan on
above 42 degC, off below 35 degC (hysteresis), while on 600 rpm at 35 degC rising to 2570 rpm
at 75 degC (the bands keep both speeds moving inside the identification window, low pump
speeds included, which the flow exponents need); both rate-limited (fan 200 rpm/s, pump 500 rpm/s).

Sensor model (:class:`SensorNoise`) for T_cl1, T_M, T_oil: the datasheet class is +-3.29 K
over 20..120 degC; each sensor gets a constant offset drawn uniformly within +- half the class
(an individual sensor at a fixed point sits well inside its class bound, which also covers
gain error over the whole range), plus white Gaussian noise of 0.3 K standard deviation, then
rounding to the 0.1 K resolution of the logger. Inputs (losses, speeds, ambient) are written
exact: on the real bench they are computed or controlled quantities. The plant is integrated
with 0.25 s Rosenbrock substeps (finer than the 1 s steps of the identification model, so the
fit does not see its own discretisation). Initial state: everything soaked at the ambient.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from truckcool.actuators import oil_mass_flow_kg_s
from truckcool.identification.dataformat import Campaign
from truckcool.params import CircuitParams
from truckcool.thermal import Plant
from truckcool.vehicle.longitudinal import gear_sequence, motor_speed_rpm
from truckcool.vehicle.params import VehicleParams


@dataclass(frozen=True)
class SensorNoise:
    """Temperature-sensor model of the virtual bench (applied to T_cl1, T_M, T_oil).

    Attributes
    ----------
    accuracy_c : float
        Datasheet accuracy class, +- K (paper 3.9: 3.29 K over 20..120 degC).
    offset_share : float
        Constant per-sensor offset drawn uniformly within +- ``offset_share * accuracy_c``.
    white_sigma_c : float
        Standard deviation of the white noise, K.
    quantum_c : float
        Logger resolution, K (values are rounded to multiples of it).
    """

    accuracy_c: float = 3.29
    offset_share: float = 0.5
    white_sigma_c: float = 0.3
    quantum_c: float = 0.1

    @classmethod
    def none(cls) -> SensorNoise:
        """Perfect sensors (for recovery tests)."""
        return cls(accuracy_c=0.0, offset_share=0.0, white_sigma_c=0.0, quantum_c=0.0)


@dataclass(frozen=True)
class BenchSettings:
    """The roller campaign of the virtual bench.

    Attributes
    ----------
    duration_h : float
        Campaign length; the phase plan below is scaled to it (default 6 h).
    split_min_of_6h : float
        End of the 40 degC part in the 6 h plan, min (paper: 280 min); scaled with the duration.
    t_amb_hot_c, t_amb_cool_c : float
        Ambient before and after the split, degC (paper: about 40 and 25).
    amb_fall_min_of_6h : float
        Duration of the ambient ramp after the split, min of the 6 h plan.
    vehicle : VehicleParams
        Wheel radius, gear ratios and shift speeds for the motor speed (SPEC 2, paper Table 2):
        the vehicle's gearbox (:func:`truckcool.vehicle.longitudinal.motor_speed_rpm`).
    max_substep_s : float
        Integration substep of the "true" plant, s.
    """

    duration_h: float = 6.0
    split_min_of_6h: float = 280.0
    t_amb_hot_c: float = 40.0
    t_amb_cool_c: float = 25.0
    amb_fall_min_of_6h: float = 30.0
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    max_substep_s: float = 0.25

    @property
    def duration_s(self) -> int:
        """Length of the campaign, s (``duration_h`` rounded to whole seconds)."""
        return int(round(self.duration_h * 3600))

    @property
    def split_s(self) -> float:
        """End of the identification window, s."""
        return self.split_min_of_6h * 60 * self.duration_h / 6.0


# Phase plan of the 6 h campaign: (minutes, roller speed km/h, loss per motor W, aux heat W).
# Levels follow the heat loads SPEC 7 derives from the paper (aux 14-19 kW mean, motors a few
# kW on a cycle) with the R85 full load at the top of the brief's range.
PHASES_6H: tuple[tuple[float, float, float, float], ...] = (
    (10, 0, 0, 5000),          # idle soak
    (30, 45, 4000, 11000),     # mixed load
    (30, 85, 6500, 16000),     # highway
    (15, 60, 7000, 8000),      # recuperation (continuous braking)
    (15, 0, 0, 5000),          # stand-still
    (30, 80, 12500, 23000),    # UN/ECE R85-style 30 min full load
    (20, 50, 6000, 10000),     # recuperation
    (30, 30, 3000, 12000),     # mixed, low speed
    (30, 85, 8000, 18000),     # highway
    (20, 40, 800, 5000),       # cool-down at light load (oil circulates), fuel cells idling
    (50, 65, 9000, 20000),     # mixed high load
    (10, 85, 7000, 15000),     # validation: highway while the ambient falls
    (25, 40, 800, 5000),       # cool-down at light load (oil circulates), fuel cells idling
    (30, 80, 12500, 23000),    # second full-load block
    (15, 50, 6000, 9000),      # recuperation
)
"""Phases of the 6 h campaign: (duration min, roller speed km/h, loss per motor W, aux heat W)."""


def _fluctuation(rng: np.random.Generator, n: int, tau_s: float, rel: float) -> np.ndarray:
    """Seeded first-order random process, mean 1, std about ``rel``."""
    a = np.exp(-1.0 / tau_s)
    e = rng.normal(0.0, rel * np.sqrt(1 - a * a), n)
    out = np.empty(n)
    z = 0.0
    for k in range(n):
        z = a * z + e[k]
        out[k] = 1.0 + z
    return np.clip(out, 0.5, 1.5)


def _ramp(target: np.ndarray, max_rate: float) -> np.ndarray:
    out = np.empty_like(target)
    y = target[0]
    for k, v in enumerate(target):
        y += np.clip(v - y, -max_rate, max_rate)
        out[k] = y
    return out


def disturbance_profile(settings: BenchSettings, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Per-second roller speed, motor loss, aux heat, motor speed, oil flow and ambient.

    Parameters
    ----------
    settings : BenchSettings
        The campaign (length, ambient schedule, load scaling).
    rng : numpy.random.Generator
        Seeded generator of the load fluctuations.

    Returns
    -------
    dict
        ``{column: per-second array}`` with units in the names.
    """
    n = settings.duration_s
    scale = settings.duration_h / 6.0
    edges = np.cumsum([0.0] + [p[0] * 60 * scale for p in PHASES_6H])
    t = np.arange(n, dtype=float)
    phase = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(PHASES_6H) - 1)
    plan = np.asarray(PHASES_6H)[phase]
    v = _ramp(plan[:, 1], 0.5 * 3.6)  # 0.5 m/s^2
    q_m = _ramp(plan[:, 2], 500.0) * _fluctuation(rng, n, 30.0, 0.10)
    q_aux = _ramp(plan[:, 3], 300.0) * _fluctuation(rng, n, 60.0, 0.08)
    # the vehicle's gearbox (shift state machine with hysteresis) on the roller speed
    gear = gear_sequence(v, settings.vehicle)
    n_m = motor_speed_rpm(v / 3.6, settings.vehicle, gear)
    split, fall = settings.split_s, settings.amb_fall_min_of_6h * 60 * scale
    t_amb = settings.t_amb_hot_c + (settings.t_amb_cool_c - settings.t_amb_hot_c) * np.clip(
        (t - split) / fall, 0.0, 1.0)
    return {"t_s": t, "v_kmh": v, "q_loss_m_w": np.where(v > 0, q_m, 0.0),
            "q_loss_aux_w": q_aux, "n_m_rpm": n_m,
            "mdot_oil_kg_s": np.asarray(oil_mass_flow_kg_s(n_m), float), "t_amb_c": t_amb}


def thermostat(t_cl1_c: float, fan_on: bool) -> tuple[float, float, bool]:
    """The bench's own fan/pump rule: (n_fan_rpm, n_pump_rpm, fan_on) from the measured T_cl1.

    Parameters
    ----------
    t_cl1_c : float
        Measured coolant temperature T_cl1, degC.
    fan_on : bool
        Whether the fan ran in the previous second (hysteresis).

    Returns
    -------
    tuple
        (n_fan_rpm, n_pump_rpm, fan_on).
    """
    n_pump = float(np.interp(t_cl1_c, [50.0, 70.0], [1400.0, 5600.0]))
    fan_on = t_cl1_c > 35.0 if fan_on else t_cl1_c > 42.0
    n_fan = float(np.interp(t_cl1_c, [35.0, 75.0], [600.0, 2570.0])) if fan_on else 0.0
    return n_fan, n_pump, fan_on


def run_bench(params: CircuitParams | None = None, *, settings: BenchSettings | None = None,
              noise: SensorNoise | None = None, seed: int = 0) -> Campaign:
    """Run the virtual bench and return the "measured" campaign.

    Parameters
    ----------
    params : CircuitParams, optional
        True plant parameters (default Appendix A).
    settings : BenchSettings, optional
        Campaign plan (default 6 h).
    noise : SensorNoise, optional
        Sensor model (default :class:`SensorNoise()`; ``SensorNoise.none()`` for exact data).
    seed : int
        Seed of the load fluctuations and of the sensor noise.

    Returns
    -------
    Campaign
        With ``t_aux_c`` and ``t_cl2_c`` absent (not measured, as on the paper's bench).
    """
    params = params or CircuitParams()
    settings = settings or BenchSettings()
    noise = noise or SensorNoise()
    rng = np.random.default_rng(seed)
    d = disturbance_profile(settings, rng)
    n = d["t_s"].size
    offsets = rng.uniform(-1, 1, 3) * noise.offset_share * noise.accuracy_c
    white = rng.normal(0.0, 1.0, (n, 3)) * noise.white_sigma_c

    def sense(x_true: np.ndarray, k: int) -> np.ndarray:
        y = x_true[[3, 0, 1]] + offsets + white[k]
        return np.round(y / noise.quantum_c) * noise.quantum_c if noise.quantum_c > 0 else y

    plant = Plant(params, max_substep_s=settings.max_substep_s)
    x = np.full(5, d["t_amb_c"][0])
    meas = np.empty((n, 3))
    fan = np.empty(n)
    pump = np.empty(n)
    fan_on, n_fan, n_pump = False, 0.0, 1400.0
    for k in range(n):
        meas[k] = sense(x, k)
        f_cmd, p_cmd, fan_on = thermostat(meas[k, 0], fan_on)
        n_fan += float(np.clip(f_cmd - n_fan, -200.0, 200.0))
        n_pump += float(np.clip(p_cmd - n_pump, -500.0, 500.0))
        fan[k], pump[k] = n_fan, n_pump
        u = [d["q_loss_m_w"][k], d["q_loss_aux_w"][k], d["v_kmh"][k], d["mdot_oil_kg_s"][k],
             d["t_amb_c"][k], n_fan, n_pump]
        x = plant.step(x, u, 1.0)
    return Campaign(
        t_s=d["t_s"], t_cl1_c=meas[:, 0], t_m_c=meas[:, 1], t_oil_c=meas[:, 2],
        q_loss_m_w=d["q_loss_m_w"], q_loss_aux_w=d["q_loss_aux_w"], v_kmh=d["v_kmh"],
        mdot_oil_kg_s=d["mdot_oil_kg_s"], t_amb_c=d["t_amb_c"], n_fan_rpm=fan,
        n_pump_rpm=pump, source=f"virtual bench (seed {seed})")
