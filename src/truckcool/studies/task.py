"""The unit of work a worker runs: one scenario through ``simulation.run_case``.

:func:`execute` runs in a worker process (local pool or Dask worker). It never raises for a
failing simulation: the error and its traceback come back in the :class:`Outcome`, so one bad
scenario cannot stop the others. Only the submitting process writes to the study directory.

A worker whose truckcool code differs from the submitting process's (a Dask worker on a machine
with another checkout) refuses the task: its result would be stored under a fingerprint that
does not describe it.
"""

from __future__ import annotations

import math
import os
import socket
import tempfile
import time
import traceback
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from truckcool.cycles.library import CYCLE_NAMES
from truckcool.studies.scenario import Scenario, ScenarioInputs, code_fingerprint

TIMESERIES_COLUMNS = ("t_s", "s_m", "t_cl1_c", "t_cl2_c", "t_aux_c", "t_m_c", "t_oil_c",
                      "n_fan_rpm", "n_pump_rpm", "v_kmh", "q_loss_m_w", "q_loss_aux_w",
                      "p_fan_w", "p_pump_w", "e_cs_cum_kwh")
"""Columns kept from a run's time series (those present): enough to redraw Figs. 12-14 and the
HTML report (speed, heat load, actuator powers). ``e_cs_cum_kwh`` is integrated at 1 Hz before
decimation, so its last row is the run's E_CS however coarsely the powers are kept."""

MAX_TIMESERIES_ROWS = 4000
"""Decimation target: ~4000 points draw a 9.7 h cycle without visible aliasing of T_cl1."""


@dataclass(frozen=True)
class Task:
    """A scenario and its fingerprint, shipped to a worker (its inputs travel separately).

    ``code_sha256`` is the submitting process's :func:`~truckcool.studies.scenario.code_fingerprint` (part of ``fingerprint``); the worker checks that it runs the same code.
    Empty skips the check.
    """

    scenario: Scenario
    fingerprint: str
    keep_timeseries: bool = True
    code_sha256: str = ""


@dataclass(frozen=True)
class Outcome:
    """What came back from a worker.

    Attributes
    ----------
    scenario_id, fingerprint : str
        Identity and input fingerprint of the scenario.
    status : {"ok", "error"}
        ``error`` when the simulation raised (``error`` holds ``Type: message``).
    summary : dict
        ``CaseResult.summary`` (empty on error).
    timeseries : pandas.DataFrame or None
        Decimated time series (:data:`TIMESERIES_COLUMNS`).
    worker : str
        ``host:pid`` of the process that ran it.
    started_utc, finished_utc : str
        ISO timestamps.
    """

    scenario_id: str
    fingerprint: str
    status: str
    summary: dict[str, Any]
    timeseries: pd.DataFrame | None
    error: str | None
    traceback: str | None
    worker: str
    started_utc: str
    finished_utc: str
    task_wall_s: float


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def decimate(ts: pd.DataFrame, max_rows: int = MAX_TIMESERIES_ROWS) -> pd.DataFrame:
    """Keep :data:`TIMESERIES_COLUMNS` and every k-th row (first and last row always kept).

    Parameters
    ----------
    ts : pandas.DataFrame
        A run's 1 Hz time series.
    max_rows : int
        Upper bound of the rows kept.

    Returns
    -------
    pandas.DataFrame
        The decimated series.
    """
    cols = [c for c in TIMESERIES_COLUMNS if c in ts.columns]
    ts = ts[cols]
    stride = max(1, math.ceil(len(ts) / max_rows))
    if stride > 1:
        keep = list(range(0, len(ts), stride))
        if keep[-1] != len(ts) - 1:
            keep.append(len(ts) - 1)
        ts = ts.iloc[keep]
    return ts.reset_index(drop=True).astype("float32")


def _materialise_cycle(inputs: ScenarioInputs, scratch: Path) -> Path | None:
    """Recreate the shipped cycle file in ``scratch``; its folder (None for generated cycles)."""
    if inputs.cycle_file is None:
        return None
    cdir = scratch / "cycles"
    cdir.mkdir()
    (cdir / inputs.cycle_file[0]).write_bytes(inputs.cycle_file[1])
    return cdir


def execute(task: Task, inputs: ScenarioInputs) -> Outcome:
    """Run one scenario; errors are returned, not raised.

    The run configuration is validated from the shipped file content with the scenario's
    ``section.key`` overrides applied by the one schema
    (:func:`truckcool.simulation.config.run_config_from_text`), and the cycle file is recreated
    from its content in a scratch directory, so the run uses exactly the fingerprinted inputs.

    Parameters
    ----------
    task : Task
        The scenario and its fingerprint.
    inputs : ScenarioInputs
        Its file contents.

    Returns
    -------
    Outcome
        Status, summary or error, and the decimated time series.
    """
    scenario = task.scenario
    started, t0 = _now(), time.perf_counter()
    summary: dict[str, Any] = {}
    ts = err = tb = None
    status = "ok"
    try:
        if task.code_sha256 and task.code_sha256 != code_fingerprint():
            raise RuntimeError(f"this worker ({socket.gethostname()}:{os.getpid()}) runs other "
                               f"truckcool code than the study's submitter (code hash "
                               f"{code_fingerprint()[:12]}, expected {task.code_sha256[:12]}); "
                               "install the same truckcool on every worker")
        from truckcool.simulation import run_case, run_config_from_text  # heavy, in the worker

        config = run_config_from_text(inputs.params_text, source=inputs.params_name,
                                      overrides=scenario.params,
                                      nmpc_overrides=scenario.nmpc_overrides())
        with tempfile.TemporaryDirectory(prefix="truckcool-task-") as scratch:
            cycles_dir = _materialise_cycle(inputs, Path(scratch))
            cycle = scenario.cycle
            if cycle not in CYCLE_NAMES and cycles_dir is not None:  # a user's cycle file
                cycle = str(cycles_dir / inputs.cycle_file[0])
            result = run_case(cycle, scenario.ambient_c, scenario.controller,
                              cycles_dir=None if cycles_dir is None else str(cycles_dir),
                              config=config, duration_s=scenario.duration_s,
                              keep_timeseries=task.keep_timeseries,
                              estimator=scenario.estimator)
        summary = dict(result.summary)
        if task.keep_timeseries and result.timeseries is not None:
            ts = decimate(result.timeseries)
    except Exception as exc:  # noqa: BLE001 - a failing scenario must not stop the study
        status, err, tb = "error", f"{type(exc).__name__}: {exc}", traceback.format_exc()
    return Outcome(scenario_id=scenario.scenario_id, fingerprint=task.fingerprint, status=status,
                   summary=summary, timeseries=ts, error=err, traceback=tb,
                   worker=f"{socket.gethostname()}:{os.getpid()}", started_utc=started,
                   finished_utc=_now(), task_wall_s=time.perf_counter() - t0)


def failed_outcome(task: Task, exc: BaseException) -> Outcome:
    """Outcome for a task whose worker died or whose future was lost (e.g. KilledWorker).

    Parameters
    ----------
    task : Task
        The task that did not finish.
    exc : BaseException
        Why.

    Returns
    -------
    Outcome
        A failed record naming the error.
    """
    now = _now()
    return Outcome(scenario_id=task.scenario.scenario_id, fingerprint=task.fingerprint,
                   status="error", summary={}, timeseries=None,
                   error=f"{type(exc).__name__}: {exc}", traceback=None, worker="?",
                   started_utc=now, finished_utc=now, task_wall_s=float("nan"))
