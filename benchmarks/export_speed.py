"""The exported C NMPC step against the Python-driven fast solver, measured in one run.

One process, one scenario (a cycle's first ``--duration`` seconds at ``--ambient``):

1. the Python fast controller in the closed loop (its step times: the whole ``step`` call),
   every measurement recorded;
2. the C step (``truckcool export nmpc``, built with ``-O2 -std=c99 -Wall -Werror``) fed the
   recorded measurements by the C harness (step times inside C, ``CLOCK_MONOTONIC``), and in
   the closed loop through ctypes;
3. code size (text of the library's objects), workspace bytes, the DAQP arena's peak, and an
   operation-count *estimate* for a 300 MHz microcontroller: the scalar operations of the
   generated functions (CasADi's instruction counts of the expanded functions) times their
   calls per step (Hessian evaluations; one gradient per iteration but the last; backtracking
   cost calls and the QPs are left out), at one operation per cycle -- a lower bound for a
   double-precision FPU, far below what a single-precision-only MCU would need.

Usage::

    .venv/bin/python benchmarks/export_speed.py [--cycle selv-like] [--ambient 40]
        [--duration 7200] [--dir BUILD_DIR]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from truckcool.control.nmpc import NMPCController, NMPCProblem
from truckcool.export.cbind import CNMPCController, RecordingController, write_replay
from truckcool.export.nmpc_c import build, export_nmpc
from truckcool.simulation import simulate
from truckcool.vehicle import build_disturbances

MCU_HZ = 300e6


def _text_bytes(objects) -> int:
    out = subprocess.run(["size", *map(str, objects)], capture_output=True, text=True,
                         check=True).stdout.splitlines()[1:]
    return sum(int(line.split()[0]) for line in out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default="selv-like")
    ap.add_argument("--ambient", type=float, default=40.0)
    ap.add_argument("--duration", type=int, default=7200)
    ap.add_argument("--dir", type=Path, default=None, help="build folder (default: a temp dir)")
    args = ap.parse_args()
    frame = build_disturbances(args.cycle, args.ambient).iloc[: args.duration + 1]
    work = args.dir or Path(tempfile.mkdtemp(prefix="truckcool-export-"))
    problem = NMPCProblem()
    info = export_nmpc(work, problem)
    build(work)

    py = NMPCController()
    rec = RecordingController(py)
    res_py = simulate(rec, frame)
    ms_py = np.asarray(py._solve_s) * 1e3
    replay = write_replay(work / "replay.txt", rec.records)
    run = subprocess.run([str(work / "tc_nmpc_test"), str(replay), "1e-6"], capture_output=True,
                         text=True)
    harness = dict(line.split() for line in run.stdout.splitlines())
    c = CNMPCController(work / "libtc_nmpc.so", info.structure[0], info.preview_s)
    res_c = simulate(c, frame)
    ms_c = np.asarray(c.step_s) * 1e3

    fn = problem.functions
    ops = {n: getattr(fn, n).expand().n_instructions() for n in ("sqp", "grad")}
    iters = np.asarray(py.iterations, float)
    per_step = (py.solver.hessian_evaluations * ops["sqp"]
                + np.sum(np.maximum(iters - 1, 0)) * ops["grad"]) / max(len(iters), 1)
    objects = sorted(work.glob("*.o")) + sorted((work / "daqp" / "src").glob("*.o"))
    e_py, e_c = res_py.summary["e_cs_kwh_per_km"], res_c.summary["e_cs_kwh_per_km"]
    p50_py, p99_py = np.percentile(ms_py, [50, 99])
    p50_h, p99_h = float(harness["step_us_p50"]) / 1e3, float(harness["step_us_p99"]) / 1e3
    print(f"scenario: {args.cycle} {args.ambient:g} degC, {args.duration} s, {len(ms_py)} samples")
    print(f"python fast solver step   p50 {p50_py:7.3f} ms   p99 {p99_py:7.3f} ms")
    print(f"C step (harness, in C)    p50 {p50_h:7.3f} ms   p99 {p99_h:7.3f} ms   "
          f"speed-up p50 {p50_py / p50_h:4.1f}x, p99 {p99_py / p99_h:4.1f}x")
    print(f"C step (ctypes, closed)   p50 {np.percentile(ms_c, 50):7.3f} ms   "
          f"p99 {np.percentile(ms_c, 99):7.3f} ms")
    print(f"commands, replay: max |C - Python| = {float(harness['max_deviation_rpm']):.2e} rpm")
    print(f"E_CS Python {e_py:.9f}  C {e_c:.9f} kWh/km  (rel {abs(e_c / e_py - 1):.1e})")
    print(f"code size (text): {_text_bytes(objects) / 1024:.0f} KiB; workspace "
          f"{c.workspace_bytes} B (DAQP arena peak {c.arena_peak_bytes} B of it)")
    print(f"estimate: {per_step / 1e6:.2f} M scalar ops per step (sqp {ops['sqp']}, grad "
          f"{ops['grad']} per call) -> {per_step / MCU_HZ * 1e3:.1f} ms at 300 MHz, 1 op/cycle "
          "(ESTIMATE, lower bound)")


if __name__ == "__main__":
    main()
