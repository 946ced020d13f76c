"""The PI benchmark controller of the paper's Table 11: two independent loops on T_cl1 - 48 degC.

Each loop is a discrete PI (forward-Euler integrator, sample 1 s, D = 0) whose gains act on
percent of rated speed per kelvin, as printed: fan P = 10 000, I = 500, output 0.01..100 % of
2570 rpm; pump P = 43 563.933, I = 9 759.3904, output 20..80 % of 7000 rpm (1400..5600 rpm).
With such gains both loops saturate at errors of milli-kelvins; the pump (larger P) saturates at
a smaller error than the fan, which is the sequencing the paper describes.

Anti-windup by clamping (as Simulink's PID block): the integrator holds while the unsaturated
output is beyond a limit and the error pushes further into it; the integrator state is also
kept within the output limits. Interpretation (the paper is silent): the integrator starts at
the lower output limit, so a cold start commands minimum cooling.

Percent refers to the rated speeds of the run's :class:`~truckcool.params.ActuatorParams`, and
each loop's output limits are Table 11's intersected with that object's ranges (the one owner of
the actuator limits), so the integrator never winds up against a limit the simulator would clip.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import model_validator

from truckcool.control.base import Command, Controller, Measurement
from truckcool.params import ActuatorParams, ParamsBase, quantity
from truckcool.thermal.circuit import STATE_INDEX

TABLE_11 = "paper Table 11"


class PISettings(ParamsBase):
    """Gains, setpoint and limits of the two PI loops (paper Table 11)."""

    sample_time_s: float = quantity(1.0, "s", TABLE_11, "Sample time of both loops.", gt=0)
    t_ref_c: float = quantity(48.0, "degC", TABLE_11, "Common T_cl1 setpoint.")
    fan_p: float = quantity(10000.0, "%/K", TABLE_11, "Fan proportional gain.", ge=0)
    fan_i: float = quantity(500.0, "%/(K s)", TABLE_11, "Fan integral gain.", ge=0)
    fan_min_pct: float = quantity(0.01, "%", TABLE_11, "Fan output/integrator lower limit.", ge=0)
    fan_max_pct: float = quantity(100.0, "%", TABLE_11, "Fan output/integrator upper limit.", gt=0)
    pump_p: float = quantity(43563.933, "%/K", TABLE_11, "Pump proportional gain.", ge=0)
    pump_i: float = quantity(9759.3904, "%/(K s)", TABLE_11, "Pump integral gain.", ge=0)
    pump_min_pct: float = quantity(20.0, "%", TABLE_11, "Pump lower limit (1400 rpm).", ge=0)
    pump_max_pct: float = quantity(80.0, "%", TABLE_11, "Pump upper limit (5600 rpm).", gt=0)

    @model_validator(mode="after")
    def _ranges(self) -> PISettings:
        for name in ("fan", "pump"):
            lo, hi = getattr(self, f"{name}_min_pct"), getattr(self, f"{name}_max_pct")
            if not lo < hi:
                raise ValueError(f"{name}_min_pct ({lo:g}) must be below {name}_max_pct ({hi:g})")
        return self


@dataclass
class PILoop:
    """One discrete PI loop with clamping anti-windup; output in percent."""

    p: float
    i: float
    lo_pct: float
    hi_pct: float
    ts_s: float
    integrator_pct: float = 0.0

    def reset(self) -> None:
        """Clear the integral state (start of a run)."""
        self.integrator_pct = self.lo_pct

    def saturated(self, error_k: float) -> bool:
        """Whether the loop is clamped: beyond a limit with the error pushing further."""
        raw = self.p * error_k + self.integrator_pct
        return (raw > self.hi_pct and error_k > 0) or (raw < self.lo_pct and error_k < 0)

    def update(self, error_k: float) -> float:
        """One sample of the loop: proportional plus clamped integral action.

        Parameters
        ----------
        error_k : float
            Control error ``T_cl1 - T_ref``, K.

        Returns
        -------
        float
            The loop's output, %, within its limits.
        """
        raw = self.p * error_k + self.integrator_pct
        out = min(max(raw, self.lo_pct), self.hi_pct)
        if not self.saturated(error_k):
            self.integrator_pct += self.i * self.ts_s * error_k
            self.integrator_pct = min(max(self.integrator_pct, self.lo_pct), self.hi_pct)
        return out


def _limits_pct(lo_pct: float, hi_pct: float, lo_rpm: float, hi_rpm: float,
                rated_rpm: float) -> tuple[float, float]:
    """A loop's output limits, %: its own intersected with the actuator's range."""
    lo = max(lo_pct, 100.0 * lo_rpm / rated_rpm)
    hi = min(hi_pct, 100.0 * hi_rpm / rated_rpm)
    if not lo < hi:
        raise ValueError(f"PI output limits {lo_pct:g}..{hi_pct:g} % do not overlap the "
                         f"actuator range {lo_rpm:g}..{hi_rpm:g} rpm")
    return lo, hi


class PIController(Controller):
    """Two independent PI loops, fan and pump, on e = T_cl1 - T_ref (paper Table 11).

    Parameters
    ----------
    settings : PISettings, optional
        Gains, setpoint, limits (default: the paper's).
    actuators : ActuatorParams, optional
        Rated speeds (100 %) and ranges of fan and pump (default: the paper's).
    """

    name = "pi"

    def __init__(self, settings: PISettings | None = None,
                 actuators: ActuatorParams | None = None):
        s = self.settings = settings or PISettings()
        a = self.actuators = actuators or ActuatorParams()
        self.sample_time_s = s.sample_time_s
        fan_lim = _limits_pct(s.fan_min_pct, s.fan_max_pct, a.n_fan_min_rpm, a.n_fan_max_rpm,
                              a.n_fan_rated_rpm)
        pump_lim = _limits_pct(s.pump_min_pct, s.pump_max_pct, a.n_pump_min_rpm,
                               a.n_pump_max_rpm, a.n_pump_rated_rpm)
        self.fan = PILoop(s.fan_p, s.fan_i, *fan_lim, s.sample_time_s)
        self.pump = PILoop(s.pump_p, s.pump_i, *pump_lim, s.sample_time_s)
        self.reset()

    def reset(self) -> None:
        self.fan.reset()
        self.pump.reset()

    def step(self, meas: Measurement) -> Command:
        s, a = self.settings, self.actuators
        error_k = float(meas.x[STATE_INDEX["t_cl1_c"]]) - s.t_ref_c
        fan_pct = self.fan.update(error_k)
        pump_pct = self.pump.update(error_k)
        return Command(fan_pct * a.n_fan_rated_rpm / 100.0, pump_pct * a.n_pump_rated_rpm / 100.0)
