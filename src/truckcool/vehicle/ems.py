"""Rule-based energy management and the battery energy balance (paper 3.2, SPEC 3).

Rule (per fuel-cell system, the paper's "lower SoC -> more fuel-cell power")::

    P_fc(SoC) = P_fc,max * clip((SoC_zero - SoC) / (SoC_zero - SoC_full), 0, 1)

with P_fc,max = 80 kW, SoC_full = 0.70 (full power at or below) and SoC_zero = 0.95 (no power at
or above): the fuel cells run at full power until the battery is well charged, then a
proportional SoC controller settles where they cover the mean demand; they never charge the
battery beyond SoC_zero.

Battery: an ideal energy store over its usable window (300 kWh at 650 V, paper Table 1); SoC is
the fraction of the usable energy, ``dSoC/dt = -P_batt / E_usable`` with
``P_batt = P_drive,DC + P_aux,el - P_fc,total`` (discharge positive). Internal battery losses go to
the low-temperature circuit and are not modelled (they do not load the MT circuit). The initial
SoC (``VehicleParams.soc_initial``, 0.20) is the same for every cycle: a truck that starts its
day with a low battery, so the fuel cells start at full power (the paper's loads imply fuel
cells working hard through its cycles; see the report figures in the README).
"""

from __future__ import annotations

import numpy as np

from truckcool.vehicle.params import VehicleParams


def fc_power_per_unit_w(soc, vp: VehicleParams):
    """Net power the EMS asks of one fuel-cell system (W) at battery SoC (0..1).

    Parameters
    ----------
    soc : float or array_like
        Battery state of charge, 0..1.
    vp : VehicleParams
        The vehicle (paper Table 2).

    Returns
    -------
    float or numpy.ndarray
        Net power per fuel-cell system, W.
    """
    span = vp.soc_fc_zero - vp.soc_fc_full
    frac = np.clip((vp.soc_fc_zero - np.asarray(soc, float)) / span, 0.0, 1.0)
    return vp.p_fc_max_w * frac


def run_ems(p_dc_demand_w: np.ndarray, vp: VehicleParams, dt_s: float = 1.0,
            soc0: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Integrate the EMS and the battery over a demand series.

    Parameters
    ----------
    p_dc_demand_w : array
        Electrical power drawn from the DC link by the drives and the other consumers, W, per
        sample (negative while recuperating).
    vp : VehicleParams
        EMS thresholds, battery size, number of fuel cells, initial SoC.
    dt_s : float
        Sample length, s.
    soc0 : float, optional
        SoC at the first sample instead of ``vp.soc_initial`` (a forecast from mid-cycle).

    Returns
    -------
    soc : array
        Battery SoC at the start of each sample.
    p_fc_total_w : array
        Net power of all fuel-cell systems together over each sample, W.
    soc_end : float
        SoC after the last sample.
    """
    demand = np.asarray(p_dc_demand_w, float).tolist()
    n = len(demand)
    soc = np.empty(n)
    p_fc = np.empty(n)
    span = vp.soc_fc_zero - vp.soc_fc_full
    k = dt_s / vp.battery_usable_j
    s = vp.soc_initial if soc0 is None else float(soc0)
    for i in range(n):  # sequential: the rule feeds back on the SoC it changes
        frac = min(max((vp.soc_fc_zero - s) / span, 0.0), 1.0)
        pf = vp.n_fc * vp.p_fc_max_w * frac
        soc[i] = s
        p_fc[i] = pf
        s -= (demand[i] - pf) * k
    return soc, p_fc, s
