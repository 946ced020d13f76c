"""Generator of the surrogate component data shipped in ``truckcool/data`` (SPEC section 3).

The paper keeps the motor and SiC inverter efficiency maps and the fuel-cell auxiliary heat map
under NDA. These surrogates are physically plausible stand-ins, written as CSV files that the
simulation reads (and that a user can replace with their own, same format):

* ``motor_torque_limits.csv``: per motor, constant torque up to the base speed then constant
  power; drive limit at the peak power (468 kW at the wheel / 0.93 / 2 = 251.6 kW), recuperation
  limit at the continuous power (375 kW / 0.93 / 2 = 201.6 kW); top speed 3500 rpm.
* ``motor_loss_map.csv``: per motor, copper ``k_cu M^2``, iron ``k_fe n^2`` (eddy currents dominate;
  hysteresis ~ n), friction ``k_fr n`` and windage ``k_w n^2``; peak efficiency about 96 %.
* ``inverter_loss_map.csv``: per inverter on the same (n, M) grid, conduction ``~ I^2`` and
  switching ``~ |I|`` with the phase current proportional to torque (and, above the base speed,
  to torque x speed: constant current at constant power), plus a small
  speed-proportional switching term; about 1-2 % of the electrical power at high load.
* ``fc_aux_heat.csv``: heat the auxiliaries of one fuel-cell system reject into the MT circuit
  (air-compressor motor and inverter, DC/DC converter), 0 W at 0 kW net rising to 7.6 kW at
  80 kW net (paper 3.6); mildly concave (exponent ``fc_heat_exponent`` = 0.7) because the converter and
  compressor-drive losses have a large share already at part load.

Regenerate with ``python -m truckcool.vehicle.surrogates [--out DIR]``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from truckcool.fileio import write_text
from truckcool.params import ParamsBase, quantity
from truckcool.vehicle.maps import (
    DATA_DIR,
    FC_AUX_HEAT_FILE,
    INVERTER_LOSS_FILE,
    MOTOR_LOSS_FILE,
    TORQUE_LIMITS_FILE,
)

SURROGATE = "surrogate (SPEC 3)"


class SurrogateParams(ParamsBase):
    """Coefficients of the surrogate motor, inverter and fuel-cell auxiliary models."""

    p_peak_w: float = quantity(251.6e3, "W", "SPEC 3 (468 kW / 0.93 / 2)",
                               "Peak mechanical power of one motor.", gt=0)
    p_cont_w: float = quantity(201.6e3, "W", "SPEC 3 (375 kW / 0.93 / 2)",
                               "Continuous mechanical power of one motor (recuperation limit).",
                               gt=0)
    n_base_rpm: float = quantity(1000.0, "rpm", SURROGATE,
                                 "Base speed: constant torque below, constant power above.", gt=0)
    n_max_rpm: float = quantity(3500.0, "rpm", "SPEC 3 (oil-pump reference speed, Eq. 23)",
                                "Top speed of the motor.", gt=0)
    k_cu_w_per_nm2: float = quantity(2.0e-3, "W/Nm^2", SURROGATE,
                                     "Copper loss coefficient, P_cu = k_cu M^2.", ge=0)
    k_fe_w: float = quantity(2000.0, "W", SURROGATE,
                             "Iron loss at 1000 rpm, P_fe = k_fe (n/1000)^fe_exponent.", ge=0)
    fe_exponent: float = quantity(2.0, "-", SURROGATE + " (n^1.5..2)",
                                  "Speed exponent of the iron loss (2: eddy currents dominate).",
                                  ge=1, le=2.5)
    k_fr_w: float = quantity(150.0, "W", SURROGATE,
                             "Bearing friction loss at 1000 rpm, linear in n.", ge=0)
    k_wind_w: float = quantity(40.0, "W", SURROGATE,
                               "Windage and oil-churning loss at 1000 rpm, ~ n^2.", ge=0)
    inv_k_sw_w_per_nm: float = quantity(1.0, "W/Nm", SURROGATE,
                                        "Inverter switching loss per Nm (current ~ torque).", ge=0)
    inv_k_cond_w_per_nm2: float = quantity(4.0e-4, "W/Nm^2", SURROGATE,
                                           "Inverter conduction loss coefficient, ~ I^2.", ge=0)
    inv_k_speed_w: float = quantity(60.0, "W", SURROGATE,
                                    "Inverter loss at 1000 rpm independent of torque (ripple, "
                                    "gate drive at higher fundamental frequency), ~ n.", ge=0)
    fc_heat_max_w: float = quantity(7600.0, "W", "paper 3.6",
                                    "Auxiliary heat of one fuel-cell system at p_fc_rated_w.", gt=0)
    p_fc_rated_w: float = quantity(80e3, "W", "paper 3.6",
                                   "Largest net power considered per fuel-cell system.", gt=0)
    fc_heat_exponent: float = quantity(0.7, "-", SURROGATE,
                                       "Shape of the fuel-cell auxiliary heat curve, "
                                       "Q = Q_max (P/P_max)^exponent (1 = linear).", gt=0, le=1)
    n_step_rpm: float = quantity(50.0, "rpm", SURROGATE, "Speed step of the map grid.", gt=0)
    m_step_nm: float = quantity(50.0, "Nm", SURROGATE, "Torque step of the map grid.", gt=0)


def torque_limits(n_rpm: np.ndarray, sp: SurrogateParams) -> tuple[np.ndarray, np.ndarray]:
    """Drive limit (>= 0) and recuperation limit (<= 0), Nm, of one motor.

    Parameters
    ----------
    n_rpm : numpy.ndarray
        Motor speeds, rpm.
    sp : SurrogateParams
        The surrogate's parameters.

    Returns
    -------
    tuple of numpy.ndarray
        (drive limit, recuperation limit), Nm.
    """
    omega_base = sp.n_base_rpm * math.pi / 30.0
    omega = np.maximum(np.asarray(n_rpm, float), 1e-9) * math.pi / 30.0
    m_max = np.minimum(sp.p_peak_w / omega_base, sp.p_peak_w / omega)
    m_min = -np.minimum(sp.p_cont_w / omega_base, sp.p_cont_w / omega)
    return m_max, m_min


def motor_loss_w(n_rpm, m_nm, sp: SurrogateParams) -> np.ndarray:
    """Loss of one motor (W) at speed n (rpm) and torque M (Nm), either sign of M.

    Parameters
    ----------
    n_rpm : float or array_like
        Motor speed, rpm.
    m_nm : float or array_like
        Motor torque, Nm (negative while recuperating).
    sp : SurrogateParams
        The surrogate's parameters.

    Returns
    -------
    numpy.ndarray
        Loss of one motor, W.
    """
    x = np.abs(np.asarray(n_rpm, float)) / 1000.0
    m = np.asarray(m_nm, float)
    return (sp.k_cu_w_per_nm2 * m**2 + sp.k_fe_w * x**sp.fe_exponent + sp.k_fr_w * x
            + sp.k_wind_w * x**2)


def inverter_loss_w(n_rpm, m_nm, sp: SurrogateParams) -> np.ndarray:
    """Loss of one SiC inverter (W) at the motor's operating point.

    Parameters
    ----------
    n_rpm : float or array_like
        Motor speed, rpm.
    m_nm : float or array_like
        Motor torque, Nm (negative while recuperating).
    sp : SurrogateParams
        The surrogate's parameters.

    Returns
    -------
    numpy.ndarray
        Loss of one SiC inverter, W.
    """
    n = np.abs(np.asarray(n_rpm, float))
    # phase current ~ torque below the base speed; above it (field weakening, voltage limit)
    # the current for a given torque rises with speed, so that it stays about constant at
    # constant power: an equivalent torque |M| max(1, n / n_base)
    m = np.abs(np.asarray(m_nm, float)) * np.maximum(1.0, n / sp.n_base_rpm)
    return (sp.inv_k_sw_w_per_nm * m + sp.inv_k_cond_w_per_nm2 * m**2
            + sp.inv_k_speed_w * n / 1000.0)


def fc_aux_heat_w(p_fc_w, sp: SurrogateParams) -> np.ndarray:
    """Auxiliary heat of one fuel-cell system (W) at net power P (W).

    Parameters
    ----------
    p_fc_w : float or array_like
        Net power of one fuel-cell system, W.
    sp : SurrogateParams
        The surrogate's parameters.

    Returns
    -------
    numpy.ndarray
        Auxiliary heat, W.
    """
    frac = np.clip(np.asarray(p_fc_w, float) / sp.p_fc_rated_w, 0.0, None)
    return sp.fc_heat_max_w * frac**sp.fc_heat_exponent


def grids(sp: SurrogateParams) -> tuple[np.ndarray, np.ndarray]:
    """Speed (rpm) and torque (Nm) axes of the maps; torque covers both limits.

    Parameters
    ----------
    sp : SurrogateParams
        The surrogate's parameters.

    Returns
    -------
    tuple of numpy.ndarray
        (speeds in rpm, torques in Nm).
    """
    n = np.arange(0.0, sp.n_max_rpm + 0.5 * sp.n_step_rpm, sp.n_step_rpm)
    m_top = math.ceil(sp.p_peak_w / (sp.n_base_rpm * math.pi / 30.0) / sp.m_step_nm) * sp.m_step_nm
    m = np.arange(-m_top, m_top + 0.5 * sp.m_step_nm, sp.m_step_nm)
    return n, m


def _write(path: Path, header: str, columns: list[np.ndarray], fmt: list[str],
           comment: str) -> None:
    lines = [f"# {c}" for c in comment.splitlines()] + [header]
    for row in zip(*columns, strict=True):
        lines.append(",".join(f.format(x) for f, x in zip(fmt, row, strict=True)))
    write_text(path, "\n".join(lines) + "\n")


def write_surrogates(out_dir: Path = DATA_DIR, sp: SurrogateParams | None = None) -> list[Path]:
    """Write the four surrogate CSV files into ``out_dir``; return their paths.

    Parameters
    ----------
    out_dir : pathlib.Path
        Folder to write into (default: the package's data folder).
    sp : SurrogateParams, optional
        The surrogate's parameters (default values).

    Returns
    -------
    list of pathlib.Path
        The written files.
    """
    sp = sp or SurrogateParams()
    out_dir.mkdir(parents=True, exist_ok=True)
    note = ("Surrogate generated by truckcool.vehicle.surrogates (python -m "
            "truckcool.vehicle.surrogates); SPEC section 3.")
    n, m = grids(sp)
    nn, mm = np.meshgrid(n, m, indexing="ij")
    paths = []
    for name, fun, what in ((MOTOR_LOSS_FILE, motor_loss_w, "loss of one motor"),
                            (INVERTER_LOSS_FILE, inverter_loss_w, "loss of one SiC inverter")):
        loss = fun(nn, mm, sp)
        p = out_dir / name
        _write(p, "n_m_rpm,m_m_nm,p_loss_w", [nn.ravel(), mm.ravel(), loss.ravel()],
               ["{:.1f}", "{:.1f}", "{:.3f}"], f"{note}\nRows: speed-major; p_loss_w = {what}.")
        paths.append(p)
    m_max, m_min = torque_limits(n, sp)
    p = out_dir / TORQUE_LIMITS_FILE
    _write(p, "n_m_rpm,m_max_nm,m_min_nm", [n, m_max, m_min], ["{:.1f}", "{:.3f}", "{:.3f}"],
           f"{note}\nDrive limit (peak power) and recuperation limit (continuous power), "
           "one motor.")
    paths.append(p)
    p_fc = np.arange(0.0, sp.p_fc_rated_w + 1.0, 2000.0)
    p = out_dir / FC_AUX_HEAT_FILE
    _write(p, "p_fc_net_w,q_aux_heat_w", [p_fc, fc_aux_heat_w(p_fc, sp)], ["{:.1f}", "{:.3f}"],
           f"{note}\nAuxiliary heat of one fuel-cell system into the MT circuit.")
    paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> None:
    """``python -m truckcool.vehicle.surrogates [--out DIR]``: regenerate the data files.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output folder")
    args = parser.parse_args(argv)
    for p in write_surrogates(args.out):
        print(p)


if __name__ == "__main__":
    main()
