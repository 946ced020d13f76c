"""Effectiveness-NTU relations of the plate heat exchangers and the radiator.

Written on CasADi expressions so the same formulas serve the plant, the NMPC prediction and the
identification. Both are rewritten so they stay finite and smooth where the textbook forms are
0/0: the counterflow relation at Cr = 1, the crossflow relation at Cr = 0 (fan off, standstill).
Both use phi(z) = (1 - exp(-z)) / z, which is analytic through z = 0.
"""

from __future__ import annotations

import casadi as ca

_PHI_SERIES_BELOW = 1e-4


def phi(z):
    """(1 - exp(-z)) / z with phi(0) = 1, smooth and NaN-free in value and derivatives.

    Parameters
    ----------
    z : float or casadi.SX
        Argument, >= 0.

    Returns
    -------
    float or casadi.SX
        phi(z).
    """
    small = ca.fabs(z) < _PHI_SERIES_BELOW
    # The unused branch is evaluated too (and differentiated): give it a harmless argument.
    z_safe = ca.if_else(small, 1.0, z)
    return ca.if_else(small, 1 - z / 2 + z**2 / 6, (1 - ca.exp(-z_safe)) / z_safe)


def effectiveness_counterflow(ntu, cr):
    """Counterflow effectiveness, eps = (1 - e) / (1 - Cr e) with e = exp(-NTU (1 - Cr)).

    Rewritten as NTU phi(z) / (NTU phi(z) + exp(-z)), z = NTU (1 - Cr), which equals the
    textbook form for Cr < 1 and tends to its limit NTU / (1 + NTU) at Cr = 1.

    Parameters
    ----------
    ntu : float or casadi.SX
        Number of transfer units UA / C_min.
    cr : float or casadi.SX
        Capacity-rate ratio C_min / C_max, 0..1.

    Returns
    -------
    float or casadi.SX
        Effectiveness, 0..1.
    """
    z = ntu * (1 - cr)
    a = ntu * phi(z)
    return a / (a + ca.exp(-z))


def effectiveness_crossflow_unmixed(ntu, cr):
    """Crossflow, both fluids unmixed: eps = 1 - exp((1/Cr) NTU^0.22 (exp(-Cr NTU^0.78) - 1)).

    Rewritten as 1 - exp(-NTU phi(Cr NTU^0.78)), which tends to 1 - exp(-NTU) at Cr = 0.

    Parameters
    ----------
    ntu : float or casadi.SX
        Number of transfer units UA / C_min.
    cr : float or casadi.SX
        Capacity-rate ratio C_min / C_max, 0..1.

    Returns
    -------
    float or casadi.SX
        Effectiveness, 0..1.
    """
    return 1 - ca.exp(-ntu * phi(cr * ntu**0.78))


def capacity_rates(c_a, c_b):
    """(C_min, Cr) of two heat-capacity rates (W/K).

    Parameters
    ----------
    c_a, c_b : float or casadi.SX
        Heat-capacity rates mdot c_p of the two streams, W/K.

    Returns
    -------
    tuple
        (C_min in W/K, Cr = C_min / C_max).
    """
    c_min = ca.fmin(c_a, c_b)
    return c_min, c_min / ca.fmax(c_a, c_b)


def series_conductance(*conductances):
    """Overall conductance UA (W/K) of conductances in series: 1/UA = sum 1/G_i.

    Parameters
    ----------
    *conductances : float or casadi.SX
        Conductances G_i, W/K.

    Returns
    -------
    float or casadi.SX
        UA, W/K.
    """
    return 1 / sum(1 / g for g in conductances)
