"""The temperature sensors a truck's MT circuit has, and what they report.

Default set: two coolant temperature sensors, one at the motor/auxiliary outlet (T_cl1, the
controlled temperature, which every controller of the paper needs) and one at the radiator
inlet (T_cl2). These are the NTC sensors of a production cooling circuit. The motor winding
(T_M) and the gearbox/motor oil (T_oil) have no standard sensor in a vehicle (paper 3.15); a
winding sensor (T_M) and a sensor on the auxiliaries' cooling plate (T_aux) can be added.

A reading is ``quantise(T_true + w)`` with white Gaussian noise ``w`` of standard deviation
``noise_std_k`` and a uniform quantiser of step ``quantisation_k`` (the resolution of a CAN
signal, e.g. 0.1 K). The noise comes from the run's seeded generator, so a run is reproducible.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, field_validator

from truckcool.errors import InputError
from truckcool.params import ParamsBase, quantity, validate_section
from truckcool.thermal import STATE_NAMES

SENSOR_SOURCE = "engineering assumption (automotive NTC coolant sensor on a CAN bus)"

R_FLOOR_K = 0.01
"""Smallest measurement standard deviation the filter assumes, K (numerical: with noise-free,
unquantised sensors a zero R would make the innovation covariance singular once P has
converged)."""


class SensorSettings(ParamsBase):
    """Which states are measured and how well."""

    measured: tuple[str, ...] = Field(
        ("t_cl1_c", "t_cl2_c"),
        description="Measured states, names of truckcool.thermal.STATE_NAMES (t_m_c, t_oil_c, "
                    "t_aux_c, t_cl1_c, t_cl2_c). Default: the two coolant sensors; T_M and "
                    "T_oil have no standard sensor in a vehicle (paper 3.15).")
    noise_std_k: float = quantity(
        0.3, "K", SENSOR_SOURCE,
        "White noise standard deviation of every sensor (electrical noise and short-term "
        "fluctuation; calibration offsets are not modelled). 0 for noise-free sensors.", ge=0.0)
    quantisation_k: float = quantity(
        0.1, "K", SENSOR_SOURCE,
        "Quantisation step of the reading (resolution of the CAN signal); 0 for none.", ge=0.0)

    @field_validator("measured", mode="before")
    @classmethod
    def _as_tuple(cls, v: Any) -> Any:
        # A TOML array arrives as a list; strict mode would refuse it for a tuple field.
        return tuple(v) if isinstance(v, list) else v

    @field_validator("measured")
    @classmethod
    def _known_states(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if not v:
            raise ValueError("at least one state must be measured")
        for name in v:
            if name not in STATE_NAMES:
                raise ValueError(f"unknown state '{name}'; choose from {', '.join(STATE_NAMES)}")
        if len(set(v)) != len(v):
            raise ValueError("a state is listed twice")
        return tuple(v)

    @property
    def indices(self) -> np.ndarray:
        """Positions of the measured states in the state vector."""
        return np.array([STATE_NAMES.index(n) for n in self.measured], dtype=int)

    @property
    def effective_std_k(self) -> float:
        """Standard deviation of the reading error: noise and quantisation (step^2 / 12)."""
        return float(np.sqrt(self.noise_std_k**2 + self.quantisation_k**2 / 12.0))


def sensor_settings(data: dict[str, Any] | None = None, *, source: str = "<sensors>") -> SensorSettings:
    """Validated :class:`SensorSettings` from a dict; bad values are a one-line InputError.

    Parameters
    ----------
    data : dict, optional
        The ``[estimator.sensors]`` table.
    source : str
        Name of the data's origin in error messages.

    Returns
    -------
    SensorSettings
        The validated settings.
    """
    return validate_section(SensorSettings, {} if data is None else data, source=source,
                            section="estimator.sensors")


_BLOCK = 1024


class SensorModel:
    """Produces the sensor readings of a true state.

    Parameters
    ----------
    settings : SensorSettings
    rng : numpy.random.Generator
        The run's seeded generator (the only source of noise).
    """

    def __init__(self, settings: SensorSettings, rng: np.random.Generator):
        if not isinstance(rng, np.random.Generator):
            raise InputError("the sensor model needs a numpy.random.Generator (seeded)")
        self.settings = settings
        self.rng = rng
        self.idx = settings.indices
        self.h = np.zeros((len(self.idx), len(STATE_NAMES)))
        self.h[np.arange(len(self.idx)), self.idx] = 1.0
        self._noise = np.empty((0, len(self.idx)))
        self._next = 0

    def _draw(self) -> np.ndarray:
        # Drawn in blocks: one generator call per _BLOCK readings instead of one per reading
        # (the call dominates the cost of a reading); the sequence is still fixed by the seed.
        if self._next >= self._noise.shape[0]:
            self._noise = self.rng.normal(0.0, self.settings.noise_std_k,
                                          size=(_BLOCK, len(self.idx)))
            self._next = 0
        self._next += 1
        return self._noise[self._next - 1]

    def read(self, x_true_c: np.ndarray) -> np.ndarray:
        """Readings of the measured states, degC (noisy and quantised)."""
        s = self.settings
        y = np.asarray(x_true_c, dtype=float)[self.idx]
        if s.noise_std_k > 0:
            y = y + self._draw()
        if s.quantisation_k > 0:
            y = np.round(y / s.quantisation_k) * s.quantisation_k
        return y
