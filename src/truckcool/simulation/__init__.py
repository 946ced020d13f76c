"""Model-in-the-loop simulation: disturbances + plant + controller -> results and metrics.

Owns the closed loop (:func:`simulate`), the result object with the paper's metrics
(:class:`SimulationResult`), the run configuration (:mod:`.config`) and :func:`run_case`, the one-scenario
entry point used by the CLI and the studies.
"""

from truckcool.simulation.cases import CONTROLLER_KINDS, CaseResult, make_controller, run_case
from truckcool.simulation.config import (
    SECTIONS,
    RunConfig,
    load_run_config,
    run_config_from_dict,
    run_config_from_text,
)
from truckcool.simulation.loop import disturbance_matrix, initial_state, simulate
from truckcool.simulation.result import COMPONENT_LIMITS_C, SUMMARY_KEYS, SimulationResult

__all__ = ["simulate", "initial_state", "disturbance_matrix", "SimulationResult", "SUMMARY_KEYS",
           "COMPONENT_LIMITS_C", "run_case", "CaseResult", "RunConfig", "load_run_config",
           "make_controller", "CONTROLLER_KINDS", "SECTIONS", "run_config_from_dict",
           "run_config_from_text"]
