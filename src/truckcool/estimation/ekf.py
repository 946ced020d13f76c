"""Discrete extended Kalman filter of the MT circuit on the shared CasADi model.

Prediction: the plant's own 4th-order Rosenbrock 1 s step
(:func:`truckcool.thermal.integrator.substeps_expr` on :func:`truckcool.thermal.model`), one per
applied 1 s input, with its exact state Jacobian ``F = d x_next / d x`` from CasADi's
algorithmic differentiation in the same compiled function (called through
:class:`truckcool.buffered.BufferedFunction`). Covariance
``P <- F P F^T + Q dt``. Correction with the sensor model (:mod:`.sensors`) in Joseph form,
``P <- (I - K H) P (I - K H)^T + K R K^T``, which keeps P symmetric positive definite where the
textbook ``(I - K H) P`` loses symmetry to rounding. The filter's parameters may differ from
the plant's (model mismatch); by default the run configuration gives it the controller's model.
"""

from __future__ import annotations

import time
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd
from pydantic import Field, field_validator

from truckcool.buffered import BufferedFunction
from truckcool.codegen import compiled
from truckcool.errors import InputError
from truckcool.estimation.base import Estimator
from truckcool.estimation.sensors import R_FLOOR_K, SensorModel, SensorSettings, sensor_settings
from truckcool.params import CircuitParams, Params, ParamsBase, quantity, validate_section
from truckcool.thermal import N_U, N_X, STATE_NAMES, model
from truckcool.thermal.integrator import substeps_expr

EKF_SOURCE = "engineering assumption (see the field's description)"

DEFAULT_PROCESS_NOISE_K2_PER_S = (4e-5, 1e-2, 4e-3, 3e-3, 3e-2)
"""Process noise spectral density per state, K^2/s: q_i = (sigma_Q_i / C_i)^2 * 2 tau_i, the
heat-flow uncertainty sigma_Q_i of each node over its heat capacity C_i, as white noise of
correlation time tau_i.
T_M: 10 % of a 7 kW motor loss on 844 kJ/K (8.3e-4 K/s), tau 30 s (a driving event);
T_oil: fast node (time constant ~1 s) whose PHX coefficients carry the identification's
uncertainty, 1e-2; T_aux: 10 % of a 19 kW auxiliary load on 225 kJ/K (8.4e-3 K/s), tau 60 s;
T_cl1: 5 % of ~25 kW through 73 kJ/K (0.017 K/s), tau 10 s; T_cl2: 5 % of the radiator's
~25 kW through 16 kJ/K (0.077 K/s), tau 5 s (the radiator node's time constant)."""


class EKFSettings(ParamsBase):
    """Settings of :class:`ExtendedKalmanFilter` (sensors, initial guess, noise)."""

    sensors: SensorSettings = Field(default_factory=SensorSettings,
                                    description="The sensors the filter reads (and simulates).")
    initial_state_c: tuple[float, ...] | None = Field(
        None, description="Initial estimate [T_M, T_oil, T_aux, T_cl1, T_cl2], degC. Default: "
                          "the measured states at their first reading, every unmeasured state "
                          "at the first T_cl1 reading (a vehicle that has stood long enough for "
                          "the circuit to equalise; the mean reading if T_cl1 is not measured).")
    initial_std_k: float = quantity(
        5.0, "K", EKF_SOURCE,
        "Initial standard deviation of every unmeasured state (measured states start with "
        "the sensor's). 5 K: a motor up to 10 K (2 sigma) off its coolant after a short stop. "
        "A trade-off: at a soaked start (guess right) a larger value lets the first noisy "
        "readings move the unobserved states further (worst of 4 seeds on selv-like: T_aux "
        "off by 12.5 K with 10 K, 5.7 K with 5 K, 2.7 K with 3 K), a smaller one slows "
        "recovery from a wrong guess (10 K wrong T_M, T_oil under 1 K after 36-71 s, 43-87 s, "
        "62-148 s).", gt=0.0)
    process_noise_k2_per_s: tuple[float, ...] = Field(
        DEFAULT_PROCESS_NOISE_K2_PER_S,
        description="Process noise spectral density per state [T_M, T_oil, T_aux, T_cl1, "
                    "T_cl2], K^2/s (rationale: DEFAULT_PROCESS_NOISE_K2_PER_S).")
    measurement_std_k: float | None = Field(
        None, description="Measurement standard deviation the filter assumes, K. Default: the "
                          "sensors' noise and quantisation, sqrt(sigma^2 + step^2/12), at least "
                          f"{R_FLOOR_K} K.")
    settle_time_s: float = quantity(
        600.0, "s", EKF_SOURCE,
        "Time after which the max-error diagnostics count: an initial error decays at least "
        "with the motor-oil time constant (192 s) while the oil flows; ln(10 K / 0.5 K) * "
        "192 s = 575 s.", ge=0.0)

    @field_validator("initial_state_c", "process_noise_k2_per_s", mode="before")
    @classmethod
    def _as_tuple(cls, v: Any) -> Any:
        return tuple(v) if isinstance(v, list) else v

    @field_validator("initial_state_c")
    @classmethod
    def _five_states(cls, v):
        if v is not None and (len(v) != N_X or not np.all(np.isfinite(v))):
            raise ValueError(f"needs {N_X} finite temperatures [T_M, T_oil, T_aux, T_cl1, T_cl2]")
        return v

    @field_validator("process_noise_k2_per_s")
    @classmethod
    def _process_noise(cls, v):
        if len(v) != N_X:
            raise ValueError(f"needs {N_X} values, one per state")
        if not all(np.isfinite(q) and q >= 0 for q in v):
            raise ValueError("process noise must be finite and >= 0 K^2/s")
        return v

    @field_validator("measurement_std_k")
    @classmethod
    def _measurement_std(cls, v):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError("must be a finite standard deviation > 0 K")
        return v

    @property
    def r_std_k(self) -> float:
        """Measurement standard deviation the filter uses, K."""
        if self.measurement_std_k is not None:
            return float(self.measurement_std_k)
        return max(self.sensors.effective_std_k, R_FLOOR_K)


def ekf_settings(data: dict[str, Any] | None = None, *, source: str = "<estimator>") -> EKFSettings:
    """Validated :class:`EKFSettings` from a (nested) dict; bad values are a one-line InputError.

    Parameters
    ----------
    data : dict, optional
        The ``[estimator]`` table (with its ``sensors`` sub-table).
    source : str
        Name of the data's origin in error messages.

    Returns
    -------
    EKFSettings
        The validated settings.
    """
    data = {} if data is None else data
    if isinstance(data, dict) and isinstance(data.get("sensors"), dict):
        # validated on its own so that a typo there is matched against the sensor keys
        data = {**data, "sensors": sensor_settings(data["sensors"], source=source)}
    return validate_section(EKFSettings, data, source=source, section="estimator")


@lru_cache(maxsize=1)
def _step_with_jacobian_sx() -> ca.Function:
    x = ca.SX.sym("x", N_X)
    u = ca.SX.sym("u", N_U)
    p = ca.SX.sym("p", model().p.numel())
    x_next = substeps_expr(x, u, p, 1.0, 1)
    jac = ca.densify(ca.jacobian(x_next, x))
    return ca.Function("ekf_step_1s", [x, u, p], [x_next, jac], ["x", "u", "p"], ["x_next", "F"])


@lru_cache(maxsize=1)
def step_with_jacobian() -> ca.Function:
    """Compiled ``F(x, u, p) -> (x_next, dx_next/dx)`` of one 1 s Rosenbrock step."""
    return compiled(_step_with_jacobian_sx())


@lru_cache(maxsize=1)
def _predict_sx() -> ca.Function:
    x = ca.SX.sym("x", N_X)
    pc = ca.SX.sym("P", N_X, N_X)
    u = ca.SX.sym("u", N_U)
    p = ca.SX.sym("p", model().p.numel())
    q = ca.SX.sym("q", N_X)
    x_next, f = _step_with_jacobian_sx()(x, u, p)
    p_next = f @ pc @ f.T + ca.diag(q)
    p_next = 0.5 * (p_next + p_next.T)
    return ca.Function("ekf_predict_1s", [x, pc, u, p, q], [x_next, ca.densify(p_next)],
                       ["x", "P", "u", "p", "q"], ["x_next", "P_next"])


@lru_cache(maxsize=1)
def predict_function() -> ca.Function:
    """Compiled EKF prediction over 1 s: ``(x, P, u, p, q) -> (x_next, F P F^T + diag(q))``.

    The step and its Jacobian are those of :func:`step_with_jacobian` (inlined), so the
    covariance propagation runs in the same native call instead of numpy's small-matrix calls.
    """
    return compiled(_predict_sx())


@lru_cache(maxsize=32)
def _correct_sx(indices: tuple[int, ...]) -> ca.Function:
    n_y = len(indices)
    h = np.zeros((n_y, N_X))
    h[np.arange(n_y), list(indices)] = 1.0
    h = ca.DM(h)
    x = ca.SX.sym("x", N_X)
    pc = ca.SX.sym("P", N_X, N_X)
    y = ca.SX.sym("y", n_y)
    r = ca.SX.sym("r")
    s = h @ pc @ h.T + r * ca.DM.eye(n_y)
    s_inv = ca.inv(s)
    k = pc @ h.T @ s_inv
    e = y - h @ x
    x_new = x + k @ e
    a = ca.DM.eye(N_X) - k @ h
    p_new = a @ pc @ a.T + r * (k @ k.T)
    p_new = 0.5 * (p_new + p_new.T)
    name = "ekf_correct_" + "".join(str(i) for i in indices)
    return ca.Function(name, [x, pc, y, r], [x_new, ca.densify(p_new), e.T @ s_inv @ e],
                       ["x", "P", "y", "r"], ["x_new", "P_new", "nis"])


@lru_cache(maxsize=32)
def correct_function(indices: tuple[int, ...]) -> ca.Function:
    """Compiled Joseph-form correction for the sensors at ``indices``:
    ``(x, P, y, r) -> (x + K e, (I - K H) P (I - K H)^T + r K K^T, e^T S^-1 e)`` with the
    innovation ``e = y - H x`` and its covariance ``S = H P H^T + r I``; the last output is the
    normalised innovation squared (NIS), whose mean is the number of sensors for a consistent
    filter."""
    return compiled(_correct_sx(indices))


def step_jacobian_stepper(p: np.ndarray):
    """Fast repeated 1 s steps with their Jacobian: ``stepper(x, u) -> (x_next, F)``.

    The parameter vector ``p`` is bound once (:class:`truckcool.buffered.BufferedFunction`);
    both results are views of buffers the next call overwrites.

    Parameters
    ----------
    p : numpy.ndarray
        Circuit parameter vector (:meth:`truckcool.params.ParamsBase.to_vector`).

    Returns
    -------
    callable
        ``stepper(x, u) -> (x_next, F)``: the state after 1 s (degC) and d x_next / d x.
    """
    call = BufferedFunction(_step_with_jacobian_sx(), {2: p})

    def stepper(x, u) -> tuple[np.ndarray, np.ndarray]:
        call(x, u)
        return call.outputs[0], call.matrix(1)
    return stepper


class ExtendedKalmanFilter(Estimator):
    """EKF of the five circuit temperatures from the sensors of :class:`SensorSettings`.

    Parameters
    ----------
    settings : EKFSettings, optional
    params : Params or CircuitParams, optional
        The filter's model (default: the paper's Appendix A); may differ from the plant's.
    """

    name = "ekf"

    def __init__(self, settings: EKFSettings | None = None,
                 params: Params | CircuitParams | None = None):
        self.settings = settings or EKFSettings()
        if isinstance(params, Params):
            params = params.circuit
        self.circuit = params or CircuitParams()
        self._r_var = self.settings.r_std_k**2
        self._predict_call = BufferedFunction(_predict_sx(), {
            3: self.circuit.to_vector(),
            4: np.asarray(self.settings.process_noise_k2_per_s, dtype=float)})
        self._correct_call = BufferedFunction(
            _correct_sx(tuple(self.settings.sensors.indices)), {3: np.array([self._r_var])})
        self._sensors: SensorModel | None = None

    # -- the Estimator interface -------------------------------------------------------------
    def reset(self, x0_c: np.ndarray, rng: np.random.Generator) -> None:
        """Start a run: the truth ``x0_c`` is not used (the filter starts from its own guess)."""
        self._sensors = SensorModel(self.settings.sensors, rng)
        self._h = self._sensors.h
        self.x_hat = np.full(N_X, np.nan)
        self.p = np.full((N_X, N_X), np.nan)
        self._t_s = 0.0
        self._started = False
        self._log_t: list[float] = []
        self._log_x: list[np.ndarray] = []
        self._log_truth: list[np.ndarray] = []
        self._log_std: list[np.ndarray] = []
        self._log_y: list[np.ndarray] = []
        self._update_s: list[float] = []
        self._nis_sum = 0.0
        self._n_corrections = 0

    def update(self, x_true_c: np.ndarray, inputs_since_last: np.ndarray) -> np.ndarray:
        if self._sensors is None:
            raise RuntimeError("call reset() before update()")
        t0 = time.perf_counter()
        inputs = np.asarray(inputs_since_last, dtype=float).reshape(-1, N_U)
        if self._started:
            for u in inputs:
                self._predict(u)
        self._t_s += inputs.shape[0]
        y = self._sensors.read(x_true_c)
        if self._started:
            self._correct(y)
        else:
            self._initialise(y)
        self._update_s.append(time.perf_counter() - t0)
        self._log_t.append(self._t_s)
        self._log_x.append(self.x_hat.copy())
        self._log_truth.append(np.asarray(x_true_c, dtype=float).copy())
        self._log_std.append(np.sqrt(np.diag(self.p)))
        self._log_y.append(y)
        return self.x_hat.copy()

    # -- filter steps ------------------------------------------------------------------------
    def _initialise(self, y: np.ndarray) -> None:
        s = self.settings
        idx = self._sensors.idx
        if s.initial_state_c is not None:
            self.x_hat = np.asarray(s.initial_state_c, dtype=float).copy()
        else:
            names = s.sensors.measured
            guess = y[names.index("t_cl1_c")] if "t_cl1_c" in names else float(np.mean(y))
            self.x_hat = np.full(N_X, float(guess))
            self.x_hat[idx] = y
        var = np.full(N_X, s.initial_std_k**2)
        var[idx] = self._r_var
        self.p = np.diag(var)
        self._started = True

    def _predict(self, u: np.ndarray) -> None:
        # outputs are buffer views the next call overwrites: copy; P is symmetric, so the
        # column-major output needs no transpose
        x_next, p_next = self._predict_call(self.x_hat, self.p, u)
        self.x_hat = x_next.copy()
        self.p = p_next.reshape(N_X, N_X).copy()

    def _correct(self, y: np.ndarray) -> None:
        x_new, p_new, nis = self._correct_call(self.x_hat, self.p, y)
        self.x_hat = x_new.copy()
        self.p = p_new.reshape(N_X, N_X).copy()
        self._nis_sum += float(nis[0])
        self._n_corrections += 1

    # -- results -----------------------------------------------------------------------------
    @property
    def history(self) -> dict[str, np.ndarray]:
        """Per sample: ``t_s``, ``estimate_c`` (n, 5), ``truth_c`` (n, 5), ``std_k`` (n, 5)
        (square root of the covariance diagonal), ``reading_c`` (n, n_sensors)."""
        return {"t_s": np.asarray(self._log_t), "estimate_c": np.asarray(self._log_x),
                "truth_c": np.asarray(self._log_truth), "std_k": np.asarray(self._log_std),
                "reading_c": np.asarray(self._log_y)}

    def to_pandas(self) -> pd.DataFrame:
        """One row per controller sample: ``t_s``, per state (``t_m``, ...) ``<state>_est_c``,
        ``<state>_std_k`` and ``<state>_true_c``, and the readings ``<state>_reading_c``."""
        h = self.history
        cols: dict[str, np.ndarray] = {"t_s": h["t_s"]}
        for i, name in enumerate(STATE_NAMES):
            base = name.removesuffix("_c")
            cols[f"{base}_est_c"] = h["estimate_c"][:, i]
            cols[f"{base}_std_k"] = h["std_k"][:, i]
            cols[f"{base}_true_c"] = h["truth_c"][:, i]
        for j, name in enumerate(self.settings.sensors.measured):
            cols[f"{name.removesuffix('_c')}_reading_c"] = h["reading_c"][:, j]
        return pd.DataFrame(cols)

    def diagnostics(self) -> dict[str, Any]:
        """``estimator``, sensors, per state ``est_rmse_<state>`` (whole run) and
        ``est_max_err_<state>`` (max abs error after ``settle_time_s``), K; ``est_nis_mean``
        (mean normalised innovation squared: about the number of sensors when the assumed
        noise matches, below it when the filter is conservative); update timing."""
        if not self._log_x:
            return {"estimator": self.name}
        h = self.history
        err = h["estimate_c"] - h["truth_c"]
        late = h["t_s"] >= self.settings.settle_time_s
        out: dict[str, Any] = {
            "estimator": self.name,
            "est_sensors": list(self.settings.sensors.measured),
            "est_sensor_noise_k": self.settings.sensors.noise_std_k,
            "est_settle_time_s": self.settings.settle_time_s,
        }
        for i, name in enumerate(STATE_NAMES):
            out[f"est_rmse_{name.removesuffix('_c')}_k"] = float(np.sqrt(np.mean(err[:, i] ** 2)))
        for i, name in enumerate(STATE_NAMES):
            # None (JSON null) when the run ends before the settling time
            out[f"est_max_err_{name.removesuffix('_c')}_k"] = (float(np.max(np.abs(err[late, i]))) if late.any()
                                          else None)
        out["est_nis_mean"] = (self._nis_sum / self._n_corrections if self._n_corrections
                               else None)
        ms = 1e3 * np.asarray(self._update_s)
        out["est_update_ms_p50"] = float(np.median(ms))
        out["est_update_ms_p99"] = float(np.percentile(ms, 99))
        return out


ESTIMATOR_KINDS: tuple[str, ...] = ("none", "ekf")


def check_kind(kind: str | None) -> str:
    """The estimator kind, validated ("none" or "ekf").

    Parameters
    ----------
    kind : str or None
        ``None``, ``"none"`` or ``"ekf"``.

    Returns
    -------
    str
        ``"none"`` or ``"ekf"``.

    Raises
    ------
    InputError
        Any other name.
    """
    kind = "none" if kind is None else str(kind)
    if kind not in ESTIMATOR_KINDS:
        raise InputError(f"unknown estimator '{kind}'; choose one of {', '.join(ESTIMATOR_KINDS)}")
    return kind


def make_estimator(kind: str | None, params: Params | CircuitParams | None = None, *,
                   sensor_noise_k: float | None = None,
                   settings: EKFSettings | dict[str, Any] | None = None) -> Estimator | None:
    """The estimator named ``kind`` (None for "none"), with the filter model ``params``.

    Parameters
    ----------
    kind : {None, "none", "ekf"}
        The estimator; None and "none" give no estimator (the controller sees the state).
    params : Params or CircuitParams, optional
        The filter's model (``run_case`` passes the controller's model).
    sensor_noise_k : float, optional
        The sensors' white-noise standard deviation, K, over the settings'.
    settings : EKFSettings or dict, optional
        The ``[estimator]`` table. Bad values are a one-line InputError.

    Returns
    -------
    Estimator or None
        The filter, or None for no estimator.
    """
    kind = check_kind(kind)
    if kind == "none":
        return None
    if isinstance(settings, EKFSettings):
        if sensor_noise_k is None:
            return ExtendedKalmanFilter(settings, params)
        settings = settings.model_dump()
    data = dict(settings or {})
    if sensor_noise_k is not None:
        data["sensors"] = {**dict(data.get("sensors", {})), "noise_std_k": float(sensor_noise_k)}
    return ExtendedKalmanFilter(ekf_settings(data), params)
