"""The estimator interface the simulator calls at every controller sample."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np


class Estimator(ABC):
    """Reconstructs the state [T_M, T_oil, T_aux, T_cl1, T_cl2] from sensor readings.

    The simulator calls :meth:`reset` once with the true initial state (the estimator may
    ignore it and use its own guess), then :meth:`update` at every controller sample.
    """

    name: str = "estimator"

    @abstractmethod
    def reset(self, x0_c: np.ndarray, rng: np.random.Generator) -> None:
        """Start a run; ``rng`` is the run's seeded generator (for sensor noise)."""

    @abstractmethod
    def update(self, x_true_c: np.ndarray, inputs_since_last: np.ndarray) -> np.ndarray:
        """The state estimate at this sample.

        Parameters
        ----------
        x_true_c : numpy.ndarray, shape (5,)
            The plant's true state now; the estimator sees only its sensors' (noisy) view of it.
        inputs_since_last : numpy.ndarray, shape (m, 7)
            The 1 s inputs applied since the previous sample (m = 0 at the first sample).
        """

    def diagnostics(self) -> dict[str, Any]:
        """Figures for the run summary (e.g. estimation RMSE per state); empty by default."""
        return {}
