"""One scenario end to end: cycle + ambient + controller + config -> summary.

Owns the controller factory (:func:`make_controller`) and :func:`run_case`, the entry point of
``truckcool simulate`` and of every study task. The run configuration it reads is defined in
:mod:`truckcool.simulation.config`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from truckcool.control import Controller, PIController, RuleBasedController
from truckcool.errors import InputError
from truckcool.estimation import Estimator, make_estimator
from truckcool.forecast import ForecastSettings, make_forecast
from truckcool.params import check_ambient_c, validate_section
from truckcool.simulation.config import (
    CONTROLLER_KINDS,
    RunConfig,
    SimulationSettings,
    load_run_config,
)
from truckcool.simulation.loop import simulate
from truckcool.simulation.result import SimulationResult

__all__ = ["CONTROLLER_KINDS", "CaseResult", "RunConfig", "SimulationSettings",
           "load_run_config", "make_controller", "optimum_controller", "run_case",
           "with_forecast"]


def make_controller(kind: str, config: RunConfig | None = None, *,
                    disturbances: pd.DataFrame | None = None) -> Controller:
    """The controller named ``kind`` (one of :data:`CONTROLLER_KINDS`) set up from ``config``.

    Every controller takes its settings from its own table (``[rule_based]``, ``[pi]``,
    ``[nmpc]``) and its limits and rated speeds from ``[actuators]``, the one owner of the
    actuator ranges; the NMPC predicts with the controller's model (``[controller_circuit]``).
    ``"optimum"`` solves the whole-cycle OCP of ``disturbances`` (the run's 1 Hz series, which
    it needs) with the plant's model and returns the controller that replays it
    (:func:`optimum_controller`).
    """
    config = config or RunConfig()
    if kind == "optimum":
        if disturbances is None:
            raise ValueError("the optimum needs the run's disturbances")
        return optimum_controller(disturbances, config)
    if kind == "rb":
        return RuleBasedController(config.rule_based, config.actuators)
    if kind == "pi":
        return PIController(config.pi, config.actuators)
    if kind == "pi-tuned":
        from truckcool.control.tuned_pi import TunedPIController

        return TunedPIController(config.pi_tuned, config.controller_params)
    if kind == "nmpc":
        from truckcool.control.nmpc import NMPCController  # CasADi build on first use

        return NMPCController(config.nmpc, config.controller_params)
    raise InputError(f"unknown controller '{kind}'; choose one of {', '.join(CONTROLLER_KINDS)}")


def optimum_controller(disturbances: pd.DataFrame, config: RunConfig) -> Controller:
    """The whole-cycle optimum of a run, solved and ready to replay.

    The start point is a closed-loop run of ``[optimum] warm_start`` on the same disturbances
    and initial state (its 10 s commands; states simulated from them), or mid-range moves.
    The problem is ``[nmpc]``'s (weights, reference, T_s, rate limits) on the plant's model.

    Parameters
    ----------
    disturbances : pandas.DataFrame
        The run's 1 Hz disturbances (known in full: the optimum has perfect knowledge).
    config : RunConfig
        The run configuration (``[nmpc]``, ``[optimum]``, the plant's ``[circuit]``).

    Returns
    -------
    Controller
        An open-loop controller replaying the optimal moves.

    Raises
    ------
    truckcool.control.nmpc.solvers.SolveError
        IPOPT did not converge: an unconverged solve is an error, never a result.
    """
    from truckcool.control.optimum import plan_optimum, sampled_moves
    from truckcool.simulation.loop import disturbance_matrix, initial_state

    settings = config.optimum
    x0 = initial_state(disturbances, config.simulation.initial_state_c)
    guess = None
    if settings.warm_start != "middle":
        warm = simulate(make_controller(settings.warm_start, config), disturbances,
                        params=config.params, x0=x0)
        guess = sampled_moves(warm.inputs[:, 5:7], config.nmpc.ts_s)
    return plan_optimum(disturbance_matrix(disturbances), x0, config.nmpc, config.params,
                        guess_moves_rpm=guess, tol=settings.ipopt_tol,
                        max_iter=settings.ipopt_max_iter, hessian=settings.hessian,
                        threads=settings.threads)


@dataclass
class CaseResult:
    """Outcome of :func:`run_case`: the summary, and the time series if asked for."""

    summary: dict[str, Any]
    timeseries: pd.DataFrame | None
    result: SimulationResult
    estimator: Estimator | None = None
    """The run's state estimator (its ``history`` / ``to_pandas()``), None without one."""


def with_forecast(config: RunConfig, forecast: dict[str, Any] | None) -> RunConfig:
    """``config`` with the ``[forecast]`` settings ``forecast`` over its own (the CLI's
    ``--forecast`` / ``--forecast-error``); ``config`` itself when ``forecast`` is empty."""
    if not forecast:
        return config
    return replace(config, forecast=validate_section(
        ForecastSettings, {**config.forecast.model_dump(), **forecast}, source="--forecast",
        section="forecast"))


def run_case(cycle: str, ambient_c: float, controller: str, *, cycles_dir=None,
             nmpc: dict | None = None, params_file: str | Path | None = None,
             duration_s: float | None = None, keep_timeseries: bool = False,
             progress=None, estimator: str | None = None, sensor_noise_k: float | None = None,
             seed: int = 0, config: RunConfig | None = None,
             forecast: dict[str, Any] | None = None,
             disturbances: str | Path | pd.DataFrame | None = None,
             allow_implausible: bool = False, dialect=None, mapping: dict | None = None,
             weather=None, plant=None) -> CaseResult:
    """Build the disturbances of ``cycle`` at ``ambient_c`` and run ``controller`` on them.

    Parameters
    ----------
    cycle : str
        A named cycle (``selv-like``, ``vecto-long-haul``, ...) or a path to a cycle file.
    ambient_c : float or None
        Constant ambient temperature, degC, within :data:`truckcool.params.AMBIENT_RANGE_C`;
        None with ``weather`` or ``disturbances`` (their own ambient). A cycle file with a
        ``t_amb_c`` column uses that column instead.
    controller : {"rb", "pi", "pi-tuned", "nmpc", "optimum"}
        ``"optimum"``: the whole-cycle optimum (solved first, then replayed; the cycle's
        forecast and an estimator do not change it).
    cycles_dir : path, optional
        Folder of the VECTO cycles (else ``TRUCKCOOL_CYCLES_DIR``).
    nmpc : dict, optional
        NMPC settings overriding the config file's ``[nmpc]`` table.
    params_file : path, optional
        A run configuration TOML (see :mod:`truckcool.simulation.config`).
    duration_s : float, optional
        Keep only the first ``duration_s`` seconds of the cycle (at least 2 s, at most the
        cycle's length as driven).
    keep_timeseries : bool
        Return the 1 Hz time series as a DataFrame too.
    progress : callable, optional
        ``progress(done_s, total_s)``.
    estimator : {None, "none", "ekf"}
        State estimator between plant and controller (:mod:`truckcool.estimation`); None or
        "none": the controller sees the true state (paper 3.15). The EKF runs on the
        controller's model (``[controller_circuit]``) with the config file's ``[estimator]``
        settings (default sensors T_cl1, T_cl2).
    sensor_noise_k : float, optional
        White noise standard deviation of the estimator's sensors, K (default 0.3).
    seed : int
        Seed of the run's random generator (sensor noise).
    config : RunConfig, optional
        An already validated run configuration, instead of ``params_file`` (a study task
        builds it from the shipped file content and the scenario's overrides).
    forecast : dict, optional
        ``[forecast]`` settings over the config's (``{"kind": "noisy", "error": 0.1}``).
    disturbances : path or DataFrame, optional
        Measured or logged 1 Hz disturbances to run on instead of the cycle's
        (:func:`truckcool.simulation.disturbance_file.read_disturbances`); ``cycle`` is then
        ignored and ``ambient_c`` fills a missing ``t_amb_c`` column (None: the file's).
    allow_implausible : bool
        Let the cycle plausibility warnings pass (CLI ``--force``, see
        :func:`truckcool.cycles.readers.check_plausible`).
    dialect : truckcool.tabular.Dialect, optional
        Separator, decimal mark, encoding of the cycle, weather or disturbance file (else
        detected).
    mapping : dict, optional
        Column names of a cycle file read as cycle columns (``{"Speed": "v_kmh"}``).
    weather : path or truckcool.cycles.weather.AmbientProfile, optional
        Ambient over time or distance (:func:`truckcool.cycles.weather.read_weather`); it, or
        a ``t_amb_c`` column of the cycle file, drives the ambient instead of ``ambient_c``
        (which may then be None).
    plant : Plant or FMUPlant, optional
        The plant to run instead of :class:`truckcool.thermal.Plant` on the config's circuit
        (e.g. a user's FMU, :class:`truckcool.export.plant_fmu.FMUPlant`).
    """
    t0 = time.perf_counter()
    if ambient_c is not None:  # else the weather, the cycle's or the disturbance file's own
        ambient_c = check_ambient_c(ambient_c)
    if weather is not None and disturbances is not None:
        raise InputError("a disturbance file has its own ambient (t_amb_c): drop the weather "
                         "file")
    if duration_s is not None and not duration_s >= 2:  # also refuses NaN
        raise InputError(f"duration must be at least 2 s, got {duration_s}")
    if config is None:
        config = load_run_config(params_file, nmpc_overrides=nmpc)
    elif params_file is not None or nmpc:
        raise ValueError("give either config or params_file/nmpc, not both")
    config = with_forecast(config, forecast)
    ctrl = make_controller(controller, config) if controller != "optimum" else None
    est = make_estimator(estimator, config.controller_params, sensor_noise_k=sensor_noise_k,
                         settings=config.estimator)
    if disturbances is None:
        from truckcool.cycles import load_cycle
        from truckcool.vehicle import build_disturbances

        cyc = load_cycle(cycle, cycles_dir, allow_implausible=allow_implausible,
                         dialect=dialect, mapping=mapping)
        if isinstance(weather, (str, Path)):
            from truckcool.cycles.weather import read_weather

            weather = read_weather(weather, dialect)
        dist = build_disturbances(cyc, ambient_c, vehicle_params=config.vehicle,
                                  weather=weather, duration_s=duration_s)
    elif isinstance(disturbances, pd.DataFrame):
        dist = disturbances
    else:
        from truckcool.simulation.disturbance_file import read_disturbances

        dist = read_disturbances(disturbances, ambient_c, dialect=dialect)
    if duration_s is not None:
        length_s = float(dist["t_s"].iloc[-1])
        if duration_s > length_s + 1.0:  # 1 s: the 1 Hz sampling of the drive
            raise InputError(f"duration {duration_s:g} s is longer than cycle "
                             f"'{dist.attrs.get('cycle', cycle)}' "
                             f"({length_s:g} s as driven); give at most {length_s:g} s or "
                             f"leave it out")
        attrs = dict(dist.attrs)
        dist = dist[dist["t_s"] <= duration_s].reset_index(drop=True)
        dist.attrs.update(attrs)
    t_dist = time.perf_counter() - t0
    if ctrl is None:  # the optimum is solved for this run's disturbances
        ctrl = make_controller(controller, config, disturbances=dist)
    result = simulate(ctrl, dist, params=config.params, x0=config.simulation.initial_state_c,
                      progress=progress, estimator=est, seed=seed, plant=plant,
                      forecast=make_forecast(config.forecast, vehicle_params=config.vehicle))
    result.wall_s = time.perf_counter() - t0
    result.timing_s["disturbances_s"] = t_dist
    n = config.nmpc
    summary = {**result.summary,
               **result.cost_terms(k1=n.k1, k2=n.k2, t_ref_c=n.t_ref_c, ts_s=n.ts_s)}
    return CaseResult(summary, result.to_pandas() if keep_timeseries else None, result, est)
