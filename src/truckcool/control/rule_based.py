"""The rule-based benchmark controller of the paper's Table 10.

Pump: percent of 7000 rpm as a piecewise-linear function of T_cl1. Fan: a hysteresis switch
(on at 45 degC, off below 40 degC); while on, percent of 2570 rpm from its own ramp, floored at
20 %. Both act every second.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from truckcool.control.base import Command, Controller, Measurement
from truckcool.params import ParamsBase, quantity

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
    n_pump_rated_rpm: float = quantity(7000.0, "rpm", TABLE_10, "Pump speed at 100 %.", gt=0)
    n_fan_rated_rpm: float = quantity(2570.0, "rpm", TABLE_10, "Fan speed at 100 %.", gt=0)


class RuleBasedController(Controller):
    """Table 10's lookup-table controller with the fan hysteresis switch.

    Parameters
    ----------
    settings : RuleBasedSettings, optional
        Breakpoints, hysteresis thresholds and rated speeds (default: the paper's).
    """

    name = "rb"

    def __init__(self, settings: RuleBasedSettings | None = None):
        self.settings = settings or RuleBasedSettings()
        self.sample_time_s = self.settings.sample_time_s
        self.fan_on = False

    def reset(self) -> None:
        self.fan_on = False

    def step(self, meas: Measurement) -> Command:
        s = self.settings
        t_cl1 = float(meas.x[3])
        if not self.fan_on and t_cl1 >= s.fan_on_c:
            self.fan_on = True
        elif self.fan_on and t_cl1 < s.fan_off_c:
            self.fan_on = False
        pump_pct = np.interp(t_cl1, s.pump_breakpoints_c, s.pump_output_pct)
        fan_pct = 0.0
        if self.fan_on:
            fan_pct = max(s.fan_floor_pct, np.interp(t_cl1, s.fan_breakpoints_c, s.fan_output_pct))
        return Command(fan_pct * s.n_fan_rated_rpm / 100.0, pump_pct * s.n_pump_rated_rpm / 100.0)
