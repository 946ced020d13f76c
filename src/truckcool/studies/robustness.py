"""The robustness study: how much of the NMPC's saving survives a real truck.

The paper's MiL result rests on a perfect 120 s forecast, a controller model equal to the plant
and a PI baseline with gains that make both actuators chatter (its section 5.4). This study
runs the NMPC against three baselines -- the paper's PI, the model-tuned PI (``pi-tuned``) and
RB -- under one departure from the paper at a time:

* **forecast**: perfect (the nominal case), noisy 10 % and 30 %, route (route known, traffic
  not), hold (no preview at all);
* **model**: the controller's circuit model is the one ``truckcool identify --synthetic``
  fits on noisy bench data, or one parameter off by +-20 %: R_M,oil, R_aux,cl, alpha_M,air
  and the radiator's Nusselt coefficients (a1_rad and a2_rad together);
* **estimator**: the EKF on the coolant sensors instead of all five states measured;
* **mitigation**: under each model error, the offset-free NMPC
  (:mod:`truckcool.control.nmpc.controller`: an additive coolant heat estimated online from
  the one-step T_cl1 prediction error), row ``"<model error> + offset-free"``, compared with
  the baselines under the same model error.

Only the controllers a condition can affect are run under it (a forecast only reaches the NMPC;
a model error the NMPC and the model-tuned PI, whose tuning uses the model); the others are
compared from their nominal run. The EKF condition runs every controller with the filter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from truckcool.params import CircuitParams
from truckcool.studies.definitions import PAPER_CYCLES
from truckcool.studies.inputs import check_cycle
from truckcool.studies.scenario import Scenario

ROBUSTNESS_AMBIENT_C = 35.0
BASELINES = ("pi", "pi-tuned", "rb")
CONTROLLERS = ("nmpc", *BASELINES)
MISMATCH_PARAMETERS: dict[str, tuple[str, ...]] = {
    "R_M,oil": ("r_m_oil_k_per_w",),
    "R_aux,cl": ("r_aux_cl_k_per_w",),
    "alpha_M,air": ("alpha_m_air_w_per_m2_k",),
    "Nu_rad": ("a1_rad", "a2_rad"),
}
"""The controller-model errors of the study, by display name: CircuitParams fields scaled."""

IDENTIFY_SEED = 0


OFFSET_FREE = " + offset-free"
"""Suffix of the mitigation rows: the NMPC in offset-free mode under a model error."""


@dataclass(frozen=True)
class Condition:
    """One departure from the paper's MiL setting.

    Attributes
    ----------
    name : str
        Row label (``"noisy 30 %"``, ``"R_aux,cl +20 %"``).
    group : {"nominal", "forecast", "model", "estimator"}
    params : dict
        Run-configuration overrides (``"forecast.kind"``, ``"controller_circuit.<field>"``).
    estimator : str
        ``"ekf"`` or ``"none"``.
    affects : tuple of str
        Controllers whose result the condition changes (run under it).
    """

    name: str
    group: str
    params: dict[str, Any] = field(default_factory=dict)
    estimator: str = "none"
    affects: tuple[str, ...] = CONTROLLERS
    nmpc: dict[str, float] = field(default_factory=dict)


def conditions(identified: dict[str, float] | None = None,
               base: CircuitParams | None = None) -> list[Condition]:
    """The study's conditions in table order (``identified``: the fitted model, if any).

    Parameters
    ----------
    identified : dict, optional
        Fitted Table 4 parameters (:func:`identified_model`).
    base : CircuitParams, optional
        The plant's parameters (default: Appendix A).

    Returns
    -------
    list of Condition
        The conditions.
    """
    base = base or CircuitParams()
    out = [Condition("nominal", "nominal")]
    model_users = ("nmpc", "pi-tuned")
    for name, params in (("noisy 10 %", {"forecast.kind": "noisy", "forecast.error": 0.1}),
                         ("noisy 30 %", {"forecast.kind": "noisy", "forecast.error": 0.3}),
                         ("route", {"forecast.kind": "route"}),
                         ("hold", {"forecast.kind": "hold"})):
        out.append(Condition(name, "forecast", params, affects=("nmpc",)))
    if identified:
        out.append(Condition("identified model", "model",
                             {f"controller_circuit.{k}": float(v) for k, v in identified.items()},
                             affects=model_users))
    for label, fields in MISMATCH_PARAMETERS.items():
        for sign in (+1, -1):
            scale = 1.0 + 0.2 * sign
            out.append(Condition(
                f"{label} {'+' if sign > 0 else '-'}20 %", "model",
                {f"controller_circuit.{f}": float(getattr(base, f)) * scale for f in fields},
                affects=model_users))
    models = [c for c in out if c.group == "model"]
    out.append(Condition("EKF (T_cl1, T_cl2 sensors)", "estimator", estimator="ekf"))
    out += [Condition(c.name + OFFSET_FREE, "mitigation", c.params, affects=("nmpc",),
                      nmpc={"offset_free": 1.0}) for c in models]
    return out


def robustness_scenarios(cycles: Sequence[str] = PAPER_CYCLES,
                         ambient_c: float = ROBUSTNESS_AMBIENT_C,
                         identified: dict[str, float] | None = None,
                         base: CircuitParams | None = None,
                         duration_s: float | None = None) -> list[Scenario]:
    """Every run of the study; each scenario's label is its condition's name.

    Parameters
    ----------
    cycles : sequence of str
        Cycles (default: the paper's three).
    ambient_c : float
        Ambient temperature, degC.
    identified : dict, optional
        Fitted Table 4 parameters.
    base : CircuitParams, optional
        The plant's parameters.
    duration_s : float, optional
        Truncate every cycle to its first seconds.

    Returns
    -------
    list of Scenario
        Per cycle and condition, the controllers the condition affects.
    """
    runs = []
    for cycle in cycles:
        check_cycle(cycle)
        for cond in conditions(identified, base):
            for ctrl in CONTROLLERS:
                if ctrl in cond.affects:
                    runs.append(Scenario.make(cycle, ambient_c, ctrl, duration_s=duration_s,
                                              params=cond.params, estimator=cond.estimator,
                                              nmpc=cond.nmpc or None, label=cond.name))
    return runs


def identified_model(out_dir: str | Path, seed: int = IDENTIFY_SEED) -> dict[str, float]:
    """The Table 4 parameters ``truckcool identify --synthetic --seed SEED`` fits.

    Fitted once per study directory (``DIR/identified/``, the same files ``identify``
    writes) and read back on a rerun; delete that folder to refit.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The study folder.
    seed : int
        Seed of the virtual bench.

    Returns
    -------
    dict
        ``{parameter: fitted value}``.
    """
    import json

    from truckcool.identification.pipeline import identify_synthetic, write_outputs

    folder = Path(out_dir) / "identified"
    params_json = folder / "parameters.json"
    if not params_json.exists():
        report = identify_synthetic(folder, seed=seed)
        write_outputs(report, folder)
    data = json.loads(params_json.read_text())["parameters"]
    return {name: float(entry["final"]) for name, entry in data.items()}
