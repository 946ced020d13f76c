"""The NMPC as a self-contained C99 source package (problem -> code generator -> C API).

Like acados' ``AcadosOcp -> generated solver``: the :class:`~truckcool.control.nmpc.NMPCProblem`
gives the structure (T_s, horizons, substeps) and the exported settings; CasADi generates its
cost, gradient and Hessian functions (the very functions the Python fast solver calls); the
hand-written step (``templates/tc_nmpc.c``) ports :class:`~truckcool.control.nmpc.FastSQP` and
the controller's warm start and fallbacks line by line; DAQP's C sources (MIT, vendored in
``vendor/daqp`` from its source distribution) solve the QPs, their allocations served from an
arena inside the workspace. :func:`export_nmpc` writes the package; :func:`build` runs its
Makefile.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from truckcool.control.nmpc.problem import N_D, NMPCProblem
from truckcool.errors import InputError
from truckcool.fileio import write_text
from truckcool.thermal.circuit import N_X

ARENA_BYTES = 32768
"""DAQP's arena inside the workspace; the 12-variable QP takes about a tenth (the harness and
the tests report the peak)."""
C_FLAGS = "-O2 -std=c99 -Wall -Werror"
TEMPLATES = ("tc_nmpc.h", "tc_nmpc.c", "tc_daqp_arena.h", "tc_nmpc_test.c", "Makefile")
CASADI_FUNCTIONS = ("sqp", "grad", "cost")


class BuildError(RuntimeError):
    """``make`` failed on an exported package (no compiler, a compiler error)."""


@dataclass(frozen=True)
class ExportInfo:
    """What :func:`export_nmpc` wrote: the folder and the structure of the problem."""

    out_dir: Path
    structure: tuple[float, int, int, int]
    n_w: int
    preview_s: int


def _package_dir() -> Path:
    return Path(str(resources.files("truckcool.export")))


def _c_array(values, fmt="{!r}") -> str:
    items = [fmt.format(float(v)) if fmt == "{!r}" else fmt.format(v) for v in values]
    lines = [", ".join(items[i:i + 6]) for i in range(0, len(items), 6)]
    return "{\n    " + ",\n    ".join(lines) + "\n}"


def _dims_header(pr: NMPCProblem, fns) -> str:
    ts_s, p, c, n_sub = pr.structure
    size = {k: max(getattr(f, f"sz_{k}")() for f in fns) for k in ("arg", "res", "iw", "w")}
    return f"""/* tc_nmpc_dims.h -- structure of the exported NMPC (generated; do not edit). */
#ifndef TC_NMPC_DIMS_H
#define TC_NMPC_DIMS_H
#define TC_NMPC_TS_S {ts_s!r}          /* sample time, s */
#define TC_NMPC_P {p}                  /* prediction horizon, samples */
#define TC_NMPC_C {c}                  /* control horizon (free moves per actuator) */
#define TC_NMPC_NSUB {n_sub}           /* Rosenbrock substeps per sample */
#define TC_NMPC_NX {N_X}
#define TC_NMPC_ND {N_D}
#define TC_NMPC_NW {pr.n_w}            /* variables: [fan_0, pump_0, ..., fan_c-1, pump_c-1] */
#define TC_NMPC_NRATE {pr.a_rate.shape[0]}
#define TC_NMPC_NGRID {p * n_sub}      /* disturbance grid columns */
#define TC_NMPC_PREVIEW_S {pr.preview_s}     /* preview rows (1 Hz) the horizon needs */
#define TC_NMPC_NPC {pr.p_circuit.size}
#define TC_NMPC_NQ {pr.q_settings.size}
#define TC_NMPC_SZ_ARG {size["arg"]}
#define TC_NMPC_SZ_RES {size["res"]}
#define TC_NMPC_SZ_IW {max(size["iw"], 1)}
#define TC_NMPC_SZ_W {size["w"]}
#define TC_NMPC_ARENA_BYTES {ARENA_BYTES}
#endif
"""


def _data_source(pr: NMPCProblem) -> str:
    avg = pr.averaging
    rows, cols, vals = [0], [], []
    for k in range(avg.shape[0]):
        nz = np.flatnonzero(avg[k])
        cols.extend(int(i) for i in nz)
        vals.extend(avg[k, nz])
        rows.append(len(cols))
    cfg = pr.config
    return f"""/* tc_nmpc_data.c -- the exported settings and preview averaging (generated). */
#include "tc_nmpc.h"

const int tc_nmpc_avg_row[TC_NMPC_NGRID + 1] = {_c_array(rows, "{:d}")};
const int tc_nmpc_avg_col[{len(cols)}] = {_c_array(cols, "{:d}")};
const double tc_nmpc_avg_val[{len(vals)}] = {_c_array(vals)};

const tc_nmpc_settings tc_nmpc_default_settings = {{
    {_c_array(pr.p_circuit)},
    {_c_array(pr.q_settings)},
    {_c_array(pr.lb_rpm)},
    {_c_array(pr.ub_rpm)},
    {_c_array(pr.rate_rpm)},
    {float(cfg.sqp_tol)!r},
    {int(cfg.sqp_max_iter)}
}};
"""


def export_nmpc(out_dir, problem: NMPCProblem | None = None) -> ExportInfo:
    """Write the C99 source package of one NMPC step of ``problem`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Target folder (created; files of an earlier export are replaced).
    problem : NMPCProblem, optional
        The problem (configuration and controller model); default: the paper's.

    Returns
    -------
    ExportInfo

    Raises
    ------
    InputError
        The configuration is not fast mode (the C step ports the fast SQP only).
    """
    pr = problem or NMPCProblem()
    if pr.config.mode != "fast":
        raise InputError(f"[nmpc] mode = {pr.config.mode!r}: only the fast SQP exports to C "
                         "(set mode = \"fast\")")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fns = [getattr(pr.functions, n) for n in CASADI_FUNCTIONS]
    gen = ca.CodeGenerator("tc_nmpc_casadi.c", {"with_header": True, "casadi_int": "int"})
    for f in fns:
        gen.add(f)
    gen.generate(str(out) + os.sep)
    pkg = _package_dir()
    for name in TEMPLATES:
        shutil.copyfile(pkg / "templates" / name, out / name)
    if (out / "daqp").exists():
        shutil.rmtree(out / "daqp")
    shutil.copytree(pkg / "vendor" / "daqp", out / "daqp")
    write_text(out / "tc_nmpc_dims.h", _dims_header(pr, fns))
    write_text(out / "tc_nmpc_data.c", _data_source(pr))
    return ExportInfo(out, pr.structure, pr.n_w, pr.preview_s)


def build(out_dir, *targets: str, jobs: int = 2) -> None:
    """Run ``make`` on an exported package (``C_FLAGS``); raise on a failed build.

    Parameters
    ----------
    out_dir : path
        The export folder (holding its Makefile).
    *targets : str
        The make targets; none builds the Makefile's default.
    jobs : int
        Parallel make jobs (``-j``).

    Raises
    ------
    BuildError
        make failed or is missing; the message holds the end of the compiler's output.
    """
    if shutil.which("make") is None:
        raise BuildError("building the exported C needs make and a C compiler (gcc)")
    cmd = ["make", "-C", str(out_dir), f"-j{jobs}", f"CFLAGS={C_FLAGS}", *targets]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise BuildError(f"building {out_dir} failed:\n{(run.stdout + run.stderr)[-2000:]}")
