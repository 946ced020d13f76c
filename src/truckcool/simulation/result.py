"""Closed-loop results: the time series of a run and the metrics the paper reports.

:class:`SimulationResult` holds states, inputs, actuator speeds and powers and heat flows at
1 Hz, converts itself to pandas and computes the summary (energies, e_CS, temperature means and
maxima, limits) exactly as the paper's Tables 12-17 report them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from truckcool.params import CircuitParams
from truckcool.thermal import HEAT_FLOW_NAMES, INPUT_NAMES, STATE_NAMES, heat_flows

J_PER_KWH = 3.6e6

COMPONENT_LIMITS_C = {"t_cl1": 60.0, "t_aux": 85.0, "t_cl2": 60.0, "t_m": 110.0, "t_oil": 90.0}
"""Thermal limits of SPEC 7 / the paper's Tables 13, 15, 17 (T_cl1 max <= 60; others strict)."""

SUMMARY_KEYS = (
    "cycle", "ambient_c", "controller", "distance_km", "duration_s", "energy_pump_kwh",
    "energy_fan_kwh", "energy_kwh", "e_cs_kwh_per_km",
    "t_cl1_mean_c", "t_cl1_max_c", "t_aux_mean_c", "t_aux_max_c", "t_cl2_mean_c", "t_cl2_max_c",
    "t_m_mean_c", "t_m_max_c", "t_oil_mean_c", "t_oil_max_c", "limits_ok", "wall_s",
)
"""Stable summary keys (later tooling reads them); controller diagnostics are appended."""


def cumulative_energy_kwh(t_s: np.ndarray, p_w: np.ndarray) -> np.ndarray:
    """Energy spent up to each instant, kWh, of a power held over each interval.

    ``p_w[i]`` holds from ``t_s[i]`` to ``t_s[i + 1]``, so the value at ``t_s[i]`` is the sum of
    the intervals before it: 0 at the first instant, the run's energy at the last.

    Parameters
    ----------
    t_s : numpy.ndarray
        Instants, s.
    p_w : numpy.ndarray
        Power held from each instant to the next, W.

    Returns
    -------
    numpy.ndarray
        Cumulative energy at each instant, kWh.
    """
    steps = np.asarray(p_w, float)[:-1] * np.diff(np.asarray(t_s, float))
    return np.concatenate(([0.0], np.cumsum(steps))) / J_PER_KWH


def limits_held(maxima_c: dict[str, float]) -> dict[str, bool]:
    """Per component, whether its maximum respected its limit (T_cl1 <= 60, others <).

    Parameters
    ----------
    maxima_c : dict
        ``{component: maximum temperature, degC}`` for the components of
        :data:`COMPONENT_LIMITS_C`.

    Returns
    -------
    dict
        ``{component: held}``.
    """
    out = {}
    for name, limit in COMPONENT_LIMITS_C.items():
        value = maxima_c[name]
        out[name] = value <= limit if name == "t_cl1" else value < limit
    return out


@dataclass
class SimulationResult:
    """Time series and metadata of one closed-loop run (``circuit``: the plant's parameters).

    Arrays are sampled at the N instants t_s (1 s apart); ``inputs``, ``p_fan_w`` and
    ``p_pump_w`` hold over the interval that starts at each instant (the last row repeats the
    last interval so all arrays have N rows).
    """

    cycle: str
    ambient_c: float
    controller: str
    t_s: np.ndarray
    s_m: np.ndarray
    states_c: np.ndarray
    inputs: np.ndarray
    p_fan_w: np.ndarray
    p_pump_w: np.ndarray
    circuit: CircuitParams
    wall_s: float
    initial_state_c: np.ndarray
    diagnostics: dict[str, Any] = field(default_factory=dict)
    timing_s: dict[str, float] = field(default_factory=dict)

    @cached_property
    def flows(self) -> dict[str, np.ndarray]:
        """Heat and mass flows at every sample (computed on first use: summaries need none)."""
        return heat_flows(self.states_c, self.inputs, self.circuit)

    @property
    def distance_km(self) -> float:
        """Distance covered by the run, km."""
        return float(self.s_m[-1] - self.s_m[0]) / 1000.0

    @property
    def duration_s(self) -> float:
        """Simulated time from the first to the last sample, s."""
        return float(self.t_s[-1] - self.t_s[0])

    def energies_kwh(self) -> tuple[float, float]:
        """(E_pump, E_fan) in kWh: the exact integral of the piecewise-constant powers."""
        return (float(cumulative_energy_kwh(self.t_s, self.p_pump_w)[-1]),
                float(cumulative_energy_kwh(self.t_s, self.p_fan_w)[-1]))

    @property
    def summary(self) -> dict[str, Any]:
        """The run's metrics under the stable keys of :data:`SUMMARY_KEYS`, plus diagnostics."""
        e_pump, e_fan = self.energies_kwh()
        energy = e_pump + e_fan
        out: dict[str, Any] = {
            "cycle": self.cycle, "ambient_c": float(self.ambient_c), "controller": self.controller,
            "distance_km": self.distance_km, "duration_s": self.duration_s,
            "energy_pump_kwh": e_pump, "energy_fan_kwh": e_fan, "energy_kwh": energy,
            "e_cs_kwh_per_km": energy / self.distance_km if self.distance_km > 0 else float("nan"),
        }
        maxima = {}
        for i, name in enumerate(STATE_NAMES):
            key = name.removesuffix("_c")
            out[f"{key}_mean_c"] = float(np.mean(self.states_c[:, i]))
            out[f"{key}_max_c"] = maxima[key] = float(np.max(self.states_c[:, i]))
        held = limits_held(maxima)
        out["limits_ok"] = all(held.values())
        out["wall_s"] = float(self.wall_s)
        ordered = {k: out[k] for k in SUMMARY_KEYS}
        ordered["limits_violated"] = [k for k, ok in held.items() if not ok]
        ordered["initial_state_c"] = [float(v) for v in self.initial_state_c]
        ordered.update(self.diagnostics)
        return ordered

    def cost_terms(self, *, k1: float, k2: float, t_ref_c: float, ts_s: float
                   ) -> dict[str, float]:
        """The paper's cost J (Eq. 35) of this run, the same way for every controller.

        Returns ``j_total``, ``j_temp``, ``j_energy`` (:func:`truckcool.control.cost.closed_loop_cost`) and ``t_cl1_above_ref_s``, the seconds with T_cl1 above ``t_ref_c``.
        """
        from truckcool.control.cost import closed_loop_cost

        t_cl1 = self.states_c[:, STATE_NAMES.index("t_cl1_c")]
        out = closed_loop_cost(self.t_s - self.t_s[0], t_cl1, self.p_fan_w + self.p_pump_w,
                               k1=k1, k2=k2, t_ref_c=t_ref_c, ts_s=ts_s)
        out["t_cl1_above_ref_s"] = float(np.sum(t_cl1[:-1] > t_ref_c))
        return out

    def to_pandas(self) -> pd.DataFrame:
        """One row per second: time, distance, states, inputs, actuator powers, the energy spent
        so far (``e_cs_cum_kwh``), heat flows."""
        data: dict[str, Any] = {"t_s": self.t_s, "s_m": self.s_m}
        data.update({n: self.states_c[:, i] for i, n in enumerate(STATE_NAMES)})
        data.update({n: self.inputs[:, i] for i, n in enumerate(INPUT_NAMES)})
        data["p_fan_w"] = self.p_fan_w
        data["p_pump_w"] = self.p_pump_w
        data["e_cs_cum_kwh"] = cumulative_energy_kwh(self.t_s, self.p_fan_w + self.p_pump_w)
        data.update({n: self.flows[n] for n in HEAT_FLOW_NAMES})
        return pd.DataFrame(data)

    def plot(self, out_dir, *, config=None) -> list:
        """Write the standard figures to ``out_dir``; returns their paths (see .plots).

        ``config`` is the run's :class:`~truckcool.simulation.config.RunConfig` (the guide
        lines of T_cl1 follow its controller tables; default: the package defaults).
        """
        from truckcool.simulation.plots import plot_result

        return plot_result(self, out_dir, config=config)
