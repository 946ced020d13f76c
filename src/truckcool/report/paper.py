"""The paper's reference results (Tables 6, 7, 12, 14, 16), printed beside ours.

Values as printed in Energies 2026, 19(13), 3123. The printed energy reductions of Tables
12/14/16 are kept as printed. They agree with ``100 (e_base - e_NMPC) / e_base`` of the printed
e_CS values within the rounding of e_CS to five decimals, except one: Table 14, 30 degC, RB
prints 66.90 % where its e_CS values give 65.33 % (a slip in the paper; shown as printed).
"""

from __future__ import annotations

from dataclasses import dataclass

PAPER_CYCLE_NAMES = {"selv-like": "SeLv", "vecto-long-haul": "VECTO Long Haul",
                     "vecto-urban-delivery": "VECTO Urban Delivery"}
"""Our cycle name -> the paper's; ``selv-like`` is the synthetic stand-in for SeLv."""

PAPER_ENERGY_TABLE = {"selv-like": "Table 12", "vecto-long-haul": "Table 14",
                      "vecto-urban-delivery": "Table 16"}
PAPER_COMPONENT_TABLE = {"selv-like": "Table 13", "vecto-long-haul": "Table 15",
                         "vecto-urban-delivery": "Table 17"}


@dataclass(frozen=True)
class EnergyRow:
    """One row of Tables 12/14/16: e_CS (kWh/km), printed NMPC reduction (%), T_cl1 (degC)."""

    e_cs_kwh_per_km: float
    reduction_pct: float | None
    t_cl1_mean_c: float
    t_cl1_max_c: float


def _rows(values: dict[tuple[float, str], tuple[float, ...]]):
    return {k: EnergyRow(v[0], None, v[1], v[2]) if len(v) == 3 else EnergyRow(*v)
            for k, v in values.items()}


ENERGY_TABLES: dict[str, dict[tuple[float, str], EnergyRow]] = {
    "selv-like": _rows({  # Table 12
        (30.0, "nmpc"): (0.00931, 47.68, 49.85), (30.0, "pi"): (0.01083, 14.02, 47.78, 49.48),
        (30.0, "rb"): (0.01685, 44.75, 44.88, 50.00), (35.0, "nmpc"): (0.02174, 49.15, 54.04),
        (35.0, "pi"): (0.02519, 13.69, 48.85, 54.01), (35.0, "rb"): (0.02736, 20.56, 48.13, 54.48),
        (40.0, "nmpc"): (0.03234, 52.42, 58.97), (40.0, "pi"): (0.03640, 11.14, 52.16, 58.98),
        (40.0, "rb"): (0.03532, 8.43, 52.34, 59.44)}),
    "vecto-long-haul": _rows({  # Table 14
        (30.0, "nmpc"): (0.00293, 45.76, 47.83), (30.0, "pi"): (0.00302, 3.15, 46.03, 48.01),
        (30.0, "rb"): (0.00845, 66.90, 42.76, 45.83), (35.0, "nmpc"): (0.01209, 48.04, 49.60),
        (35.0, "pi"): (0.01727, 30.03, 47.47, 48.91), (35.0, "rb"): (0.01726, 29.98, 46.44, 49.04),
        (40.0, "nmpc"): (0.02132, 51.08, 53.47), (40.0, "pi"): (0.02390, 10.82, 50.86, 53.38),
        (40.0, "rb"): (0.02455, 13.15, 50.65, 53.43)}),
    "vecto-urban-delivery": _rows({  # Table 16
        (30.0, "nmpc"): (0.00194, 46.78, 48.72), (30.0, "pi"): (0.00196, 1.14, 46.84, 48.01),
        (30.0, "rb"): (0.00724, 73.25, 42.30, 44.52), (35.0, "nmpc"): (0.00515, 47.50, 48.78),
        (35.0, "pi"): (0.00852, 39.57, 47.46, 48.10), (35.0, "rb"): (0.01233, 58.25, 45.23, 47.45),
        (40.0, "nmpc"): (0.01702, 49.32, 51.18), (40.0, "pi"): (0.02289, 25.63, 48.81, 50.97),
        (40.0, "rb"): (0.02259, 24.65, 48.91, 51.39)}),
}
"""Tables 12 (SeLv), 14 (Long Haul), 16 (Urban Delivery), keyed by (ambient degC, controller)."""


@dataclass(frozen=True)
class HorizonRow:
    """One row of Table 6: MATLAB wall-clock time of the full SeLv run and E_CS."""

    t_wc_s: float
    e_cs_kwh: float


HORIZON_TABLE = {"T1": HorizonRow(327, 18.53), "T2": HorizonRow(665, 18.80),
                 "T3": HorizonRow(219, 17.80), "T4": HorizonRow(3376, 19.63),
                 "T5": HorizonRow(362, 18.11)}
"""Table 6 (SeLv, 40 degC; i7-11800H, MATLAB/Simulink)."""


@dataclass(frozen=True)
class WeightRow:
    """One row of Table 7 (SeLv, 40 degC)."""

    t_cl1_mean_c: float
    t_cl1_max_c: float
    e_cs_kwh: float
    e_cs_kwh_per_km: float


WEIGHT_TABLE = {
    (10.0, 0.02): WeightRow(53.75, 59.12, 11.86, 0.02156),
    (50.0, 0.02): WeightRow(52.42, 58.98, 17.80, 0.03236),
    (200.0, 0.02): WeightRow(52.37, 58.99, 19.53, 0.03551),
    (50.0, 0.005): WeightRow(52.36, 58.99, 19.29, 0.03551),
    (50.0, 0.08): WeightRow(53.43, 59.03, 13.71, 0.02394),
    (10.0, 0.08): WeightRow(56.14, 61.80, 5.12, 0.00931),
    (200.0, 0.005): WeightRow(52.33, 58.97, 19.93, 0.03635),
}
"""Table 7, keyed by (K1, K2); (10, 0.08) violates T_cl1,max <= 60 degC."""

WEIGHT_BASELINES_KWH_PER_KM = {"pi": 0.03640, "rb": 0.03532}
"""Section 3.12: the PI and RB baselines the weight study is compared against."""


def reduction_pct(e_base: float, e_nmpc: float) -> float:
    """Energy reduction of NMPC against a baseline, % (paper Tables 12, 14, 16).

    Parameters
    ----------
    e_base, e_nmpc : float
        Energies (or specific energies) of the baseline and of the NMPC, same unit.

    Returns
    -------
    float
        ``100 (e_base - e_nmpc) / e_base``, %.
    """
    return 100.0 * (e_base - e_nmpc) / e_base


@dataclass(frozen=True)
class ValidationRow:
    """One signal of Table 5: R^2 and NRMSE (%) of the identified model on validation data."""

    r2: float
    nrmse_pct: float


VALIDATION_TABLE = {"t_cl1": ValidationRow(0.91, 6.19), "t_m": ValidationRow(0.93, 5.75),
                    "t_oil": ValidationRow(0.93, 6.03)}
"""Table 5 (SPEC 5): validation metrics per signal of the identification's campaign."""
