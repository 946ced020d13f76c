"""The paper's cost (Eq. 35), written once: the NMPC's objective and every run's ``j_*`` metrics.

Stage ``i`` at time ``t_i = i T_s``: ``K1 max(T_cl1(t_i) - T_ref, 0)^2 + K2 E_i`` with ``E_i``
the actuators' electrical energy over ``[t_i, t_i + T_s)`` (J; ``T_s (P_pump + P_fan)`` for a
command held over the interval, as the NMPC plans it). The same function builds the NMPC's
CasADi expressions (``fmax=casadi.fmax``) and scores a finished run of any controller on numpy
arrays (:func:`closed_loop_cost`), so "J" means the same thing for RB, PI, NMPC and the
optimum: the temperature term from the states at the 10 s samples, the energy term from the
energy actually used in each interval (exact for a 1 s controller too).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def temperature_term(t_cl1_c, k1: Any, t_ref_c: Any, fmax=np.maximum):
    """``K1 max(T_cl1 - T_ref, 0)^2`` (1/K^2 x K^2): the violation penalty of one stage."""
    excess_k = fmax(t_cl1_c - t_ref_c, 0.0)
    return k1 * excess_k**2


def energy_term(energy_j, k2: Any):
    """``K2 E`` (1/J x J): the energy penalty of one stage."""
    return k2 * energy_j


def stage_cost(t_cl1_c, energy_j, k1: Any, k2: Any, t_ref_c: Any, fmax=np.maximum):
    """One stage of Eq. 35: :func:`temperature_term` + :func:`energy_term`."""
    return temperature_term(t_cl1_c, k1, t_ref_c, fmax) + energy_term(energy_j, k2)


def closed_loop_cost(t_s: np.ndarray, t_cl1_c: np.ndarray, power_w: np.ndarray, *, k1: float,
                     k2: float, t_ref_c: float, ts_s: float) -> dict[str, float]:
    """Eq. 35 summed over a finished 1 Hz run: ``j_total``, ``j_temp``, ``j_energy``.

    Parameters
    ----------
    t_s, t_cl1_c : numpy.ndarray, shape (N,)
        Sample times (1 s apart, from 0) and the coolant temperature, degC.
    power_w : numpy.ndarray, shape (N,)
        Fan plus pump power over the second starting at each sample, W.
    k1, k2, t_ref_c, ts_s
        The weights, the reference and the stage length of the cost (the run's ``[nmpc]``).

    Returns
    -------
    dict
        Stages at ``t = 0, T_s, 2 T_s, ...`` that start within the run; the last stage's
        energy covers the seconds left.
    """
    step = int(round(ts_s))
    n_int = len(t_s) - 1
    starts = np.arange(0, n_int, step)
    energy_per_s = power_w[:n_int]
    cum = np.concatenate([[0.0], np.cumsum(energy_per_s)])
    ends = np.minimum(starts + step, n_int)
    energy_j = cum[ends] - cum[starts]
    j_temp = float(np.sum(temperature_term(t_cl1_c[starts], k1, t_ref_c)))
    j_energy = float(np.sum(energy_term(energy_j, k2)))
    return {"j_total": j_temp + j_energy, "j_temp": j_temp, "j_energy": j_energy}
