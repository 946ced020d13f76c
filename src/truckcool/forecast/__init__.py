"""Forecasts: what a predictive controller is told about the disturbances ahead.

A :class:`~truckcool.forecast.base.Forecast` turns the run's true 1 Hz disturbances into the
``preview`` array of every :class:`~truckcool.control.base.Measurement` (rows: seconds ahead,
row 0 = now; columns: ``DISTURBANCE_NAMES``). Controllers never know which forecast fed them.

* ``perfect`` (:class:`PerfectForecast`): the true future, the paper's MiL assumption;
* ``hold`` (:class:`HoldForecast`): the current disturbances held over the horizon (what a
  controller has without any preview);
* ``route`` (:class:`~truckcool.forecast.route.RouteForecast`): the route known, the traffic
  not; the loads predicted by the vehicle's own drivetrain -> loss-map -> EMS chain;
* ``noisy`` (:class:`NoisyForecast`): the true future with seeded, lead-time-growing AR(1)
  errors per channel;
* a file of forecasts per sample (:class:`FileForecast`), or any subclass of ``Forecast``.

:func:`make_forecast` builds one from the ``[forecast]`` table (:class:`ForecastSettings`).
The simulator scores every forecast against the truth (``forecast_rmse_<channel>`` in the
run summary).
"""

from truckcool.forecast.base import Forecast, ForecastScore
from truckcool.forecast.kinds import (
    FORECAST_KINDS,
    FileForecast,
    ForecastSettings,
    HoldForecast,
    NoisyForecast,
    PerfectForecast,
    make_forecast,
)

__all__ = ["FORECAST_KINDS", "FileForecast", "Forecast", "ForecastScore", "ForecastSettings",
           "HoldForecast", "NoisyForecast", "PerfectForecast", "make_forecast"]
