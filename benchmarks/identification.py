"""Speed and quality of the identification on the 6 h virtual campaign (issue 7).

    .venv/bin/python benchmarks/identification.py [--seed N] [--hours H] [--noise-free]

Prints the time to build/compile the sensitivity model (cached on disk after the first run),
the time of the fit itself (target: at most 60 s for 6 h at 1 Hz), the metrics beside the
paper's Table 5, and the fitted parameters beside the truth (Appendix A).
"""

from __future__ import annotations

import argparse
import time

from truckcool.identification import (
    ESTIMATED_NAMES,
    TABLE4_PARAMETERS,
    BenchSettings,
    SensorNoise,
    identify_and_validate,
    run_bench,
)
from truckcool.identification.trajectory import TrajectoryModel
from truckcool.params import CircuitParams

PAPER_TABLE5 = {"t_cl1": (0.91, 2.60, 6.19), "t_m": (0.93, 4.54, 5.75), "t_oil": (0.93, 3.88, 6.03)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--noise-free", action="store_true")
    args = ap.parse_args()
    settings = BenchSettings(duration_h=args.hours)
    noise = SensorNoise.none() if args.noise_free else SensorNoise()

    t0 = time.perf_counter()
    campaign = run_bench(settings=settings, noise=noise, seed=args.seed)
    t_bench = time.perf_counter() - t0
    t0 = time.perf_counter()
    TrajectoryModel(ESTIMATED_NAMES, [p.initial for p in TABLE4_PARAMETERS], CircuitParams(), 1.0)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    rep = identify_and_validate(campaign, split_min=settings.split_s / 60)
    t_total = time.perf_counter() - t0

    n_id = rep.split_index
    print(f"campaign: {args.hours:g} h at 1 Hz ({campaign.n_samples} samples, {n_id} in the "
          f"identification window), seed {args.seed}, noise {'off' if args.noise_free else 'on'}")
    print(f"virtual bench run:            {t_bench:6.2f} s")
    print(f"model build/compile (cached): {t_build:6.2f} s")
    print(f"fit (least_squares):          {rep.fit.wall_s:6.2f} s   <- target <= 60 s")
    print(f"fit + validation + metrics:   {t_total:6.2f} s")
    print(f"evaluations {rep.fit.nfev}, Jacobians {rep.fit.njev}, {rep.fit.message}")
    print(f"RMS residual {rep.fit.rms_c:.3f} K, cost {rep.fit.initial_cost:.4g} -> {rep.fit.cost:.4g}")
    print()
    print(f"{'signal':7s} {'window':15s} {'R2':>6s} {'RMSE/K':>7s} {'NRMSE/%':>8s}   paper (R2, RMSE, NRMSE)")
    for sig, windows in rep.metrics_json().items():
        for w, m in windows.items():
            paper = PAPER_TABLE5[sig] if w == "validation" else ("", "", "")
            print(f"{sig:7s} {w:15s} {m['r2']:6.3f} {m['rmse_k']:7.2f} {m['nrmse_pct']:8.2f}   "
                  f"{paper[0]} {paper[1]} {paper[2]}")
    print()
    truth = CircuitParams()
    print(f"{'parameter':24s} {'initial':>11s} {'final':>11s} {'truth':>11s} {'err %':>8s}  ident.")
    for e in rep.fit.estimates:
        t = getattr(truth, e.name)
        print(f"{e.name:24s} {e.initial:11.5g} {e.final:11.5g} {t:11.5g} "
              f"{100 * (e.final / t - 1):8.2f}  {'yes' if e.identifiable else 'no '} {e.reason}")


if __name__ == "__main__":
    main()
