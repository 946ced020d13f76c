"""Studies: many independent closed-loop scenarios, run in parallel and resumable.

* :mod:`~truckcool.studies.definitions` - the paper's comparison matrix and the Table 6 / 7
  studies as lists of :class:`~truckcool.studies.scenario.Scenario`;
* :mod:`~truckcool.studies.runner` - :func:`run_study`: skip what is done with the same
  inputs (and the same code), run the rest on a pool, persist each scenario atomically as it
  finishes, rerun scenarios whose worker process died;
* :mod:`~truckcool.studies.executor` - the pools: in-process, local processes (surviving
  killed workers), Dask cluster;
* :mod:`~truckcool.studies.store` - the study directory layout.
"""

from truckcool.studies.definitions import (
    PAPER_AMBIENTS_C,
    PAPER_CYCLES,
    TABLE6_CONFIGS,
    TABLE7_CONFIGS,
    HorizonConfig,
    WeightConfig,
    compare_scenarios,
    horizon_scenarios,
    weight_scenarios,
)
from truckcool.studies.executor import ExecutionConfig
from truckcool.studies.inputs import StudyFiles
from truckcool.studies.runner import StudyRun, run_study
from truckcool.studies.scenario import Scenario, fingerprint
from truckcool.studies.store import StudyStore

__all__ = [
    "PAPER_AMBIENTS_C", "PAPER_CYCLES", "TABLE6_CONFIGS", "TABLE7_CONFIGS", "ExecutionConfig",
    "HorizonConfig", "Scenario", "StudyFiles", "StudyRun", "StudyStore", "WeightConfig",
    "compare_scenarios", "fingerprint", "horizon_scenarios", "run_study", "weight_scenarios",
]
