"""EKF: cost per update, overhead on a full day, and what it does to the closed loop.

Run: ``python benchmarks/estimation.py [--ambient 40] [--repeat 3] [--seeds 3] [--nmpc]``.
Prints
* the EKF update time per call (median, p99) for 1 s controllers (one prediction step per
  update) and for the NMPC's 10 s sample (ten prediction steps), from a direct loop;
* the wall time of a full 9.7 h selv-like PI run without and with the EKF (best of
  ``--repeat``), and the overhead per update;
* the closed-loop effect for PI (and NMPC with ``--nmpc``): E_CS, T_cl1 mean/max with perfect
  state measurement and with the EKF on the two coolant sensors (0.3 K noise, 0.1 K steps),
  over ``--seeds`` noise seeds, and the estimation RMSE / max error per state;
* the same with a filter model 30 % off in R_Moil and alpha_Mair (model mismatch);
* the observability rank of the coolant sensors at a driving and a standstill point.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from truckcool.control import PIController
from truckcool.estimation import ExtendedKalmanFilter, observability
from truckcool.simulation import load_run_config, make_controller, simulate
from truckcool.thermal import STATE_NAMES, Plant
from truckcool.vehicle import build_disturbances


def update_timing(n: int, m: int) -> tuple[float, float]:
    """(median, p99) ms of ``update`` with ``m`` input rows, over ``n`` calls."""
    rng = np.random.default_rng(0)
    u = np.array([3000.0, 18000.0, 80.0, 0.25, 40.0, 1200.0, 3000.0])
    block = np.tile(u, (m, 1))
    x = np.array([70.0, 62.0, 60.0, 50.0, 47.0])
    x_next = Plant().simulate(x, block, 1.0)[-1] if m else x
    ekf = ExtendedKalmanFilter()
    ekf.reset(x, rng)
    ekf.update(x, block[:0])
    times = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        ekf.update(x_next, block)
        times[i] = time.perf_counter() - t0
    ms = 1e3 * times
    return float(np.median(ms)), float(np.percentile(ms, 99))


def closed_loop(kind: str, dist, seed: int | None, config, filter_params=None):
    ctrl = PIController() if kind == "pi" else make_controller(kind, config)
    est = None if seed is None else ExtendedKalmanFilter(
        params=filter_params or config.controller_params)
    t0 = time.perf_counter()
    res = simulate(ctrl, dist, params=config.params, estimator=est, seed=seed or 0)
    return time.perf_counter() - t0, res.summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ambient", type=float, default=40.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--nmpc", action="store_true", help="also the NMPC (about 1 min per run)")
    args = ap.parse_args()

    print("EKF update time per call (direct loop, 20 000 calls)")
    for m, label in ((1, "1 s controller (1 prediction step)"), (10, "NMPC Ts = 10 s (10 steps)")):
        p50, p99 = update_timing(20000 if m == 1 else 5000, m)
        print(f"  {label}: median {p50 * 1e3:.1f} us, p99 {p99 * 1e3:.1f} us")

    dist = build_disturbances("selv-like", args.ambient)
    config = load_run_config(None)
    closed_loop("pi", dist.iloc[:60].reset_index(drop=True), 0, config)  # warm caches
    walls = {"none": [], "ekf": []}
    for _ in range(args.repeat):
        walls["none"].append(closed_loop("pi", dist, None, config)[0])
        walls["ekf"].append(closed_loop("pi", dist, 0, config)[0])
    w0, w1 = min(walls["none"]), min(walls["ekf"])
    n_upd = len(dist) - 1
    print(f"\nfull selv-like PI run at {args.ambient:g} degC ({len(dist) - 1} s, best of "
          f"{args.repeat}): without EKF {w0:.3f} s, with EKF {w1:.3f} s, overhead "
          f"{w1 - w0:.3f} s = {1e6 * (w1 - w0) / n_upd:.1f} us per update")

    kinds = ["pi"] + (["nmpc"] if args.nmpc else [])
    for kind in kinds:
        _, ref = closed_loop(kind, dist, None, config)
        print(f"\n{kind.upper()} on selv-like at {args.ambient:g} degC: E_CS kWh, T_cl1 mean / max "
              "degC")
        print(f"  perfect measurement : E_CS {ref['energy_kwh']:.4f}  T_cl1 "
              f"{ref['t_cl1_mean_c']:.3f} / {ref['t_cl1_max_c']:.3f}  T_M max "
              f"{ref['t_m_max_c']:.2f}")
        for seed in range(args.seeds):
            _, s = closed_loop(kind, dist, seed, config)
            print(f"  EKF seed {seed}          : E_CS {s['energy_kwh']:.4f} "
                  f"({100 * (s['energy_kwh'] / ref['energy_kwh'] - 1):+.2f} %)  T_cl1 "
                  f"{s['t_cl1_mean_c']:.3f} / {s['t_cl1_max_c']:.3f}  T_M max "
                  f"{s['t_m_max_c']:.2f}")
            print("      RMSE / max after " f"{s['est_settle_time_s']:g} s, K: " + ", ".join(
                f"{n.removesuffix('_c')} {s['est_rmse_' + n.removesuffix('_c') + '_k']:.3f}/{s['est_max_err_' + n.removesuffix('_c') + '_k']:.3f}"
                for n in STATE_NAMES))

    c = config.controller_params.circuit
    wrong = c.model_copy(update={"r_m_oil_k_per_w": 1.3 * c.r_m_oil_k_per_w,
                                 "alpha_m_air_w_per_m2_k": 0.7 * c.alpha_m_air_w_per_m2_k})
    _, ref = closed_loop("pi", dist, None, config)
    _, s = closed_loop("pi", dist, 0, config, filter_params=wrong)
    print(f"\nPI, filter model with R_Moil +30 %, alpha_Mair -30 % (plant unchanged): E_CS "
          f"{s['energy_kwh']:.4f} ({100 * (s['energy_kwh'] / ref['energy_kwh'] - 1):+.2f} %), "
          f"T_cl1 {s['t_cl1_mean_c']:.3f} / {s['t_cl1_max_c']:.3f}")
    print("      RMSE / max after " f"{s['est_settle_time_s']:g} s, K: " + ", ".join(
        f"{n.removesuffix('_c')} {s['est_rmse_' + n.removesuffix('_c') + '_k']:.3f}/{s['est_max_err_' + n.removesuffix('_c') + '_k']:.3f}"
        for n in STATE_NAMES))

    print("\nobservability from T_cl1, T_cl2 (rank of the 1 s linearisation's O matrix)")
    x = np.array([70.0, 62.0, 60.0, 50.0, 47.0])
    for label, u in (("driving 80 km/h, mdot_oil 0.25", [3500, 18000, 80, 0.25, 40, 1500, 4000]),
                     ("standstill, mdot_oil 0", [0, 15000, 0, 0.0, 40, 800, 3000])):
        rep = observability(x, np.asarray(u, float))
        print(f"  {label}: rank {rep.rank}, singular values "
              f"{np.array2string(rep.singular_values, precision=2)}, observable "
              f"{', '.join(rep.observable_states)}")


if __name__ == "__main__":
    main()
