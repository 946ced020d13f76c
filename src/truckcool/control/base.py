"""The one interface every controller implements (rule-based, PI, NMPC).

A controller declares its sample time and how many seconds of disturbance preview it wants,
can be reset, and maps a :class:`Measurement` to a :class:`Command`. The simulator calls
``step`` once per sample and holds the command until the next one (zero-order hold).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

DISTURBANCE_NAMES = ("q_loss_m_w", "q_loss_aux_w", "v_kmh", "mdot_oil_kg_s", "t_amb_c")
"""Measured disturbances, the first five inputs of Eq. 31."""


class Command(NamedTuple):
    """Actuator speeds a controller asks for, rpm (the simulator clips them to their ranges)."""

    n_fan_rpm: float
    n_pump_rpm: float


@dataclass(frozen=True)
class Measurement:
    """What a controller sees at a sample.

    Attributes
    ----------
    t_s : float
        Time since the start of the run, s.
    x : numpy.ndarray, shape (5,)
        Measured state [T_M, T_oil, T_aux, T_cl1, T_cl2], degC (all five measured, paper 3.15).
    d : numpy.ndarray, shape (5,)
        Current disturbances in ``DISTURBANCE_NAMES`` order.
    preview : numpy.ndarray, shape (H, 5)
        Disturbances at 1 s spacing from ``t_s`` on (row 0 equals ``d``), ``H`` =
        ``preview_s`` of the controller; past the end of the cycle the last row repeats
        (perfect preview, paper 3.15). Empty (0 rows) for controllers without preview.
    last_command : Command
        The command applied over the previous interval (for rate limits).
    """

    t_s: float
    x: np.ndarray
    d: np.ndarray
    preview: np.ndarray
    last_command: Command


class Controller(ABC):
    """Base class of all controllers.

    Subclasses set ``name``, ``sample_time_s`` and (for predictive controllers) ``preview_s``,
    implement :meth:`step` and, when they keep internal state, :meth:`reset`.
    """

    name: str = "controller"
    sample_time_s: float = 1.0
    preview_s: int = 0

    def reset(self) -> None:  # noqa: B027 - stateless controllers need nothing
        """Forget all internal state (integrators, hysteresis, warm starts)."""

    @abstractmethod
    def step(self, meas: Measurement) -> Command:
        """The actuator command for this sample."""

    def diagnostics(self) -> dict[str, Any]:
        """Figures for the run summary (e.g. solve times, fallbacks); empty by default."""
        return {}
