"""Time to build the 1 Hz disturbances of each named cycle (``python benchmarks/disturbances.py``).

Prints, per cycle, the best and median wall time of a few runs of
:func:`truckcool.vehicle.build_disturbances` (cycle file read, driver model, backward model,
maps, EMS) and the mean loads at 35 degC. Needs ``TRUCKCOOL_CYCLES_DIR`` (or
``--cycles-dir``) for the VECTO cycles.
"""

from __future__ import annotations

import argparse
import statistics
import time

from truckcool.cycles import CYCLE_NAMES
from truckcool.vehicle import build_disturbances


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles-dir", default=None)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    build_disturbances("selv-like", 35.0)  # warm-up: imports, map files, generated cycle
    print(f"{'cycle':26s} {'best s':>8s} {'median s':>9s} {'samples':>8s} {'km':>7s} "
          f"{'Q_aux kW':>9s} {'2Q_M kW':>8s} {'SoC':>11s}")
    for name in CYCLE_NAMES:
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            df = build_disturbances(name, 35.0, cycles_dir=args.cycles_dir)
            times.append(time.perf_counter() - t0)
        print(f"{name:26s} {min(times):8.3f} {statistics.median(times):9.3f} {len(df):8d} "
              f"{df.attrs['distance_km']:7.1f} {df['q_loss_aux_w'].mean() / 1e3:9.2f} "
              f"{2 * df['q_loss_m_w'].mean() / 1e3:8.2f} "
              f"{df['soc'].min():5.3f}-{df['soc'].max():5.3f}")


if __name__ == "__main__":
    main()
