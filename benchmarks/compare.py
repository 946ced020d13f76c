"""Benchmark: the paper's 27-run comparison matrix, serial vs local processes vs Dask.

Runs ``truckcool.studies.run_study`` on the default matrix (3 cycles x 30/35/40 degC x RB/PI/NMPC)
into a fresh directory per mode and prints wall times, speed-ups and parallel efficiencies
(efficiency = T_serial / (workers x T_mode)), the sum of the per-scenario wall times, the
machine's 1-minute load average around each mode, and the number of cores two busy processes
really get on the shared machine (a pure-Python spin test before and after), with the
efficiency against those available cores (``eff_vs_avail``). The target of issue 6: the whole matrix in at most
3 minutes of wall time on a 2-core machine with local processes.

    .venv/bin/python benchmarks/compare.py                       # all three modes, full cycles
    .venv/bin/python benchmarks/compare.py --modes processes     # only the 3-minute check
    .venv/bin/python benchmarks/compare.py --duration 3600       # truncated cycles

The cycles folder comes from ``--cycles-dir`` or ``TRUCKCOOL_CYCLES_DIR`` (default: the
shared data folder next to the repository). Timings are noisy on a shared machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import pandas as pd

from truckcool.report.tables import results_frame
from truckcool.studies import ExecutionConfig, StudyFiles, compare_scenarios, run_study
from truckcool.studies.executor import default_jobs

REPO = Path(__file__).resolve().parents[1]
TARGET_WALL_S = 180.0


def _spin(n: int) -> float:
    """A fixed amount of pure-Python work; returns its wall time."""
    t0 = time.perf_counter()
    acc = 0
    for i in range(n):
        acc += i * i % 7
    return time.perf_counter() - t0


def effective_cores(jobs: int, n: int = 6_000_000) -> float:
    """How many cores `jobs` busy processes really get right now (others share the machine)."""
    import concurrent.futures as cf
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as ex:
        list(ex.map(_spin, [1000] * jobs))  # start the workers first
        alone = ex.submit(_spin, n).result()
        together = list(ex.map(_spin, [n] * jobs))
    return jobs * alone / (sum(together) / jobs)


def _run(mode: str, jobs: int, files: StudyFiles, duration_s: float | None, root: Path):
    scenarios = compare_scenarios(duration_s=duration_s)
    out = root / mode
    cluster = None
    setup_s = 0.0
    if mode == "serial":
        execution = ExecutionConfig(jobs=1)
    elif mode == "processes":
        execution = ExecutionConfig(jobs=jobs)
    else:
        from distributed import LocalCluster

        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=jobs, processes=True, threads_per_worker=1,
                               dashboard_address=None)
        setup_s = time.perf_counter() - t0
        execution = ExecutionConfig(scheduler=cluster.scheduler_address)
    load_before = os.getloadavg()[0]
    try:
        t0 = time.perf_counter()
        run = run_study("compare", scenarios, out, files=files, execution=execution,
                        progress=False)
        wall_s = time.perf_counter() - t0
    finally:
        if cluster is not None:
            cluster.close()
    df = results_frame(run.records)
    # load average of the machine: other users of the cores make efficiencies look worse
    return {"mode": mode, "workers": 1 if mode == "serial" else jobs, "wall_s": wall_s,
            "task_sum_s": float(df["wall_s"].sum()), "setup_s": setup_s,
            "failed": len(run.failed), "load_before": load_before,
            "load_after": os.getloadavg()[0], "pool": run.pool}, df


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="processes,serial,dask",
                    help="comma-separated among serial, processes, dask")
    ap.add_argument("--jobs", type=int, default=default_jobs(), help="workers of the parallel modes")
    ap.add_argument("--duration", type=float, default=None, help="truncate cycles to S seconds")
    ap.add_argument("--cycles-dir", type=Path, default=Path(os.environ.get(
        "TRUCKCOOL_CYCLES_DIR", REPO.parent / "shared" / "data" / "cycles")))
    args = ap.parse_args()
    files = StudyFiles(cycles_dir=args.cycles_dir)
    cores_before = effective_cores(args.jobs)
    print(f"effective cores for {args.jobs} busy processes (before): {cores_before:.2f}")
    rows, frames = [], {}
    with tempfile.TemporaryDirectory(prefix="truckcool-bench-") as tmp:
        for mode in [m.strip() for m in args.modes.split(",") if m.strip()]:
            row, df = _run(mode, args.jobs, files, args.duration, Path(tmp))
            rows.append(row)
            frames[mode] = df
            setup = f" (+{row['setup_s']:.1f} s cluster start)" if row["setup_s"] else ""
            print(f"{mode:>9}: {row['wall_s']:7.1f} s wall on {row['pool']}{setup}, "
                  f"{row['failed']} failed", flush=True)
    cores_after = effective_cores(args.jobs)
    print(f"effective cores for {args.jobs} busy processes (after): {cores_after:.2f}")
    table = pd.DataFrame(rows).set_index("mode")
    if "serial" in table.index:
        t1 = table.loc["serial", "wall_s"]
        table["speedup"] = t1 / table["wall_s"]
        table["efficiency"] = table["speedup"] / table["workers"]
        # against what the machine could give: speed-up / effective cores
        cores = 0.5 * (cores_before + cores_after)
        table["eff_vs_avail"] = table["speedup"] / table["workers"].clip(upper=cores)
    print(f"\n27-run matrix ({'full cycles' if args.duration is None else f'{args.duration:g} s'}), "
          f"{default_jobs()} cores:")
    print(table.drop(columns=["pool"]).to_string(float_format=lambda v: f"{v:.2f}"))
    any_df = next(iter(frames.values()))
    ok = any_df[any_df["status"] == "ok"]
    if not ok.empty:
        per = ok.groupby("controller")["wall_s"].agg(["mean", "max", "sum"])
        print("\nper-scenario wall time (s), by controller:\n" + per.to_string(
            float_format=lambda v: f"{v:.1f}"))
    if "processes" in table.index:
        w = table.loc["processes", "wall_s"]
        verdict = "meets" if w <= TARGET_WALL_S else "MISSES"
        print(f"\nlocal processes: {w:.1f} s, {verdict} the {TARGET_WALL_S:.0f} s target")
    base = frames.get("serial")
    for mode, df in frames.items():  # every mode computes the same numbers
        if base is not None and mode != "serial" and not df.empty:
            a = df.set_index("scenario_id")["energy_kwh"]
            b = base.set_index("scenario_id")["energy_kwh"]
            diff = (a - b.loc[a.index]).abs()
            worst = diff.idxmax() if diff.notna().any() else "-"
            print(f"{mode}: max |E_CS - E_CS,serial| = {diff.max():.3g} kWh ({worst})")


if __name__ == "__main__":
    main()
