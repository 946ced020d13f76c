"""Savings at equal temperature: energy-temperature fronts of every controller family.

The paper-style saving compares controllers at their own settings, so a controller that runs
the coolant hotter "saves" energy by being hotter. Here each family sweeps the knob that trades
energy for temperature and the saving is read off the fronts at equal temperature penalty:

* PI: its setpoint ``pi.t_ref_c``;
* RB: every temperature threshold shifted by the same amount (``rule_based.*``);
* NMPC and the whole-cycle optimum: the ratio K1/K2 (``nmpc.k1``, K2 held).

The penalty is the K1 term of Eq. 35 at the reference weight (the paper's K1 = 50, whatever a
run's own K1), ``K1_ref sum max(T_cl1 - T_ref, 0)^2`` over the 10 s samples, and the seconds
above ``T_ref``; the energy is E_CS. A family's front is its non-dominated points joined
linearly; "energy at penalty P" interpolates it and is undefined outside the points' range.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from truckcool.control.nmpc.config import NMPCConfig
from truckcool.control.rule_based import RuleBasedSettings
from truckcool.studies.inputs import check_cycle
from truckcool.studies.scenario import Scenario

PI_SETPOINTS_C = (44.0, 46.0, 47.0, 48.0, 49.0, 50.0)
RB_SHIFTS_K = (-4.0, 0.0, 4.0, 8.0, 12.0)
K1_VALUES = (5.0, 15.0, 50.0, 200.0, 1000.0)
"""The sweeps; the paper's settings (48 degC, no shift, K1 = 50) are in each."""

K1_REF = NMPCConfig().k1
"""Reference weight of the temperature penalty (the paper's K1)."""

FAMILIES = ("nmpc", "optimum", "pi", "rb")


def rb_shift_params(shift_k: float) -> dict[str, tuple[float, ...] | float]:
    """``rule_based.*`` overrides moving every temperature threshold by ``shift_k``.

    Parameters
    ----------
    shift_k : float
        Shift of every breakpoint and switch temperature, K.

    Returns
    -------
    dict
        ``section.key`` overrides of the run configuration.
    """
    rb = RuleBasedSettings()
    return {"rule_based.pump_breakpoints_c": tuple(v + shift_k for v in rb.pump_breakpoints_c),
            "rule_based.fan_breakpoints_c": tuple(v + shift_k for v in rb.fan_breakpoints_c),
            "rule_based.fan_on_c": rb.fan_on_c + shift_k,
            "rule_based.fan_off_c": rb.fan_off_c + shift_k}


def pareto_scenarios(cycle: str, ambient_c: float, *, families: Sequence[str] = FAMILIES,
                     duration_s: float | None = None) -> list[Scenario]:
    """One run per knob value of each family (labels say the knob).

    Parameters
    ----------
    cycle : str
        Cycle name.
    ambient_c : float
        Ambient temperature, degC.
    families : sequence of str
        Controller families to sweep (PI setpoint, RB shift, NMPC and optimum K1/K2).
    duration_s : float, optional
        Truncate the cycle to its first seconds.

    Returns
    -------
    list of Scenario
    """
    cycle = check_cycle(cycle)
    runs = []
    for fam in families:
        if fam == "pi":
            runs += [Scenario.make(cycle, ambient_c, "pi", params={"pi.t_ref_c": v},
                                   duration_s=duration_s, label=f"PI setpoint {v:g} degC")
                     for v in PI_SETPOINTS_C]
        elif fam == "rb":
            runs += [Scenario.make(cycle, ambient_c, "rb", params=rb_shift_params(v),
                                   duration_s=duration_s, label=f"RB shift {v:+g} K")
                     for v in RB_SHIFTS_K]
        elif fam in ("nmpc", "optimum"):
            runs += [Scenario.make(cycle, ambient_c, fam, nmpc={"k1": v},
                                   duration_s=duration_s, label=f"{fam} K1 {v:g}")
                     for v in K1_VALUES]
        else:
            raise ValueError(f"unknown family {fam!r}")
    return runs


def _is_paper_setting(row: dict) -> bool:
    ctrl = row["controller"]
    if ctrl == "pi":
        return float(row.get("param_pi.t_ref_c", 48.0)) == 48.0
    if ctrl == "rb":
        return float(row.get("param_rule_based.fan_on_c", 45.0)) == RuleBasedSettings().fan_on_c
    return float(row.get("nmpc_k1", K1_REF)) == K1_REF


def front_points(df: pd.DataFrame) -> pd.DataFrame:
    """Per finished run: family, knob label, E_CS (kWh), penalty at K1_ref, seconds above T_ref,
    whether it is the paper's setting.

    Parameters
    ----------
    df : pandas.DataFrame
        The Pareto study's results frame.

    Returns
    -------
    pandas.DataFrame
        Columns ``family``, ``label``, ``energy_kwh``, ``penalty``, ``above_ref_s``,
        ``paper_setting``.
    """
    rows = []
    for r in df[df["status"] == "ok"].to_dict("records"):
        k1_run = float(r.get("nmpc_k1", K1_REF)) if r["controller"] in ("nmpc", "optimum") \
            else K1_REF
        k1_run = K1_REF if np.isnan(k1_run) else k1_run
        penalty = float(r["j_temp"]) / k1_run * K1_REF if k1_run > 0 else float("nan")
        rows.append({"family": r["controller"], "label": r["label"],
                     "energy_kwh": float(r["energy_kwh"]), "penalty": penalty,
                     "above_ref_s": float(r["t_cl1_above_ref_s"]),
                     "paper_setting": _is_paper_setting(r)})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class Front:
    """A family's non-dominated (penalty, energy) points, penalty increasing."""

    penalty: np.ndarray
    energy_kwh: np.ndarray

    @classmethod
    def of(cls, points: pd.DataFrame, axis: str = "penalty") -> Front:
        """The non-dominated points of ``points`` (columns ``axis`` and ``energy_kwh``).

        Parameters
        ----------
        points : pandas.DataFrame
            One row per run of a family.
        axis : str
            The temperature-penalty column (``penalty``: the K1 term; or seconds above 48 degC).

        Returns
        -------
        Front
            Penalty increasing, energy strictly decreasing.
        """
        pts = points.sort_values([axis, "energy_kwh"])
        keep, best = [], np.inf
        for pen, e in zip(pts[axis], pts["energy_kwh"], strict=True):
            if e < best - 1e-12:
                keep.append((pen, e))
                best = e
        arr = np.array(keep, float).reshape(-1, 2)
        return cls(arr[:, 0], arr[:, 1])

    def energy_at(self, penalty: float) -> float:
        """E_CS on the front at ``penalty`` (NaN outside the points' penalty range)."""
        if self.penalty.size == 0 or not (self.penalty[0] - 1e-9 <= penalty
                                          <= self.penalty[-1] + 1e-9):
            return float("nan")  # the sweep did not reach it: no claim
        return float(np.interp(penalty, self.penalty, self.energy_kwh))


def savings(points: pd.DataFrame, axis: str = "penalty") -> pd.DataFrame:
    """The NMPC's (and the optimum's) saving against PI and RB, paper-style and at equal
    penalty (on ``axis``: ``penalty`` or ``above_ref_s``), at the paper's settings.

    Parameters
    ----------
    points : pandas.DataFrame
        :func:`front_points` of the study.
    axis : str
        The penalty axis.

    Returns
    -------
    pandas.DataFrame
        One row per (controller, baseline): the paper-style and the equal-penalty saving, %.
    """
    rows = []
    for who in ("nmpc", "optimum"):
        mine = points[(points["family"] == who) & points["paper_setting"]]
        if mine.empty:
            continue
        me = mine.iloc[0]
        for base in ("pi", "rb"):
            fam = points[points["family"] == base]
            paper_pt = fam[fam["paper_setting"]]
            if fam.empty:
                continue
            e_paper = float(paper_pt["energy_kwh"].iloc[0]) if not paper_pt.empty else np.nan
            e_equal = Front.of(fam, axis).energy_at(float(me[axis]))
            rows.append({"controller": who, "baseline": base, "energy_kwh": me["energy_kwh"],
                         axis: me[axis],
                         "saving_paper_pct": 100 * (e_paper - me["energy_kwh"]) / e_paper,
                         "baseline_energy_at_equal_kwh": e_equal,
                         "saving_equal_pct": 100 * (e_equal - me["energy_kwh"]) / e_equal})
    return pd.DataFrame(rows)


GAP_CONFIGS: tuple[tuple[int, int, int], ...] = (
    (12, 6, 2), (24, 6, 2), (36, 6, 2), (36, 12, 2),
    (24, 6, 1), (36, 6, 1), (48, 6, 1), (72, 6, 1))
"""(prediction horizon, control horizon, prediction substeps) of the gap study at T_s = 10 s;
(12, 6, 2) is the paper's configuration with truckcool's default substeps. One 10 s
Rosenbrock step per sample halves the cost of a step of the horizon."""


def gap_scenarios(cycles: Sequence[str], ambient_c: float, *,
                  configs: Sequence[tuple[int, int, int]] = GAP_CONFIGS,
                  duration_s: float | None = None) -> list[Scenario]:
    """The NMPC at each (p, c) and the whole-cycle optimum, per cycle: the NMPC's gap to
    the optimum against its compute (the cost J is on the same 10 s grid for all).

    Parameters
    ----------
    cycles : sequence of str
        Cycle names.
    ambient_c : float
        Ambient temperature, degC.
    configs : sequence of (int, int, int)
        (prediction horizon, control horizon, substeps) per NMPC configuration.
    duration_s : float, optional
        Truncate every cycle to its first seconds.

    Returns
    -------
    list of Scenario
    """
    runs = []
    for cycle in cycles:
        cycle = check_cycle(cycle)
        default_sub = NMPCConfig().prediction_substeps
        runs += [Scenario.make(cycle, ambient_c, "nmpc", duration_s=duration_s,
                               nmpc={"prediction_horizon": p, "control_horizon": c,
                                     # the default left out: a scenario's id stays the same
                                     **({} if sub == default_sub else
                                        {"prediction_substeps": sub})},
                               label=f"p{p} c{c} sub{sub}") for p, c, sub in configs]
        runs.append(Scenario.make(cycle, ambient_c, "optimum", duration_s=duration_s,
                                  label="optimum"))
    return runs


def gap_frame(df: pd.DataFrame) -> pd.DataFrame:
    """Per NMPC configuration and cycle: J, gap to that cycle's optimum (%), p50 solve (ms).

    Parameters
    ----------
    df : pandas.DataFrame
        The gap study's results frame.

    Returns
    -------
    pandas.DataFrame
        One row per NMPC run: ``config``, ``cycle``, ``j_total``, the gap and the p50 solve
        time.
    """
    ok = df[df["status"] == "ok"]
    rows = []
    for r in ok[ok["controller"] == "nmpc"].to_dict("records"):
        opt = ok[(ok["controller"] == "optimum") & (ok["cycle"] == r["cycle"])
                 & (ok["ambient_c"] == r["ambient_c"])]
        j_opt = float(opt["j_total"].iloc[0]) if not opt.empty else float("nan")
        rows.append({"config": r["label"], "cycle": r["cycle"], "j_total": r["j_total"],
                     "j_optimum": j_opt, "gap_pct": 100 * (r["j_total"] - j_opt) / j_opt,
                     "solve_ms_p50": r.get("nmpc_solve_ms_p50")})
    return pd.DataFrame(rows)
