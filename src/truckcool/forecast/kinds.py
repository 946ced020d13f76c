"""The forecasts truckcool ships, their settings (``[forecast]``) and the factory.

Assumptions of each (also in the README and the class docstrings):

* ``perfect``: the controller knows the next ``horizon`` seconds of heat loads, vehicle speed,
  oil flow and ambient temperature exactly (paper 3.15). Bit-identical to truckcool before
  forecasts existed.
* ``hold``: it knows only the current disturbances and assumes they stay (a persistence
  forecast; what a controller without any preview has).
* ``route``: the route is known (target speeds, grades, stops), the traffic is not: see
  :mod:`truckcool.forecast.route`; loads predicted by the vehicle's own chain.
* ``noisy``: it gets the true future with a relative error per channel (ambient: an absolute
  error in K) that starts at 0 for the current second and grows with lead time as an AR(1)
  process, independently per channel and per forecast. ``error`` is the 1-sigma relative error
  at ``reference_lead_s`` ahead (default 120 s, the paper's horizon); ``correlation_s`` the
  AR(1) correlation time along the lead. Speeds, loads and flows are clipped at zero.
* ``file``: forecasts per sample from a file (CSV or Parquet): columns ``t_s`` (issue time, s),
  ``lead_s`` (0, 1, ...) and the five disturbance channels; row 0 of every preview is the
  measured disturbance whatever the file says, and leads past the file's last repeat it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import Field, model_validator
from scipy.signal import lfilter

from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.errors import InputError
from truckcool.forecast.base import N_D, Forecast
from truckcool.params import ParamsBase, quantity
from truckcool.tabular import QUANTITIES, Dialect, canonical_frame, read_frame

FORECAST_KINDS: tuple[str, ...] = ("perfect", "hold", "route", "noisy", "file")
"""Every forecast a run can name in ``[forecast] kind`` (or ``--forecast``)."""
SOURCE = "truckcool forecast model (not in the paper)"
_AMBIENT = DISTURBANCE_NAMES.index("t_amb_c")


class ForecastSettings(ParamsBase):
    """``[forecast]`` table: which forecast feeds a predictive controller, and its errors."""

    kind: Literal["perfect", "hold", "route", "noisy", "file"] = Field(
        "perfect", description="perfect | hold | route | noisy | file (see truckcool.forecast).",
        json_schema_extra={"unit": "-", "source": SOURCE})
    error: float = quantity(0.3, "-", SOURCE, "noisy: 1-sigma relative error of the heat "
                            "loads, speed and oil flow at reference_lead_s ahead.", ge=0, le=2)
    speed_error: float = quantity(0.1, "-", SOURCE, "route: 1-sigma relative speed error "
                                  "(traffic) at reference_lead_s ahead.", ge=0, le=1)
    ambient_error_k: float | None = Field(
        None, ge=0, le=30, description="noisy and route: 1-sigma ambient error at "
        "reference_lead_s, K (default: noisy 10 K x error, 3 K at 30 %; route 0.5 K, a weather "
        "forecast).", json_schema_extra={"unit": "K", "source": SOURCE})
    reference_lead_s: float = quantity(120.0, "s", SOURCE, "noisy: lead time at which the "
                                       "error has its stated size.", gt=0)
    correlation_s: float = quantity(300.0, "s", SOURCE, "noisy: AR(1) correlation time of the "
                                    "error along the lead (larger: smoother, more linear "
                                    "growth).", gt=0)
    file: str | None = Field(None, description="file: path of the forecast file.",
                             json_schema_extra={"unit": "-", "source": SOURCE})

    @model_validator(mode="after")
    def _file_given(self) -> ForecastSettings:
        if self.kind == "file" and not self.file:
            raise ValueError("kind = 'file' needs file = 'path/to/forecasts.parquet'")
        return self


class PerfectForecast(Forecast):
    """The true future (paper 3.15); past the end of the cycle the last row repeats."""

    name = "perfect"

    def preview(self, k: int, horizon_s: int) -> np.ndarray:
        return self._truth[k:k + horizon_s]


class HoldForecast(Forecast):
    """The current disturbances held over the whole horizon (persistence)."""

    name = "hold"

    def preview(self, k: int, horizon_s: int) -> np.ndarray:
        return np.repeat(self._truth[k:k + 1], horizon_s, axis=0)


class NoisyForecast(Forecast):
    """The true future with lead-time-growing AR(1) errors per channel (see the module doc).

    Parameters
    ----------
    settings : ForecastSettings
        ``error``, ``ambient_error_k``, ``reference_lead_s``, ``correlation_s``.
    """

    name = "noisy"

    def __init__(self, settings: ForecastSettings | None = None):
        s = self.settings = settings or ForecastSettings(kind="noisy")
        self.phi = math.exp(-1.0 / s.correlation_s)
        amb = 10.0 * s.error if s.ambient_error_k is None else s.ambient_error_k
        at_ref = np.full(N_D, s.error)
        at_ref[_AMBIENT] = amb
        # stationary std so that std(lead) = sigma sqrt(1 - phi^(2 lead)) hits at_ref at the
        # reference lead
        self.sigma = at_ref / math.sqrt(1.0 - self.phi ** (2.0 * s.reference_lead_s))

    def reset(self, truth, rng, context) -> None:
        super().reset(truth, rng, context)
        self._rng = rng

    def error_std(self, lead_s) -> np.ndarray:
        """The 1-sigma error per channel at ``lead_s`` seconds ahead, shape (len(lead), 5)."""
        lead = np.asarray(lead_s, float).reshape(-1, 1)
        return self.sigma * np.sqrt(1.0 - self.phi ** (2.0 * lead))

    def errors(self, horizon_s: int) -> np.ndarray:
        """One draw of the error path over the leads 0..horizon_s-1, shape (horizon_s, 5)."""
        eta = self._rng.standard_normal((horizon_s, N_D))
        eta[0] = 0.0  # the current second is measured
        gain = math.sqrt(1.0 - self.phi**2)
        return lfilter([gain], [1.0, -self.phi], eta, axis=0) * self.sigma

    def preview(self, k: int, horizon_s: int) -> np.ndarray:
        truth = self._truth[k:k + horizon_s]
        e = self.errors(truth.shape[0])
        out = truth * (1.0 + e)
        out[:, _AMBIENT] = truth[:, _AMBIENT] + e[:, _AMBIENT]
        nonneg = [i for i in range(N_D) if i != _AMBIENT]
        out[:, nonneg] = np.maximum(out[:, nonneg], 0.0)
        return out

    def describe(self) -> dict[str, Any]:
        s = self.settings
        return {"forecast": self.name, "forecast_error": s.error,
                "forecast_ambient_error_k": float(self.sigma[_AMBIENT]
                                                  * math.sqrt(1 - self.phi
                                                              ** (2 * s.reference_lead_s))),
                "forecast_reference_lead_s": s.reference_lead_s,
                "forecast_correlation_s": s.correlation_s}


class FileForecast(Forecast):
    """Forecasts per sample read from a file (see the module doc for its columns).

    Parameters
    ----------
    path : path
        CSV or Parquet file with ``t_s``, ``lead_s`` and the columns of ``DISTURBANCE_NAMES``
        (any unit suffix of :mod:`truckcool.tabular`: ``lead_min``, ``t_amb_k``...).
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding of a CSV file (else detected).
    """

    name = "file"

    def __init__(self, path: str | Path, dialect: Dialect | None = None):
        self.path = Path(path)
        frame = read_frame(self.path, dialect)
        df = canonical_frame(frame, QUANTITIES)
        need = ["t_s", "lead_s", *DISTURBANCE_NAMES]
        missing = [c for c in need if c not in df.columns]
        if missing:
            raise InputError(f"forecast file lacks column(s) {', '.join(missing)}; need "
                             f"{', '.join(need)} (any unit suffix of truckcool.tabular)"
                             f"{frame.hint}", path=self.path)
        values = df[need].apply(pd.to_numeric, errors="coerce").to_numpy(float)
        bad = ~np.isfinite(values).all(axis=1)
        if bad.any():
            row = int(np.argmax(bad))
            raise InputError(f"{frame.where(row)} has a missing or non-numeric value",
                             path=self.path, line=frame.line(row))
        self._by_issue: dict[int, np.ndarray] = {}
        order = np.lexsort((values[:, 1], values[:, 0]))
        values = values[order]
        for t, block in _groups(values):
            leads = block[:, 1]
            if not np.array_equal(leads, np.arange(len(leads))):
                raise InputError(f"forecast issued at t_s = {t:g} must have lead_s = 0, 1, 2, "
                                 "... without gaps", path=self.path)
            self._by_issue[int(round(t))] = block[:, 2:]

    def preview(self, k: int, horizon_s: int) -> np.ndarray:
        block = self._by_issue.get(int(k))
        if block is None:
            raise InputError(f"no forecast issued at t_s = {k} (the controller samples then)",
                             path=self.path)
        out = np.empty((horizon_s, N_D))
        n = min(horizon_s, block.shape[0])
        out[:n] = block[:n]
        out[n:] = block[n - 1]
        out[0] = self._truth[k]  # the current second is measured
        return out


def _groups(values: np.ndarray):
    starts = np.flatnonzero(np.r_[True, np.diff(values[:, 0]) != 0])
    ends = np.r_[starts[1:], len(values)]
    for a, b in zip(starts, ends, strict=True):
        yield values[a, 0], values[a:b]


def make_forecast(settings: ForecastSettings | None = None, *, vehicle_params=None) -> Forecast:
    """The forecast that ``settings`` (a ``[forecast]`` table) names.

    Parameters
    ----------
    settings : ForecastSettings, optional
        The ``[forecast]`` table (default: perfect preview).
    vehicle_params : VehicleParams, optional
        The run's ``[vehicle]``: the vehicle the route forecast predicts the loads of.

    Returns
    -------
    Forecast
        A fresh forecast of the named kind.
    """
    s = settings or ForecastSettings()
    if s.kind == "perfect":
        return PerfectForecast()
    if s.kind == "hold":
        return HoldForecast()
    if s.kind == "route":
        from truckcool.forecast.route import RouteForecast

        amb = 0.5 if s.ambient_error_k is None else s.ambient_error_k
        return RouteForecast(s.speed_error, amb, reference_lead_s=s.reference_lead_s,
                             correlation_s=s.correlation_s, vehicle_params=vehicle_params)
    if s.kind == "noisy":
        return NoisyForecast(s)
    return FileForecast(s.file)
