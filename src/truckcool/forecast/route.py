"""The ``route`` forecast: the route is known, the traffic is not.

Assumptions. The controller knows the route (the cycle's target speeds, grades and stops, as
driven by the driver model: the nominal drive of :func:`truckcool.vehicle.drive`) and where on
it the truck is; it does not know the traffic. Traffic is modelled as a seeded, lead-time-growing
AR(1) *time warp* of the nominal drive: over the horizon the forecast truck runs through the
nominal drive at rate ``1 + e(lead)`` (``e`` as in the noisy forecast: 0 now, ``speed_error``
1-sigma at ``reference_lead_s``), so its speed is ``(1 + e) v_nominal``, it reaches the next
stop earlier or later than the truth and stands there correspondingly shorter or longer, and
the grade it meets is the route's grade where it is. The heat loads over the horizon are then
predicted by the same drivetrain -> loss-map -> EMS chain that made the true ones
(:func:`truckcool.vehicle.disturbances.drivetrain_loads`), from the current gear and battery
SoC; so a forecast speed error reaches the loads as it would in a vehicle. The ambient comes
from a weather forecast with its own error (``ambient_error_k`` at ``reference_lead_s``,
default 0.5 K). Row 0 is the measured disturbance.

The truth of a truckcool run is the nominal drive itself, so at ``speed_error = 0`` and no
ambient error the forecast reproduces the true future up to the EMS state it starts from (the
same chain, the same inputs).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.signal import lfilter

from truckcool.control.base import DISTURBANCE_NAMES
from truckcool.errors import InputError
from truckcool.forecast.base import Forecast

_AMB = DISTURBANCE_NAMES.index("t_amb_c")
_NEEDED = ("v_kmh", "grade_pct", "gear", "soc")


def _ar1(rng: np.random.Generator, n: int, phi: float, sigma: float) -> np.ndarray:
    eta = rng.standard_normal(n)
    eta[0] = 0.0
    return lfilter([math.sqrt(1.0 - phi**2)], [1.0, -phi], eta) * sigma


class RouteForecast(Forecast):
    """Forecast loads from the known route and an uncertain traffic (see the module doc).

    Parameters
    ----------
    speed_error : float
        1-sigma relative speed (time-warp) error at ``reference_lead_s``.
    ambient_error_k : float
        1-sigma ambient forecast error at ``reference_lead_s``, K.
    reference_lead_s, correlation_s : float
        As for :class:`~truckcool.forecast.kinds.NoisyForecast`.
    vehicle_params, components : optional
        The vehicle and component data of the loads (default: the run's defaults; the run
        case passes its ``[vehicle]`` table).
    """

    name = "route"

    def __init__(self, speed_error: float = 0.1, ambient_error_k: float = 0.5, *,
                 reference_lead_s: float = 120.0, correlation_s: float = 300.0,
                 vehicle_params=None, components=None):
        self.speed_error = float(speed_error)
        self.ambient_error_k = float(ambient_error_k)
        self.reference_lead_s = float(reference_lead_s)
        self.correlation_s = float(correlation_s)
        self.phi = math.exp(-1.0 / self.correlation_s)
        self._grow = math.sqrt(1.0 - self.phi ** (2.0 * self.reference_lead_s))
        self.vehicle_params = vehicle_params
        self.components = components

    def reset(self, truth, rng, context) -> None:
        from truckcool.vehicle import ComponentData, VehicleParams

        super().reset(truth, rng, context)
        self._rng = rng
        df = context.get("disturbances")
        missing = [c for c in _NEEDED if df is None or c not in df.columns]
        if missing:
            raise InputError("the route forecast needs the drive behind the disturbances "
                             f"(columns {', '.join(missing)} are missing): use a cycle, not "
                             "a bare disturbance file")
        self._v_m_s = df["v_kmh"].to_numpy(float) / 3.6
        self._grade = df["grade_pct"].to_numpy(float)
        self._gear = df["gear"].to_numpy(int)
        self._soc = df["soc"].to_numpy(float)
        self._t = np.arange(len(df), dtype=float)
        self._vp = self.vehicle_params or VehicleParams()
        self._comp = self.components or ComponentData.load()

    def speed_path(self, k: int, horizon_s: int) -> tuple[np.ndarray, np.ndarray]:
        """One draw of the forecast (speed m/s, grade %) over ``horizon_s`` seconds from ``k``."""
        e = _ar1(self._rng, horizon_s + 1, self.phi, self.speed_error / self._grow)
        rate = np.maximum(1.0 + e, 0.0)
        # nominal time the forecast truck has reached at each second (k now)
        theta = k + np.concatenate([[0.0], np.cumsum(rate[:-1])])
        v = np.interp(theta, self._t, self._v_m_s) * rate
        v[0] = self._v_m_s[k]  # measured
        grade = np.interp(theta, self._t, self._grade)
        return v, grade

    def preview(self, k: int, horizon_s: int) -> np.ndarray:
        from truckcool.vehicle.disturbances import drivetrain_loads

        v, grade = self.speed_path(k, horizon_s)
        a = np.diff(v)  # acceleration over each second (m/s2 at 1 s)
        loads = drivetrain_loads(v[:-1], a, grade[:-1], self._vp, self._comp,
                                 gear0=int(self._gear[max(k - 1, 0)]), soc0=float(self._soc[k]))
        out = np.empty((horizon_s, len(DISTURBANCE_NAMES)))
        for j, name in enumerate(DISTURBANCE_NAMES):
            if name == "v_kmh":
                out[:, j] = v[:-1] * 3.6
            elif name != "t_amb_c":
                out[:, j] = loads[name]
        amb_true = self._truth[k:k + horizon_s, _AMB]
        out[:, _AMB] = amb_true + _ar1(self._rng, horizon_s, self.phi,
                                       self.ambient_error_k / self._grow)
        out[0] = self._truth[k]  # the current second is measured
        return out

    def describe(self) -> dict[str, Any]:
        return {"forecast": self.name, "forecast_speed_error": self.speed_error,
                "forecast_ambient_error_k": self.ambient_error_k,
                "forecast_reference_lead_s": self.reference_lead_s,
                "forecast_correlation_s": self.correlation_s}
