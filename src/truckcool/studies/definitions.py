"""The paper's studies as lists of scenarios: the comparison matrix, Table 6 and Table 7.

Sources: paper section 4 (cycles x ambients x controllers), Table 6 (sampling time and
horizons), Table 7 (cost weights), Table 8 (the selected configuration).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from truckcool.studies.inputs import check_cycle
from truckcool.studies.scenario import Scenario

PAPER_CYCLES = ("selv-like", "vecto-long-haul", "vecto-urban-delivery")
"""Cycles of the paper's sections 4.2-4.4 (``selv-like`` stands in for SeLv, SPEC 7)."""

PAPER_AMBIENTS_C = (30.0, 35.0, 40.0)
"""Constant ambient temperatures of section 4, degC."""

PAPER_CONTROLLERS = ("nmpc", "pi", "rb")
"""Controllers in the row order of the paper's Tables 12-17."""

STUDY_CYCLE = "selv-like"
STUDY_AMBIENT_C = 40.0
"""Horizon and weight studies run on SeLv at 40 degC (paper 3.11-3.12)."""


@dataclass(frozen=True)
class HorizonConfig:
    """One row of Table 6: sampling time (s), prediction and control horizon (steps)."""

    test: str
    ts_s: float
    prediction_horizon: int
    control_horizon: int

    def overrides(self) -> dict[str, float]:
        """The ``nmpc`` overrides of this test: sample time (s), prediction and control horizons (steps)."""
        return {"ts_s": self.ts_s, "prediction_horizon": self.prediction_horizon,
                "control_horizon": self.control_horizon}


TABLE6_CONFIGS = (
    HorizonConfig("T1", 5, 12, 6),
    HorizonConfig("T2", 5, 24, 6),
    HorizonConfig("T3", 10, 12, 6),
    HorizonConfig("T4", 2, 60, 6),
    HorizonConfig("T5", 10, 24, 6),
)
"""Paper Table 6; T3 is the selected configuration (Table 8)."""


@dataclass(frozen=True)
class WeightConfig:
    """One row of Table 7: temperature weight K1 and energy weight K2 (Eq. 35)."""

    k1: float
    k2: float

    @property
    def label(self) -> str:
        """Human-readable label of the weight pair, ``K1=.. K2=..``."""
        return f"K1={self.k1:g} K2={self.k2:g}"


TABLE7_CONFIGS = (
    WeightConfig(10, 0.02), WeightConfig(50, 0.02), WeightConfig(200, 0.02),
    WeightConfig(50, 0.005), WeightConfig(50, 0.08), WeightConfig(10, 0.08),
    WeightConfig(200, 0.005),
)
"""Paper Table 7; (50, 0.02) is the selected configuration (Table 8)."""


def compare_scenarios(cycles: Sequence[str] = PAPER_CYCLES,
                      ambients_c: Sequence[float] = PAPER_AMBIENTS_C,
                      controllers: Sequence[str] = PAPER_CONTROLLERS,
                      duration_s: float | None = None) -> list[Scenario]:
    """The comparison matrix cycles x ambients x controllers (27 runs by default).

    Parameters
    ----------
    cycles : sequence of str
        Cycle names or paths (default: the paper's three).
    ambients_c : sequence of float
        Ambient temperatures, degC (default 30, 35, 40).
    controllers : sequence of str
        Controller kinds (default rb, pi, nmpc).
    duration_s : float, optional
        Truncate every cycle to its first seconds.

    Returns
    -------
    list of Scenario
        In table order: cycle, then ambient, then controller.
    """
    return [Scenario.make(check_cycle(c), a, k, duration_s=duration_s, label=k)
            for c in cycles for a in ambients_c for k in controllers]


def horizon_scenarios(cycle: str = STUDY_CYCLE, ambient_c: float = STUDY_AMBIENT_C,
                      configs: Sequence[HorizonConfig] = TABLE6_CONFIGS,
                      duration_s: float | None = None, optimum: bool = False) -> list[Scenario]:
    """One NMPC run per Table 6 configuration (K1, K2 at their Table 8 values); with
    ``optimum`` the whole-cycle optimum as the reference row (``J`` and its gap).

    Parameters
    ----------
    cycle : str
        Cycle of the study (default ``selv-like``).
    ambient_c : float
        Ambient temperature, degC (default 40).
    configs : sequence of HorizonConfig
        Sample time and horizons per test (default: Table 6).
    duration_s : float, optional
        Truncate the cycle to its first seconds.
    optimum : bool
        Add the whole-cycle optimum as the reference row.

    Returns
    -------
    list of Scenario
        One per configuration, labelled with its test name (and the optimum's row).
    """
    runs = [Scenario.make(check_cycle(cycle), ambient_c, "nmpc", nmpc=h.overrides(),
                          duration_s=duration_s, label=h.test) for h in configs]
    if optimum:
        runs.append(Scenario.make(cycle, ambient_c, "optimum", duration_s=duration_s,
                                  label="optimum"))
    return runs


def weight_scenarios(cycle: str = STUDY_CYCLE, ambient_c: float = STUDY_AMBIENT_C,
                     configs: Sequence[WeightConfig] = TABLE7_CONFIGS,
                     duration_s: float | None = None, baselines: bool = True) -> list[Scenario]:
    """One NMPC run per Table 7 weight pair, plus the RB and PI baselines of section 3.12.

    Parameters
    ----------
    cycle : str
        Cycle of the study (default ``selv-like``).
    ambient_c : float
        Ambient temperature, degC (default 40).
    configs : sequence of WeightConfig
        K1 (1/K^2) and K2 (1/(W s)) pairs (default: Table 7).
    duration_s : float, optional
        Truncate the cycle to its first seconds.
    baselines : bool
        Also run the RB and PI controllers.

    Returns
    -------
    list of Scenario
        The NMPC runs (labelled with their weights), then PI and RB.
    """
    runs = [Scenario.make(check_cycle(cycle), ambient_c, "nmpc",
                          nmpc={"k1": w.k1, "k2": w.k2}, duration_s=duration_s, label=w.label)
            for w in configs]
    if baselines:
        runs += [Scenario.make(cycle, ambient_c, k, duration_s=duration_s, label=k)
                 for k in ("pi", "rb")]
    return runs
