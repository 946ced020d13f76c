"""The exported C step behind the common controller interface (ctypes), and replay files.

:class:`CNMPCController` loads ``libtc_nmpc.so`` of a built export (:mod:`.nmpc_c`) and calls
``tc_nmpc_step`` once per sample, so the C controller runs in truckcool's own closed loop
(:func:`truckcool.simulation.simulate`). :class:`RecordingController` wraps any controller and
keeps what it saw and answered; :func:`write_replay` writes that record in the format of the C
test harness (``tc_nmpc_test``).
"""

from __future__ import annotations

import ctypes
import time
from pathlib import Path
from typing import Any

import numpy as np

from truckcool.control.base import Command, Controller, Measurement
from truckcool.control.nmpc.problem import NMPCProblem
from truckcool.fileio import write_text

STATUS_NAMES = ("solved", "max_iter", "fallback_shifted", "fallback_safe")
"""Names of the step statuses 0..3 of ``tc_nmpc.h``."""

_DP = ctypes.POINTER(ctypes.c_double)


class _Info(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("failure", ctypes.c_int),
                ("iterations", ctypes.c_int), ("hessian_evaluations", ctypes.c_int),
                ("failures_in_row", ctypes.c_int), ("cost", ctypes.c_double),
                ("arena_peak_bytes", ctypes.c_size_t)]


def settings_struct(problem: NMPCProblem):
    """The ``tc_nmpc_settings`` of ``problem`` (its parameters, weights, ranges, rates, tolerances)
    as a ctypes structure, for :class:`CNMPCController` (runtime settings of one export).

    Parameters
    ----------
    problem : NMPCProblem
        A problem of the export's structure; its circuit parameters, cost settings, speed
        bounds and rate limits (rpm), SQP tolerance and iteration limit are copied.

    Returns
    -------
    ctypes.Structure
        The ``tc_nmpc_settings`` structure (sized to the problem's parameter vectors).
    """
    n_pc, n_q = problem.p_circuit.size, problem.q_settings.size

    class Settings(ctypes.Structure):
        _fields_ = [("p_circuit", ctypes.c_double * n_pc), ("q_settings", ctypes.c_double * n_q),
                    ("lb_rpm", ctypes.c_double * 2), ("ub_rpm", ctypes.c_double * 2),
                    ("rate_rpm", ctypes.c_double * 2), ("sqp_tol", ctypes.c_double),
                    ("sqp_max_iter", ctypes.c_int)]

    cfg = problem.config
    return Settings((ctypes.c_double * n_pc)(*problem.p_circuit),
                    (ctypes.c_double * n_q)(*problem.q_settings),
                    (ctypes.c_double * 2)(*problem.lb_rpm), (ctypes.c_double * 2)(*problem.ub_rpm),
                    (ctypes.c_double * 2)(*problem.rate_rpm), float(cfg.sqp_tol),
                    int(cfg.sqp_max_iter))


class CNMPCController(Controller):
    """The C NMPC step of an exported, built package as a truckcool controller.

    Parameters
    ----------
    lib_path : path
        ``libtc_nmpc.so`` of a built export.
    sample_time_s, preview_s : float, int
        The export's sample time and preview length (:class:`~.nmpc_c.ExportInfo`).
    problem : NMPCProblem, optional
        Runtime settings (model parameters, weights, ranges, rates, tolerances) of a problem of
        the export's structure; default: the settings exported with the code.
    """

    name = "nmpc-c"

    def __init__(self, lib_path, sample_time_s: float, preview_s: int,
                 problem: NMPCProblem | None = None):
        self.lib = ctypes.CDLL(str(Path(lib_path).resolve()))
        self.lib.tc_nmpc_workspace_size.restype = ctypes.c_size_t
        self.workspace_bytes = int(self.lib.tc_nmpc_workspace_size())
        self._ws = ctypes.create_string_buffer(self.workspace_bytes)
        self.lib.tc_nmpc_init.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self.lib.tc_nmpc_reset.argtypes = [ctypes.c_void_p]
        self.lib.tc_nmpc_step.argtypes = [ctypes.c_void_p, _DP, _DP, _DP, ctypes.c_int, _DP,
                                          _DP, ctypes.POINTER(_Info)]
        self._settings = None if problem is None else settings_struct(problem)
        settings = None if self._settings is None else ctypes.byref(self._settings)
        if self.lib.tc_nmpc_init(self._ws, settings) != 0:
            raise RuntimeError(f"tc_nmpc_init of {lib_path} rejected its settings")
        self.sample_time_s = float(sample_time_s)
        self.preview_s = int(preview_s)
        self._x, self._d, self._last, self._cmd = (np.zeros(n) for n in (5, 5, 2, 2))
        self._info = _Info()
        self.reset()

    def reset(self) -> None:
        """Forget the plan, the failure count and the timings."""
        self.lib.tc_nmpc_reset(self._ws)
        self.statuses: list[int] = []
        self.step_s: list[float] = []

    def step(self, meas: Measurement) -> Command:
        """One ``tc_nmpc_step`` call; the status is kept in :attr:`statuses`."""
        self._x[:] = meas.x
        self._d[:] = meas.d
        self._last[:] = meas.last_command
        preview = np.ascontiguousarray(meas.preview, dtype=float)
        ptr = lambda a: a.ctypes.data_as(_DP)  # noqa: E731
        t0 = time.perf_counter()
        status = self.lib.tc_nmpc_step(self._ws, ptr(self._x), ptr(self._d), ptr(preview),
                                       preview.shape[0], ptr(self._last), ptr(self._cmd),
                                       ctypes.byref(self._info))
        self.step_s.append(time.perf_counter() - t0)
        if status < 0:
            raise ValueError("tc_nmpc_step rejected its arguments")
        self.statuses.append(status)
        return Command(float(self._cmd[0]), float(self._cmd[1]))

    @property
    def arena_peak_bytes(self) -> int:
        """Largest DAQP arena use so far, bytes."""
        return int(self._info.arena_peak_bytes)

    def diagnostics(self) -> dict[str, Any]:
        """Step counts by status and the step time (ms, p50/p99)."""
        ms = np.asarray(self.step_s) * 1e3
        counts = np.bincount(np.asarray(self.statuses, int), minlength=4)
        out: dict[str, Any] = {f"nmpc_c_{n}": int(c) for n, c in zip(STATUS_NAMES, counts[:4], strict=True)}
        if ms.size:
            out.update(nmpc_c_step_ms_p50=float(np.percentile(ms, 50)),
                       nmpc_c_step_ms_p99=float(np.percentile(ms, 99)))
        return out


class RecordingController(Controller):
    """Any controller, recording each measurement it saw and each command it gave."""

    def __init__(self, inner: Controller):
        self.inner = inner
        self.name = inner.name
        self.sample_time_s = inner.sample_time_s
        self.preview_s = inner.preview_s
        self.records: list[tuple[Measurement, Command]] = []

    def reset(self) -> None:
        """Reset the wrapped controller and forget the record."""
        self.inner.reset()
        self.records = []

    def step(self, meas: Measurement) -> Command:
        """The wrapped controller's command, recorded."""
        cmd = self.inner.step(meas)
        self.records.append((meas, cmd))
        return cmd

    def diagnostics(self) -> dict[str, Any]:
        """The wrapped controller's diagnostics."""
        return self.inner.diagnostics()


def write_replay(path, records) -> Path:
    """Write recorded (measurement, command) pairs in the C harness's replay format.

    Per sample: x[5] d[5] last[2] n_rows preview[n_rows * 5] command[2], full precision.

    Parameters
    ----------
    path : path
        The replay file, written atomically (:func:`truckcool.fileio.write_text`).
    records : sequence of tuple of (Measurement, Command)
        The pairs, e.g. ``RecordingController.records``; the first line is their count.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    lines = [str(len(records))]
    fmt = lambda a: " ".join(repr(float(v)) for v in np.ravel(a))  # noqa: E731
    for meas, cmd in records:
        preview = np.asarray(meas.preview, float)
        lines.append(f"{fmt(meas.x)} {fmt(meas.d)} {fmt(meas.last_command)} "
                     f"{preview.shape[0]} {fmt(preview)} {fmt(cmd)}")
    return write_text(path, "\n".join(lines) + "\n")
