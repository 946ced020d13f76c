"""End-to-end speed of a PI run over the 9.7 h selv-like cycle, with its split.

Run: ``python benchmarks/simulate.py [--controller pi|rb|nmpc] [--repeat N]``. Prints the wall
time of disturbance generation, controller and plant stepping, and the whole run.
"""

from __future__ import annotations

import argparse
import time

from truckcool.simulation import run_case


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--controller", default="pi")
    ap.add_argument("--cycle", default="selv-like")
    ap.add_argument("--ambient", type=float, default=40.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    run_case(args.cycle, args.ambient, args.controller, duration_s=60)  # warm caches (compile)
    best = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        case = run_case(args.cycle, args.ambient, args.controller)
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, case)
    wall, case = best
    t = case.result.timing_s
    s = case.summary
    print(f"{args.controller} on {args.cycle} at {args.ambient:g} degC: "
          f"{s['duration_s']:.0f} s simulated, {s['distance_km']:.1f} km")
    print(f"  end to end (best of {args.repeat}): {wall:.3f} s  "
          f"({s['duration_s'] / wall:.0f}x real time)")
    print(f"  disturbances:  {t['disturbances_s']:.3f} s")
    print(f"  controller:    {t['controller_s']:.3f} s")
    print(f"  plant steps:   {t['plant_s']:.3f} s")
    print(f"  post-process:  {t['postprocess_s']:.3f} s")
    print(f"  E_CS = {s['energy_kwh']:.3f} kWh, e_CS = {s['e_cs_kwh_per_km']:.5f} kWh/km, "
          f"T_cl1 mean/max = {s['t_cl1_mean_c']:.2f}/{s['t_cl1_max_c']:.2f} degC")


if __name__ == "__main__":
    main()
