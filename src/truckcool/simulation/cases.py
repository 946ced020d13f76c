"""One scenario end to end: cycle + ambient + controller + config -> summary.

Owns the run configuration file (TOML: ``[circuit]``, ``[actuators]`` for the plant,
``[controller_circuit]`` for a controller model that differs from the plant, ``[nmpc]``,
``[simulation]``, ``[estimator]`` and ``[estimator.sensors]`` for ``--estimator ekf``,
``[vehicle]`` for the vehicle of the heat loads, e.g. ``m_payload_kg``), the
controller factory, and :func:`run_case`, the entry point of ``truckcool simulate`` and of
every study task.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pandas as pd
from pydantic import Field

from truckcool.control import Controller, PIController, RuleBasedController
from truckcool.errors import InputError
from truckcool.estimation import Estimator, ekf_settings, make_estimator
from truckcool.params import (
    ActuatorParams,
    CircuitParams,
    Params,
    ParamsBase,
    check_ambient_c,
    read_toml,
    validate_section,
)
from truckcool.simulation.loop import simulate
from truckcool.simulation.result import SimulationResult
from truckcool.vehicle.params import VehicleParams

ControllerKind = Literal["rb", "pi", "nmpc"]
CONTROLLER_KINDS: tuple[str, ...] = ("rb", "pi", "nmpc")


class SimulationSettings(ParamsBase):
    """``[simulation]`` table of a run configuration."""

    initial_state_c: list[float] | None = Field(
        None, description="Initial [T_M, T_oil, T_aux, T_cl1, T_cl2], degC; default: all at "
                          "the ambient temperature (soaked vehicle).")


@dataclass(frozen=True)
class RunConfig:
    """Everything a run file can set, validated."""

    params: Params
    controller_params: Params
    nmpc: dict[str, Any]
    simulation: SimulationSettings
    estimator: dict[str, Any] = field(default_factory=dict)
    """``[estimator]`` table: :class:`truckcool.estimation.EKFSettings` fields (validated)."""
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    """``[vehicle]`` table: mass, payload, resistances (paper Table 2) for the heat loads."""


SECTIONS = ("circuit", "actuators", "controller_circuit", "nmpc", "simulation", "estimator",
            "vehicle")


def load_run_config(path: str | Path | None = None, *, nmpc_overrides: dict | None = None) -> RunConfig:
    """Read and validate a run configuration file (or the defaults when ``path`` is None)."""
    data: dict[str, Any] = read_toml(path) if path is not None else {}
    source = str(path) if path is not None else "<defaults>"
    unknown = [k for k in data if k not in SECTIONS]
    if unknown:
        raise InputError(f"unknown section [{unknown[0]}]; valid sections: {', '.join(SECTIONS)}",
                         path=source)
    not_tables = [k for k in data if not isinstance(data[k], dict)]
    if not_tables:  # e.g. ``nmpc = []``: refused before any section is merged
        raise InputError(f"[{not_tables[0]}] must be a table of key = value pairs", path=source)
    circuit = validate_section(CircuitParams, data.get("circuit", {}), source=source,
                               section="circuit")
    actuators = validate_section(ActuatorParams, data.get("actuators", {}), source=source,
                                 section="actuators")
    ctrl_circuit = validate_section(CircuitParams, {**circuit.model_dump(),
                                                    **data.get("controller_circuit", {})},
                                    source=source, section="controller_circuit")
    nmpc = {**data.get("nmpc", {}), **(nmpc_overrides or {})}
    if not isinstance(nmpc, dict):
        raise InputError("[nmpc] must be a table", path=source)
    sim = validate_section(SimulationSettings, data.get("simulation", {}), source=source,
                           section="simulation")
    if nmpc:
        _nmpc_config(nmpc, source)  # validate early: a typo fails before any simulation
    estimator = data.get("estimator", {})
    ekf_settings(estimator, source=source)  # validate early, like [nmpc]
    vehicle = validate_section(VehicleParams, data.get("vehicle", {}), source=source,
                               section="vehicle")
    return RunConfig(Params(circuit=circuit, actuators=actuators),
                     Params(circuit=ctrl_circuit, actuators=actuators), nmpc, sim, estimator,
                     vehicle)


def _nmpc_module():
    try:
        from truckcool.control import nmpc
    except ImportError as err:  # pragma: no cover - only while the NMPC is absent
        raise InputError(f"the NMPC controller is not available in this build ({err})") from None
    return nmpc


def _nmpc_config(table: dict, source: str):
    nmpc = _nmpc_module()
    return validate_section(nmpc.NMPCConfig, table, source=source, section="nmpc")


def make_controller(kind: str, config: RunConfig) -> Controller:
    """The controller named ``kind`` ("rb", "pi", "nmpc") set up from ``config``."""
    if kind == "rb":
        return RuleBasedController()
    if kind == "pi":
        return PIController()
    if kind == "nmpc":
        nmpc = _nmpc_module()
        return nmpc.NMPCController(_nmpc_config(config.nmpc, "[nmpc]"), config.controller_params)
    raise InputError(f"unknown controller '{kind}'; choose one of {', '.join(CONTROLLER_KINDS)}")


@dataclass
class CaseResult:
    """Outcome of :func:`run_case`: the summary, and the time series if asked for."""

    summary: dict[str, Any]
    timeseries: pd.DataFrame | None
    result: SimulationResult
    estimator: Estimator | None = None
    """The run's state estimator (its ``history`` / ``to_pandas()``), None without one."""


def run_case(cycle: str, ambient_c: float, controller: str, *, cycles_dir=None,
             nmpc: dict | None = None, params_file: str | Path | None = None,
             duration_s: float | None = None, keep_timeseries: bool = False,
             progress=None, estimator: str | None = None, sensor_noise_k: float | None = None,
             seed: int = 0, allow_implausible: bool = False) -> CaseResult:
    """Build the disturbances of ``cycle`` at ``ambient_c`` and run ``controller`` on them.

    Parameters
    ----------
    cycle : str
        A named cycle (``selv-like``, ``vecto-long-haul``, ...) or a path to a cycle file.
    ambient_c : float
        Constant ambient temperature, degC, within :data:`truckcool.params.AMBIENT_RANGE_C`.
    controller : {"rb", "pi", "nmpc"}
    cycles_dir : path, optional
        Folder of the VECTO cycles (else ``TRUCKCOOL_CYCLES_DIR``).
    nmpc : dict, optional
        NMPC settings overriding the config file's ``[nmpc]`` table.
    params_file : path, optional
        A run configuration TOML (see :func:`load_run_config`).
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
    allow_implausible : bool
        Let the cycle plausibility warnings pass (CLI ``--force``, see
        :func:`truckcool.cycles.readers.check_plausible`).
    """
    t0 = time.perf_counter()
    ambient_c = check_ambient_c(ambient_c)
    if duration_s is not None and not duration_s >= 2:  # also refuses NaN
        raise InputError(f"duration must be at least 2 s, got {duration_s}")
    config = load_run_config(params_file, nmpc_overrides=nmpc)
    ctrl = make_controller(controller, config)
    est = make_estimator(estimator, config.controller_params, sensor_noise_k=sensor_noise_k,
                         settings=config.estimator)
    from truckcool.cycles import load_cycle
    from truckcool.vehicle import build_disturbances
    cyc = load_cycle(cycle, cycles_dir, allow_implausible=allow_implausible)
    dist = build_disturbances(cyc, ambient_c, vehicle_params=config.vehicle)
    if duration_s is not None:
        length_s = float(dist["t_s"].iloc[-1])
        if duration_s > length_s + 1.0:  # 1 s: the 1 Hz sampling of the drive
            raise InputError(f"duration {duration_s:g} s is longer than cycle '{cyc.name}' "
                             f"({length_s:g} s as driven); give at most {length_s:g} s or "
                             f"leave it out")
        attrs = dict(dist.attrs)
        dist = dist[dist["t_s"] <= duration_s].reset_index(drop=True)
        dist.attrs.update(attrs)
    t_dist = time.perf_counter() - t0
    result = simulate(ctrl, dist, params=config.params, x0=config.simulation.initial_state_c,
                      progress=progress, estimator=est, seed=seed)
    result.wall_s = time.perf_counter() - t0
    result.timing_s["disturbances_s"] = t_dist
    summary = result.summary
    return CaseResult(summary, result.to_pandas() if keep_timeseries else None, result, est)
