"""Parameter identification and model validation from test-bench data (paper 3.7-3.9).

* :mod:`.dataformat`: the campaign file format (CSV/Parquet, units in the column names, a
  column mapping) and its checks; :func:`read_campaign`, :func:`write_campaign`.
* :mod:`.bench`: the virtual test bench (the plant with known parameters, a 6 h roller
  campaign with an R85-style full-load segment, the vehicle's gearbox for the motor speed,
  noisy quantised sensors); :func:`run_bench`.
* :mod:`.trajectory`: the record simulated on the shared CasADi model with exact forward
  sensitivities with respect to the estimated parameters.
* :mod:`.estimation`: the Table 4 fit (SciPy ``least_squares``, trf); :func:`fit_parameters`.
* :mod:`.uncertainty`: its intervals, correlation and identifiability verdicts.
* :mod:`.validation`: free-run validation, RMSE/NRMSE/R^2, the Fig. 9-style plot.
* :mod:`.pipeline`: identify on t <= 280 min, validate on the rest, write the results.
"""

from truckcool.identification.bench import BenchSettings, SensorNoise, run_bench
from truckcool.identification.dataformat import (
    Campaign,
    load_mapping,
    parse_mapping,
    read_campaign,
    write_campaign,
)
from truckcool.identification.estimation import FitResult, FitSettings, fit_parameters
from truckcool.identification.parameters import ESTIMATED_NAMES, TABLE4_PARAMETERS
from truckcool.identification.pipeline import (
    IdentificationReport,
    identify_and_validate,
    write_outputs,
)
from truckcool.identification.validation import signal_metrics, validate

__all__ = ["BenchSettings", "SensorNoise", "run_bench", "Campaign", "read_campaign",
           "write_campaign", "parse_mapping", "load_mapping", "FitResult", "FitSettings",
           "fit_parameters", "ESTIMATED_NAMES", "TABLE4_PARAMETERS", "IdentificationReport",
           "identify_and_validate", "write_outputs", "signal_metrics", "validate"]
