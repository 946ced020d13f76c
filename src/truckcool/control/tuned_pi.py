"""A PI controller tuned by truckcool from the circuit model: the fair feedback baseline.

The paper's PI (Table 11) runs two loops with gains of 10^4 %/K on the same error, so both
actuators jump between their limits every few seconds. A thermal engineer would tune a PI from
the plant instead. This one, ``pi-tuned``, is built in three steps from the controller's model
(:func:`tune_pi`), at a documented operating point (default: the mean loads of the selv-like
cycle at 35 degC):

1. **Allocation.** One PI output ``v`` in 0..100 % drives both actuators along the least-power
   path: the steady states of a fan x pump grid give, for each electrical power, the pair with
   the coolest T_cl1; the Pareto front (power up, T_cl1 down) is made monotone in both speeds
   and smoothed, and ``v`` is the position on it by power (0: least cooling, 100: full).
2. **Plant model.** A step of ``v`` at the operating point where the steady T_cl1 equals the
   setpoint, simulated on the nonlinear model, is fitted with a first-order-plus-dead-time
   model ``k exp(-theta s) / (tau s + 1)`` (least squares).
3. **Gains (SIMC, Skogestad 2003).** ``K_c = tau / (|k| (tau_c + theta))``,
   ``T_i = min(tau, 4 (tau_c + theta))``, with the closed-loop time constant
   ``tau_c = closed_loop_factor * tau`` (1: as fast as the open loop, a smooth, robust setting;
   SIMC's tight setting is ``tau_c = theta``).

The loop runs every second with clamping anti-windup (:class:`truckcool.control.pi.PILoop`),
and its speeds lie within the run's :class:`~truckcool.params.ActuatorParams` ranges.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq, least_squares

from truckcool.actuators import fan_power_w, oil_mass_flow_kg_s, pump_power_w
from truckcool.control.base import Command, Controller, Measurement
from truckcool.control.pi import PILoop
from truckcool.params import Params, ParamsBase, quantity
from truckcool.thermal import Plant, steady_state
from truckcool.thermal.circuit import STATE_INDEX

TUNING = "truckcool model-based tuning (not in the paper)"
SELV_35 = "selv-like mean at 35 degC (README)"
_T_CL1 = STATE_INDEX["t_cl1_c"]


class TunedPISettings(ParamsBase):
    """Operating point and tuning knob of :class:`TunedPIController` (``[pi_tuned]``)."""

    t_ref_c: float = quantity(48.0, "degC", "paper Table 11 (the PI's setpoint)",
                              "T_cl1 setpoint.")
    sample_time_s: float = quantity(1.0, "s", "paper 4.1", "Controller sample time.", gt=0)
    closed_loop_factor: float = quantity(1.0, "-", TUNING, "SIMC closed-loop time constant "
                                         "over the open-loop one, tau_c / tau (larger: calmer).",
                                         gt=0, le=20)
    q_loss_m_w: float = quantity(3650.0, "W", SELV_35, "Operating point: loss per motor.", ge=0)
    q_loss_aux_w: float = quantity(12200.0, "W", SELV_35, "Operating point: auxiliary loss.",
                                   ge=0)
    v_kmh: float = quantity(57.0, "km/h", SELV_35 + " (550 km in 9.7 h)",
                            "Operating point: vehicle speed.", ge=0, le=150)
    n_motor_rpm: float = quantity(1800.0, "rpm", TUNING, "Operating point: motor speed (oil "
                                  "flow, Eq. 23).", ge=0)
    t_amb_c: float = quantity(35.0, "degC", SELV_35, "Operating point: ambient temperature.",
                              ge=-40, le=60)
    grid_points: int = quantity(15, "-", TUNING, "Fan and pump speeds per axis of the "
                                "allocation grid.", ge=5, le=60)


@dataclass(frozen=True)
class PITuning:
    """What :func:`tune_pi` found.

    Attributes
    ----------
    kc_pct_per_k, ti_s : float
        PI gain (% of the allocation per K) and integral time, s.
    gain_k_per_pct, tau_s, dead_time_s : float
        The fitted first-order-plus-dead-time model from ``v`` to T_cl1.
    v0_pct : float
        Allocation position whose steady T_cl1 is the setpoint.
    v_pct, n_fan_rpm, n_pump_rpm, power_w : numpy.ndarray
        The allocation curve (knots, increasing ``v``) and its electrical power.
    """

    kc_pct_per_k: float
    ti_s: float
    gain_k_per_pct: float
    tau_s: float
    dead_time_s: float
    v0_pct: float
    v_pct: np.ndarray
    n_fan_rpm: np.ndarray
    n_pump_rpm: np.ndarray
    power_w: np.ndarray

    def allocate(self, v_pct: float) -> tuple[float, float]:
        """Fan and pump speed (rpm) at allocation position ``v_pct``."""
        return (float(np.interp(v_pct, self.v_pct, self.n_fan_rpm)),
                float(np.interp(v_pct, self.v_pct, self.n_pump_rpm)))


def _disturbance(s: TunedPISettings, params: Params) -> np.ndarray:
    mdot_oil = float(oil_mass_flow_kg_s(s.n_motor_rpm, params))
    return np.array([s.q_loss_m_w, s.q_loss_aux_w, s.v_kmh, mdot_oil, s.t_amb_c])


def allocation_curve(params: Params, s: TunedPISettings):
    """Knots (v %, fan rpm, pump rpm, power W) of the least-power path, see the module doc."""
    a = params.actuators
    d0 = _disturbance(s, params)
    fans = np.linspace(a.n_fan_min_rpm, a.n_fan_max_rpm, s.grid_points)
    pumps = np.linspace(a.n_pump_min_rpm, a.n_pump_max_rpm, s.grid_points)
    t_cl1 = np.empty((fans.size, pumps.size))
    x = None
    for i, f in enumerate(fans):
        for j, p in enumerate(pumps):
            x = steady_state(np.r_[d0, f, p], params, x)
            t_cl1[i, j] = x[_T_CL1]
    ff, pp = np.meshgrid(fans, pumps, indexing="ij")
    power = np.asarray(fan_power_w(ff, params) + pump_power_w(pp, params))
    order = np.argsort(power.ravel(), kind="stable")
    best, front = np.inf, []
    for k in order:  # Pareto front: each point cooler than every cheaper one
        if t_cl1.flat[k] < best - 1e-9:
            best = t_cl1.flat[k]
            front.append(k)
    fan = np.maximum.accumulate(ff.flat[front])
    pump = np.maximum.accumulate(pp.flat[front])
    # smooth the grid's staircase (moving average of 5), keeping both speeds monotone
    kern = np.ones(5) / 5.0
    fan = np.maximum.accumulate(np.convolve(np.pad(fan, 2, mode="edge"), kern, "valid"))
    pump = np.maximum.accumulate(np.convolve(np.pad(pump, 2, mode="edge"), kern, "valid"))
    fan[0], pump[0], fan[-1], pump[-1] = fans[0], pumps[0], fans[-1], pumps[-1]
    power_w = np.asarray(fan_power_w(fan, params) + pump_power_w(pump, params))
    power_w = np.maximum.accumulate(power_w)
    span = power_w[-1] - power_w[0]
    v = 100.0 * (power_w - power_w[0]) / span
    keep = np.r_[True, np.diff(v) > 1e-9]
    return v[keep], fan[keep], pump[keep], power_w[keep]


def _fopdt(t_s: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    def model(z):
        k, tau, theta = z
        return k * (1.0 - np.exp(-np.clip(t_s - theta, 0.0, None) / tau))

    k0 = y[-1]
    tau0 = float(t_s[np.argmax(np.abs(y) >= 0.63 * abs(k0))]) or 60.0
    fit = least_squares(lambda z: model(z) - y, [k0, tau0, 1.0],
                        bounds=([-np.inf, 1.0, 0.0], [np.inf, 1e5, 600.0]))
    return float(fit.x[0]), float(fit.x[1]), float(fit.x[2])


def tune_pi(params: Params | None = None, settings: TunedPISettings | None = None) -> PITuning:
    """Allocation, plant model and SIMC gains of the tuned PI (see the module doc)."""
    return _tune(params or Params(), settings or TunedPISettings())


@lru_cache(maxsize=16)
def _tune(params: Params, s: TunedPISettings) -> PITuning:
    v, fan, pump, power = allocation_curve(params, s)
    d0 = _disturbance(s, params)

    def allocate(v_pct):
        return np.interp(v_pct, v, fan), np.interp(v_pct, v, pump)

    def t_steady(v_pct):
        return steady_state(np.r_[d0, allocate(v_pct)], params)[_T_CL1]

    lo, hi = t_steady(100.0), t_steady(0.0)
    v0 = 100.0 if s.t_ref_c <= lo else 0.0 if s.t_ref_c >= hi else brentq(
        lambda z: t_steady(z) - s.t_ref_c, 0.0, 100.0, xtol=1e-6)
    # a step of 5 % of v (inward at the ends) on the nonlinear model
    dv = 5.0 if v0 <= 95.0 else -5.0
    x0 = steady_state(np.r_[d0, allocate(v0)], params)
    n = 3600
    u = np.tile(np.r_[d0, allocate(v0 + dv)], (n, 1))
    xs = Plant(params).simulate(x0, u, 1.0)
    t = np.arange(n + 1, dtype=float)
    k, tau, theta = _fopdt(t, (xs[:, _T_CL1] - x0[_T_CL1]) / dv)
    tau_c = s.closed_loop_factor * tau
    kc = tau / (abs(k) * (tau_c + theta))
    ti = min(tau, 4.0 * (tau_c + theta))
    return PITuning(kc_pct_per_k=kc, ti_s=ti, gain_k_per_pct=k, tau_s=tau, dead_time_s=theta,
                    v0_pct=float(v0), v_pct=v, n_fan_rpm=fan, n_pump_rpm=pump, power_w=power)


class TunedPIController(Controller):
    """One PI loop on T_cl1 driving fan and pump along the least-power allocation.

    Parameters
    ----------
    settings : TunedPISettings, optional
    params : Params, optional
        The controller's model (tuning) and the actuators (ranges, powers).
    """

    name = "pi-tuned"

    def __init__(self, settings: TunedPISettings | None = None, params: Params | None = None):
        self.settings = settings or TunedPISettings()
        self.params = params or Params()
        self.tuning = tune_pi(self.params, self.settings)
        self.sample_time_s = self.settings.sample_time_s
        tn = self.tuning
        self.loop = PILoop(tn.kc_pct_per_k, tn.kc_pct_per_k / tn.ti_s, 0.0, 100.0,
                           self.sample_time_s)
        self.reset()

    def reset(self) -> None:
        self.loop.reset()

    def step(self, meas: Measurement) -> Command:
        error_k = float(meas.x[_T_CL1]) - self.settings.t_ref_c
        v = self.loop.update(error_k)
        return Command(*self.params.actuators.clip_rpm(*self.tuning.allocate(v)))

    def diagnostics(self) -> dict:
        tn = self.tuning
        return {"pi_tuned_kc_pct_per_k": tn.kc_pct_per_k, "pi_tuned_ti_s": tn.ti_s,
                "pi_tuned_tau_s": tn.tau_s, "pi_tuned_dead_time_s": tn.dead_time_s}
