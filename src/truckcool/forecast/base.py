"""The forecast interface and its scoring against the truth."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from truckcool.control.base import DISTURBANCE_NAMES

N_D = len(DISTURBANCE_NAMES)


class Forecast(ABC):
    """Base class of all forecasts.

    The simulator calls :meth:`reset` once per run with the true disturbances and a random
    generator of its own, then :meth:`preview` at every controller sample. A forecast may use
    the truth only as its documented assumptions allow (``hold`` uses row ``k`` only).
    """

    name: str = "forecast"

    def reset(self, truth: np.ndarray, rng: np.random.Generator, context: dict[str, Any]
              ) -> None:
        """Start a run.

        Parameters
        ----------
        truth : numpy.ndarray, shape (N + pad, 5)
            The true disturbances at 1 Hz in ``DISTURBANCE_NAMES`` order, with the last row
            repeated past the end of the cycle (``pad`` >= the horizon).
        rng : numpy.random.Generator
            The forecast's own seeded generator (independent of the sensor noise's).
        context : dict
            What else the run knows: ``"disturbances"`` (the DataFrame, with ``s_m``, ``soc``
            and the other causes when built by :func:`truckcool.vehicle.build_disturbances`).
        """
        self._truth = truth

    @abstractmethod
    def preview(self, k: int, horizon_s: int) -> np.ndarray:
        """Disturbances for seconds ``k .. k + horizon_s - 1``, shape (horizon_s, 5).

        Row 0 is the current (measured) disturbance.
        """

    def describe(self) -> dict[str, Any]:
        """Settings for the run summary (``forecast`` and its parameters)."""
        return {"forecast": self.name}


class ForecastScore:
    """Running RMSE of the previews a controller received, per channel, over all leads."""

    def __init__(self) -> None:
        self._sq = np.zeros(N_D)
        self._n = 0

    def add(self, preview: np.ndarray, truth: np.ndarray) -> None:
        """Score one preview against the true disturbances over the same seconds."""
        if preview.shape[0]:
            self._sq += np.sum((preview - truth) ** 2, axis=0)
            self._n += preview.shape[0]

    def summary(self) -> dict[str, float | None]:
        """``forecast_rmse_<channel>`` in the channel's unit (None without any preview)."""
        rmse = np.sqrt(self._sq / self._n) if self._n else [None] * N_D
        return {f"forecast_rmse_{name}": (None if r is None else float(r))
                for name, r in zip(DISTURBANCE_NAMES, rmse, strict=True)}
