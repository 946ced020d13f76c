"""Typed, documented parameters of the vehicle, its drivetrain, battery and energy management.

Sources: paper Table 1 (vehicle specification), Table 2 (longitudinal model), section 3.2
(gearbox and shift logic, torque split), section 3.6 (heat sources) and SPEC sections 2-3.
Values marked "surrogate" are this project's choices where the paper withholds data; each is
documented next to its field.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from truckcool.params import ParamsBase, quantity

TABLE_2 = "paper Table 2"
TABLE_1 = "paper Table 1"


class VehicleParams(ParamsBase):
    """Longitudinal dynamics, gearbox, drive limits, battery and EMS of the SeLv truck."""

    # Longitudinal dynamics (paper Eqs. 6-12, Table 2)
    m_veh_kg: float = quantity(11000.0, "kg", TABLE_2, "Vehicle (tractor + trailer) mass.", gt=0)
    m_payload_kg: float = quantity(30000.0, "kg", TABLE_2, "Payload.", ge=0)
    r_dyn_m: float = quantity(0.4923, "m", TABLE_2, "Dynamic tyre radius.", gt=0)
    c_w: float = quantity(0.583, "-", TABLE_2, "Aerodynamic drag coefficient.", gt=0)
    a_front_m2: float = quantity(9.9441, "m2", TABLE_2, "Frontal area.", gt=0)
    f_roll: float = quantity(0.0059, "-", TABLE_2, "Rolling resistance coefficient.", ge=0)
    e_i: float = quantity(1.1, "-", TABLE_2,
                          "Rotational mass factor; F_acc = (e_i m_veh + m_payload) a (as printed).",
                          ge=1)
    rho_air_kg_m3: float = quantity(1.1839, "kg/m3", TABLE_2, "Air density.", gt=0)
    g_m_s2: float = quantity(9.81, "m/s2", TABLE_2, "Gravitational acceleration.", gt=0)
    eta_drivetrain: float = quantity(0.93, "-", "paper Eq. 14",
                                     "Constant drivetrain efficiency (gearbox and axle).", gt=0, le=1)
    # Gearbox (paper section 3.2, Fig. 3)
    i_gear_1: float = quantity(22.16, "-", "paper 3.2", "Total ratio in 1st gear.", gt=0)
    i_gear_2: float = quantity(7.41, "-", "paper 3.2", "Total ratio in 2nd gear.", gt=0)
    i_gear_3: float = quantity(2.467, "-", "paper 3.2", "Total ratio in 3rd gear (direct drive).",
                               gt=0)
    v_up_12_kmh: float = quantity(20.0, "km/h", "paper 3.2", "Upshift 1->2 above this speed.", gt=0)
    v_up_23_kmh: float = quantity(50.0, "km/h", "paper 3.2", "Upshift 2->3 above this speed.", gt=0)
    v_down_32_kmh: float = quantity(45.0, "km/h", "paper 3.2", "Downshift 3->2 below this speed.",
                                    gt=0)
    v_down_21_kmh: float = quantity(15.0, "km/h", "paper 3.2", "Downshift 2->1 below this speed.",
                                    gt=0)
    # Drive power (Table 1); the driver model limits acceleration with it
    p_wheel_peak_w: float = quantity(468e3, "W", TABLE_1,
                                     "Peak drivetrain power at the wheel (both motors).", gt=0)
    # Battery and EMS (Table 1, section 3.2; rule and numbers are surrogates, SPEC 3)
    battery_usable_j: float = quantity(300.0 * 3.6e6, "J", TABLE_1 + " (300 kWh usable)",
                                       "Usable battery energy; SoC 0..1 spans this window.", gt=0)
    battery_voltage_v: float = quantity(650.0, "V", TABLE_1, "Nominal battery (DC-link) voltage.",
                                        gt=0)
    soc_initial: float = quantity(0.20, "-", "surrogate (chosen, see ems.py)",
                                  "SoC at the start of every cycle (fraction of usable energy).",
                                  ge=0, le=1)
    soc_fc_full: float = quantity(0.70, "-", "surrogate (EMS rule, see ems.py)",
                                  "At or below this SoC both fuel cells deliver their maximum.",
                                  ge=0, le=1)
    soc_fc_zero: float = quantity(0.95, "-", "surrogate (EMS rule, see ems.py)",
                                  "At or above this SoC the fuel cells deliver no power.",
                                  ge=0, le=1)
    p_fc_max_w: float = quantity(80e3, "W", "paper 3.6 (80 kW considered per unit)",
                                 "Highest net power the EMS asks of one fuel-cell system.", gt=0)
    n_fc: int = Field(2, ge=1, description="Number of fuel-cell systems.",
                      json_schema_extra={"unit": "-", "source": TABLE_1})
    n_motors: int = Field(2, ge=1, le=2, description="Number of motors sharing the wheel torque.",
                          json_schema_extra={"unit": "-", "source": "paper 3.2"})
    p_aux_el_w: float = quantity(6000.0, "W", "surrogate (chosen, see ems.py)",
                                 "Other electrical consumers on the DC link (cabin A/C and battery "
                                 "chiller at hot ambient, air compressor, steering, 24 V net); "
                                 "they do not heat the MT circuit.", ge=0)

    @model_validator(mode="after")
    def _ems_thresholds(self) -> VehicleParams:
        # the EMS ramp divides by soc_fc_zero - soc_fc_full (ems.py)
        if not self.soc_fc_full < self.soc_fc_zero:
            raise ValueError(f"soc_fc_full ({self.soc_fc_full:g}) must be below soc_fc_zero "
                             f"({self.soc_fc_zero:g}): the EMS ramps the fuel-cell power "
                             "between them")
        return self

    def gear_ratios(self) -> tuple[float, float, float]:
        """Total ratios of gears 1, 2, 3."""
        return (self.i_gear_1, self.i_gear_2, self.i_gear_3)

    @property
    def m_total_kg(self) -> float:
        """Mass for rolling and grade resistance, kg."""
        return self.m_veh_kg + self.m_payload_kg

    @property
    def m_inertial_kg(self) -> float:
        """Mass for the acceleration resistance, (e_i m_veh + m_payload), kg (Eq. 9 as printed)."""
        return self.e_i * self.m_veh_kg + self.m_payload_kg
