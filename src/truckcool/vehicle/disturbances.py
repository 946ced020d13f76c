"""From a driving cycle and an ambient temperature to the 1 Hz disturbances of the MT circuit.

d(t) = [Q_loss_M (W per motor), Q_loss_aux (W), v_veh (km/h), mdot_oil (kg/s), T_amb (degC)],
with everything that produced them: drive trace, gear, motor operating point, brake, EMS, SoC.
Pipeline: driver model -> backward longitudinal model -> loss maps -> EMS and battery.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from truckcool.actuators import oil_mass_flow_kg_s
from truckcool.cycles import Cycle, load_cycle
from truckcool.cycles.weather import AmbientProfile
from truckcool.errors import InputError
from truckcool.vehicle.driver import drive
from truckcool.vehicle.ems import run_ems
from truckcool.vehicle.longitudinal import gear_sequence, motor_operation, road_forces_n
from truckcool.vehicle.maps import (
    FcAuxHeat,
    LossMap,
    TorqueLimits,
    load_fc_aux_heat,
    load_inverter_loss_map,
    load_motor_loss_map,
    load_torque_limits,
)
from truckcool.vehicle.params import VehicleParams

COLUMNS = ("t_s", "s_m", "v_kmh", "a_m_s2", "grade_pct", "gear", "n_m_rpm", "m_m_nm",
           "p_brake_mech_w", "p_fc_w", "soc", "q_loss_m_w", "q_loss_inv_w", "q_loss_fc_aux_w",
           "q_loss_aux_w", "mdot_oil_kg_s", "t_amb_c")
"""Columns of the disturbance frame :func:`build_disturbances` returns, units in the names."""


@dataclass(frozen=True)
class ComponentData:
    """The component data files in use (defaults: the shipped surrogates)."""

    motor_loss: LossMap
    inverter_loss: LossMap
    torque_limits: TorqueLimits
    fc_aux_heat: FcAuxHeat

    @classmethod
    def load(cls, motor_loss: str | Path | None = None, inverter_loss: str | Path | None = None,
             torque_limits: str | Path | None = None, fc_aux_heat: str | Path | None = None
             ) -> ComponentData:
        """Load (and validate) the files given, the shipped surrogates for the others."""
        return cls(load_motor_loss_map(motor_loss), load_inverter_loss_map(inverter_loss),
                   load_torque_limits(torque_limits), load_fc_aux_heat(fc_aux_heat))


def build_disturbances(cycle: str | Cycle, ambient_c: float | None, *, cycles_dir=None,
                       vehicle_params: VehicleParams | None = None,
                       components: ComponentData | None = None,
                       weather: AmbientProfile | None = None,
                       duration_s: float | None = None) -> pd.DataFrame:
    """The 1 Hz disturbances (and their causes) of a cycle at an ambient temperature.

    Parameters
    ----------
    cycle : str or Cycle
        A cycle name (:data:`truckcool.cycles.CYCLE_NAMES`), a cycle file path, or a Cycle.
    ambient_c : float or None
        Constant ambient temperature, degC; ignored when the ambient varies (``weather`` or
        the cycle's own ``t_amb_c`` column), then None is allowed.
    cycles_dir : path, optional
        Folder of the VECTO files (else ``$TRUCKCOOL_CYCLES_DIR``).
    vehicle_params : VehicleParams, optional
        Vehicle, drivetrain, battery and EMS parameters (default: paper Tables 1-2 and the
        documented EMS surrogate).
    components : ComponentData, optional
        Loss maps, torque limits and fuel-cell auxiliary heat curve (default: shipped files).
    weather : AmbientProfile, optional
        Ambient over time or distance (:func:`truckcool.cycles.weather.read_weather`),
        interpolated onto the samples; a cycle with its own ``t_amb_c`` column is refused with
        it (which one would be meant?).
    duration_s : float, optional
        Only the first seconds will be simulated: a varying ambient must cover those only
        (the frame itself is not cut).

    Returns
    -------
    pandas.DataFrame
        Index 0..N-1 at 1 Hz, columns :data:`COLUMNS` (``q_loss_m_w`` and ``m_m_nm`` per motor,
        ``q_loss_inv_w`` both inverters, ``q_loss_fc_aux_w`` both fuel cells, ``q_loss_aux_w``
        their sum, ``p_fc_w`` all fuel cells, ``mdot_oil_kg_s`` one motor's oil pump);
        ``attrs``: ``cycle``, ``distance_km``, ``ambient_c`` and ``energy_kwh`` (the energy
        balance, see :func:`energy_balance_kwh`); ``ambient_c`` is the mean ambient and
        ``ambient_source`` the file of a varying one.
    """
    vp = vehicle_params or VehicleParams()
    comp = components or ComponentData.load()
    cyc = cycle if isinstance(cycle, Cycle) else load_cycle(cycle, cycles_dir)
    trace = drive(cyc, vp, torque_limits=comp.torque_limits)
    own = cyc.ambient_profile()
    if own is not None and weather is not None:
        raise InputError(f"the cycle has its own t_amb_c column and a weather file "
                         f"{weather.source} is given: drop one", path=cyc.source or cyc.name)
    profile = weather or own
    if profile is not None:
        used = None if duration_s is None else int(np.searchsorted(trace.t_s, duration_s,
                                                                      side="right"))
        t_amb = profile.at(trace.t_s, trace.s_m, used)
    elif ambient_c is None:
        raise InputError("no ambient temperature: give --ambient, a weather file or a cycle "
                         "with a t_amb_c column", path=cyc.source or cyc.name)
    else:
        t_amb = np.full(len(trace), float(ambient_c))
    loads = drivetrain_loads(trace.v_m_s, trace.a_m_s2, trace.grade_pct, vp, comp)
    op, forces = loads.pop("operation"), loads.pop("forces")
    df = pd.DataFrame({
        "t_s": trace.t_s, "s_m": trace.s_m, "v_kmh": trace.v_kmh, "a_m_s2": trace.a_m_s2,
        "grade_pct": trace.grade_pct, **{k: loads[k] for k in COLUMNS if k in loads},
        "t_amb_c": t_amb,
    })[list(COLUMNS)]
    soc_end, p_mech = loads["soc_end"], loads["p_mech_w"]
    df.attrs["cycle"] = cyc.name
    df.attrs["distance_km"] = trace.distance_km
    df.attrs["ambient_c"] = float(np.mean(t_amb))
    if profile is not None:
        df.attrs["ambient_source"] = profile.source
    df.attrs["soc_end"] = soc_end
    df.attrs["energy_kwh"] = energy_balance_kwh(df, forces, op, p_mech, vp, soc_end)
    return df


def drivetrain_loads(v_m_s, a_m_s2, grade_pct, vp: VehicleParams, comp: ComponentData, *,
                     gear0: int = 1, soc0: float | None = None) -> dict:
    """The heat loads of a drive: backward longitudinal model -> loss maps -> EMS and battery.

    The one chain behind :func:`build_disturbances` and the route forecast
    (:mod:`truckcool.forecast.route`), which runs it on a forecast speed from mid-cycle.

    Parameters
    ----------
    v_m_s, a_m_s2, grade_pct : array_like, shape (N,)
        Speed, acceleration over each second and road grade at 1 Hz.
    vp : VehicleParams
    comp : ComponentData
    gear0 : int
        Gear engaged before the first sample (the shift logic has hysteresis).
    soc0 : float, optional
        Battery SoC at the first sample (default ``vp.soc_initial``).

    Returns
    -------
    dict
        Arrays ``gear``, ``n_m_rpm``, ``m_m_nm``, ``p_brake_mech_w``, ``p_fc_w``, ``soc``,
        ``q_loss_m_w`` (per motor), ``q_loss_inv_w`` (both), ``q_loss_fc_aux_w``,
        ``q_loss_aux_w``, ``mdot_oil_kg_s``, ``p_mech_w`` (per motor); ``soc_end``; and the
        ``operation`` and ``forces`` they came from.
    """
    v = np.asarray(v_m_s, float)
    forces = road_forces_n(v, np.asarray(a_m_s2, float), np.asarray(grade_pct, float), vp)
    gear = gear_sequence(v * 3.6, vp, gear0)
    op = motor_operation(v, forces["f_total_n"], vp, comp.torque_limits.m_max_nm,
                         comp.torque_limits.m_min_nm, gear=gear)
    q_m = comp.motor_loss(op.n_m_rpm, op.m_m_nm)
    q_inv = comp.inverter_loss(op.n_m_rpm, op.m_m_nm)
    p_mech = op.m_m_nm * op.n_m_rpm * np.pi / 30.0
    p_dc_drives = vp.n_motors * (p_mech + q_m + q_inv)
    soc, p_fc, soc_end = run_ems(p_dc_drives + vp.p_aux_el_w, vp, soc0=soc0)
    q_fc = vp.n_fc * comp.fc_aux_heat(p_fc / vp.n_fc)
    return {"gear": op.gear.astype(int), "n_m_rpm": op.n_m_rpm, "m_m_nm": op.m_m_nm,
            "p_brake_mech_w": op.p_brake_mech_w, "p_fc_w": p_fc, "soc": soc,
            "q_loss_m_w": q_m, "q_loss_inv_w": vp.n_motors * q_inv, "q_loss_fc_aux_w": q_fc,
            "q_loss_aux_w": vp.n_motors * q_inv + q_fc,
            "mdot_oil_kg_s": np.asarray(oil_mass_flow_kg_s(op.n_m_rpm), float),
            "p_mech_w": p_mech, "soc_end": soc_end, "operation": op, "forces": forces}


def energy_balance_kwh(df: pd.DataFrame, forces: dict, op, p_mech_w: np.ndarray,
                       vp: VehicleParams, soc_end: float) -> dict[str, float]:
    """Energy flows over the cycle, kWh (1 s samples; sums of power x 1 s).

    Sources: fuel cells and the battery's net discharge; sinks: other consumers, motor and
    inverter losses, drivetrain losses, mechanical brake, and the road (rolling, aero, grade,
    kinetic). ``dc_residual`` (DC-link balance) and ``wheel_residual`` (wheel balance, the
    traction shortfall where a time-based cycle asks for more than the drive can give) close to
    rounding; ``soc_residual`` compares the battery energy with the SoC change.

    Parameters
    ----------
    df : pandas.DataFrame
        The disturbance frame of the drive (1 Hz, :data:`COLUMNS`).
    forces : dict
        The road forces per second (:func:`truckcool.vehicle.longitudinal.road_forces_n`), N.
    op : MotorOperation
        The motors' operating points.
    p_mech_w : numpy.ndarray
        Mechanical power of the drive per second (the loads' ``p_mech_w``), W.
    vp : VehicleParams
        The vehicle.
    soc_end : float
        Battery SoC after the last sample.

    Returns
    -------
    dict
        ``{flow: energy, kWh}``, the residuals included.
    """
    k = 1.0 / 3.6e6
    n = vp.n_motors
    p_wheel_motors = np.where(p_mech_w >= 0, p_mech_w * vp.eta_drivetrain,
                              p_mech_w / vp.eta_drivetrain) * n
    e = {
        "fuel_cells": float(df["p_fc_w"].sum()) * k,
        "other_consumers": vp.p_aux_el_w * len(df) * k,
        "motor_losses": float(df["q_loss_m_w"].sum()) * n * k,
        "inverter_losses": float(df["q_loss_inv_w"].sum()) * k,
        "motor_shaft": float(p_mech_w.sum()) * n * k,
        "drivetrain_losses": float((p_mech_w * n - p_wheel_motors).sum()) * k,
        "mechanical_brake": float(df["p_brake_mech_w"].sum()) * k,
        "traction_shortfall": float(op.p_shortfall_w.sum()) * k,
        "road_work": float((forces["f_total_n"] * df["v_kmh"].to_numpy() / 3.6).sum()) * k,
    }
    e["battery_discharge"] = (e["other_consumers"] + e["motor_losses"] + e["inverter_losses"]
                              + e["motor_shaft"] - e["fuel_cells"])
    e["soc_residual"] = ((float(df["soc"].iloc[0]) - soc_end) * vp.battery_usable_j * k
                         - e["battery_discharge"])
    e["wheel_residual"] = (e["motor_shaft"] - e["drivetrain_losses"] - e["mechanical_brake"]
                           + e["traction_shortfall"] - e["road_work"])
    return e
