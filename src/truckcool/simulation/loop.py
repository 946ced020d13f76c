"""The model-in-the-loop simulator: one loop for every controller.

Disturbances come at 1 Hz (a DataFrame from :func:`truckcool.vehicle.build_disturbances` or a
user's file). The plant is stepped 1 s at a time with the disturbance of each second held
(zero-order hold); a controller runs at its own sample time (a multiple of 1 s) and its command
is held until its next sample, after clipping to the actuators' physical ranges. Between two
samples of a slow controller (the NMPC's 10 s) the plant is advanced in one compiled call.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from truckcool.actuators import fan_power_w, pump_power_w
from truckcool.control.base import DISTURBANCE_NAMES, Command, Controller, Measurement
from truckcool.errors import InputError
from truckcool.estimation.base import Estimator
from truckcool.forecast import Forecast, ForecastScore, PerfectForecast
from truckcool.params import Params
from truckcool.simulation.result import SimulationResult
from truckcool.thermal import N_X, Plant


def disturbance_matrix(disturbances: pd.DataFrame) -> np.ndarray:
    """The (N, 5) disturbance array in ``DISTURBANCE_NAMES`` order, checked.

    Parameters
    ----------
    disturbances : pandas.DataFrame
        1 Hz disturbances with at least the columns of
        :data:`truckcool.control.base.DISTURBANCE_NAMES` (W, W, km/h, kg/s, degC).

    Returns
    -------
    numpy.ndarray
        Shape (N, 5), float.
    """
    missing = [c for c in ("t_s", *DISTURBANCE_NAMES) if c not in disturbances.columns]
    if missing:
        raise InputError(f"disturbances lack column(s) {', '.join(missing)}; need t_s and "
                         f"{', '.join(DISTURBANCE_NAMES)}")
    t = disturbances["t_s"].to_numpy(float)
    if len(t) < 2 or not np.allclose(np.diff(t), 1.0):
        raise InputError("disturbances must be sampled at 1 s (t_s = 0, 1, 2, ...) with at least 2 rows")
    d = disturbances[list(DISTURBANCE_NAMES)].to_numpy(float)
    if not np.all(np.isfinite(d)):
        row = int(np.argwhere(~np.isfinite(d))[0, 0])
        raise InputError(f"disturbances row {row} has a non-finite value")
    return d


def initial_state(disturbances: pd.DataFrame, x0_c=None) -> np.ndarray:
    """The run's initial state, degC.

    Default (the paper is silent): every node soaked at the ambient temperature of the first
    second, a vehicle that has stood in the heat. The same for every controller.

    Parameters
    ----------
    disturbances : pandas.DataFrame
        The run's 1 Hz disturbances (its first ``t_amb_c`` is the soak temperature).
    x0_c : array_like, optional
        Explicit [T_M, T_oil, T_aux, T_cl1, T_cl2], degC.

    Returns
    -------
    numpy.ndarray
        Shape (5,), degC.
    """
    if x0_c is not None:
        x0 = np.asarray(x0_c, dtype=float).reshape(-1)
        if x0.shape != (N_X,):
            raise InputError(f"initial state needs {N_X} temperatures [T_M, T_oil, T_aux, T_cl1, "
                             f"T_cl2], got {x0.size}")
        return x0
    return np.full(N_X, float(disturbances["t_amb_c"].iloc[0]))


def simulate(controller: Controller, disturbances: pd.DataFrame, *, params: Params | None = None,
             x0=None, plant: Plant | None = None, progress: Callable[[int, int], None] | None = None,
             estimator: Estimator | None = None, seed: int = 0,
             forecast: Forecast | None = None) -> SimulationResult:
    """Run ``controller`` against the plant over the disturbance series.

    Parameters
    ----------
    controller : Controller
        Any controller of :mod:`truckcool.control`; it is reset first.
    disturbances : pandas.DataFrame
        1 Hz series with ``t_s`` and the columns of ``DISTURBANCE_NAMES`` (``s_m`` optional,
        for distance-based metrics).
    params : Params, optional
        Plant parameters and actuator ranges (default: the paper's).
    x0 : array_like, shape (5,), optional
        Initial state, degC (default: :func:`initial_state`).
    plant : Plant, optional
        A ready plant (overrides ``params.circuit``).
    progress : callable, optional
        Called as ``progress(done_s, total_s)`` now and then.
    estimator : Estimator, optional
        If given, the controller sees the estimator's state instead of the true state (all five
        states measured exactly, as in the paper, when None).
    seed : int
        Seed of the run's random generators: the estimator's sensor noise draws from
        ``default_rng(seed)``, the forecast's errors from an independent stream of the same seed.
    forecast : Forecast, optional
        What a predictive controller is told about the disturbances ahead (default:
        :class:`~truckcool.forecast.PerfectForecast`, the paper's assumption). Every preview is
        scored against the truth (``forecast_rmse_<channel>`` in the summary).

    Returns
    -------
    SimulationResult
    """
    params = params or Params()
    plant = plant or Plant(params)
    act = params.actuators
    d = disturbance_matrix(disturbances)
    n = d.shape[0]
    n_int = n - 1
    ratio = int(round(controller.sample_time_s))
    if ratio < 1 or abs(ratio - controller.sample_time_s) > 1e-9:
        raise InputError(f"controller sample time must be a whole number of seconds, got "
                         f"{controller.sample_time_s}")
    horizon = int(controller.preview_s)
    d_pad = np.vstack([d, np.repeat(d[-1:], max(horizon, 1), axis=0)])
    x = initial_state(disturbances, x0)
    states = np.empty((n, N_X))
    states[0] = x
    cmds = np.empty((n, 2))
    controller.reset()
    if estimator is not None:
        estimator.reset(x.copy(), np.random.default_rng(seed))
    forecast = forecast or PerfectForecast()
    forecast.reset(d_pad, np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,))),
                   {"disturbances": disturbances})
    score = ForecastScore()
    cmd = Command(*act.clip_rpm(0.0, 0.0))  # least cooling until the first sample
    k_last = 0
    t_ctrl = t_plant = 0.0
    wall0 = time.perf_counter()
    step_1s = plant.stepper(1.0)
    u = np.empty(7)
    for k in range(0, n_int, ratio):
        tc = time.perf_counter()
        x_seen = x
        if estimator is not None:
            applied = np.hstack([d[k_last:k], cmds[k_last:k]])
            x_seen = np.asarray(estimator.update(x.copy(), applied), dtype=float)
            k_last = k
        preview = forecast.preview(k, horizon) if horizon else d_pad[k:k]
        if horizon:
            score.add(preview, d_pad[k:k + horizon])
        raw = controller.step(Measurement(float(k), x_seen, d[k], preview, cmd))
        cmd = Command(*act.clip_rpm(raw[0], raw[1]))
        tp = time.perf_counter()
        t_ctrl += tp - tc
        end = min(k + ratio, n_int)
        cmds[k:end] = cmd
        if end - k == 1:
            u[:5] = d[k]
            u[5:] = cmd
            states[k + 1] = step_1s(x, u)
            x = states[k + 1]
        else:
            block = np.hstack([d[k:end], np.broadcast_to(cmd, (end - k, 2))])
            xs = plant.simulate(x, block, 1.0)
            states[k + 1:end + 1] = xs[1:]
            x = xs[-1]
        t_plant += time.perf_counter() - tp
        if progress is not None and (k // ratio) % 500 == 0:
            progress(k, n_int)
    cmds[-1] = cmds[-2] if n > 1 else cmd
    if progress is not None:
        progress(n_int, n_int)
    wall = time.perf_counter() - wall0
    inputs = np.hstack([d, cmds])
    tail = time.perf_counter()
    result = SimulationResult(
        cycle=str(disturbances.attrs.get("cycle", "custom")),
        ambient_c=float(np.mean(d[:, DISTURBANCE_NAMES.index("t_amb_c")])),
        controller=controller.name,
        t_s=disturbances["t_s"].to_numpy(float),
        s_m=(disturbances["s_m"].to_numpy(float) if "s_m" in disturbances
             else np.concatenate([[0.0], np.cumsum(d[:-1, DISTURBANCE_NAMES.index("v_kmh")]
                                                   / 3.6)])),
        states_c=states, inputs=inputs,
        p_fan_w=np.asarray(fan_power_w(cmds[:, 0], params)),
        p_pump_w=np.asarray(pump_power_w(cmds[:, 1], params)),
        circuit=plant.circuit, wall_s=wall, initial_state_c=states[0].copy(),
        diagnostics={**controller.diagnostics(),
                     **(estimator.diagnostics() if estimator is not None else {}),
                     **(forecast.describe() if horizon else {"forecast": "none"}),
                     **score.summary()},
        timing_s={"controller_s": t_ctrl, "plant_s": t_plant,
                  "postprocess_s": time.perf_counter() - tail},
    )
    return result
