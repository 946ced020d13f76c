"""The rule-based benchmark controller of the paper's Table 10.

Pump: percent of 7000 rpm as a piecewise-linear function of T_cl1. Fan: a hysteresis switch
(on at 45 degC, off below 40 degC); while on, percent of 2570 rpm from its own ramp, floored at
20 %. Both act every second. Percent refers to the rated speeds of the run's
:class:`~truckcool.params.ActuatorParams`, and every command lies within that object's ranges
(the one owner of the actuator limits).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator, model_validator

from truckcool.control.base import Command, Controller, Measurement
from truckcool.params import ActuatorParams, ParamsBase, quantity
from truckcool.thermal.circuit import STATE_INDEX

TABLE_10 = "paper Table 10"


class RuleBasedSettings(ParamsBase):
    """Breakpoints and ranges of the rule-based controller (paper Table 10)."""

    sample_time_s: float = quantity(1.0, "s", "paper 4.1", "Controller sample time.", gt=0)
    pump_breakpoints_c: tuple[float, ...] = Field((20.0, 30.0, 50.0, 70.0, 80.0),
                                                  description="T_cl1 breakpoints of the pump ramp, degC.")
    pump_output_pct: tuple[float, ...] = Field((20.0, 20.0, 80.0, 80.0, 80.0),
                                               description="Pump speed at the breakpoints, % of rated.")
    fan_breakpoints_c: tuple[float, ...] = Field((20.0, 40.0, 50.0, 80.0),
                                                 description="T_cl1 breakpoints of the fan ramp, degC.")
    fan_output_pct: tuple[float, ...] = Field((0.0, 20.0, 100.0, 100.0),
                                              description="Fan speed at the breakpoints while on, % of rated.")
    fan_floor_pct: float = quantity(20.0, "%", TABLE_10, "Least fan speed while the fan is on.", ge=0)
    fan_on_c: float = quantity(45.0, "degC", TABLE_10, "Fan switches on when T_cl1 reaches this.")
    fan_off_c: float = quantity(40.0, "degC", TABLE_10, "Fan switches off when T_cl1 falls below this.")

    @field_validator("pump_breakpoints_c", "pump_output_pct", "fan_breakpoints_c",
                     "fan_output_pct", mode="before")
    @classmethod
    def _as_tuple(cls, v):
        return tuple(v) if isinstance(v, list) else v  # TOML arrays arrive as lists

    @model_validator(mode="after")
    def _consistent(self) -> RuleBasedSettings:
        for name in ("pump", "fan"):
            bp = getattr(self, f"{name}_breakpoints_c")
            out = getattr(self, f"{name}_output_pct")
            if len(bp) < 2 or len(bp) != len(out):
                raise ValueError(f"{name}_breakpoints_c and {name}_output_pct need the same "
                                 f"number (>= 2) of entries, got {len(bp)} and {len(out)}")
            if any(b <= a for a, b in zip(bp, bp[1:], strict=False)):
                raise ValueError(f"{name}_breakpoints_c must increase strictly, got {list(bp)}")
            if any(not 0.0 <= v <= 100.0 for v in out):
                raise ValueError(f"{name}_output_pct must lie in 0..100 %, got {list(out)}")
        if not self.fan_off_c < self.fan_on_c:
            raise ValueError(f"fan_off_c ({self.fan_off_c:g}) must be below fan_on_c "
                             f"({self.fan_on_c:g}): the hysteresis band")
        return self


class RuleBasedController(Controller):
    """Table 10's lookup-table controller with the fan hysteresis switch.

    Parameters
    ----------
    settings : RuleBasedSettings, optional
        Breakpoints and hysteresis thresholds (default: the paper's).
    actuators : ActuatorParams, optional
        Rated speeds (100 %) and ranges of fan and pump (default: the paper's); commands are
        clipped to the ranges.
    """

    name = "rb"

    def __init__(self, settings: RuleBasedSettings | None = None,
                 actuators: ActuatorParams | None = None):
        self.settings = settings or RuleBasedSettings()
        self.actuators = actuators or ActuatorParams()
        self.sample_time_s = self.settings.sample_time_s
        self.fan_on = False

    def reset(self) -> None:
        self.fan_on = False

    def step(self, meas: Measurement) -> Command:
        s, act = self.settings, self.actuators
        t_cl1 = float(meas.x[STATE_INDEX["t_cl1_c"]])
        if not self.fan_on and t_cl1 >= s.fan_on_c:
            self.fan_on = True
        elif self.fan_on and t_cl1 < s.fan_off_c:
            self.fan_on = False
        pump_pct = np.interp(t_cl1, s.pump_breakpoints_c, s.pump_output_pct)
        fan_pct = 0.0
        if self.fan_on:
            fan_pct = max(s.fan_floor_pct, np.interp(t_cl1, s.fan_breakpoints_c, s.fan_output_pct))
        return Command(*act.clip_rpm(fan_pct * act.n_fan_rated_rpm / 100.0,
                                     pump_pct * act.n_pump_rated_rpm / 100.0))
