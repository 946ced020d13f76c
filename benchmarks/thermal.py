"""Speed of the MT circuit model and plant: prints figures, asserts nothing.

Run: ``.venv/bin/python benchmarks/thermal.py`` (about a minute on a busy 2-core machine).

Figures printed
---------------
* derivative evaluations per second: the numpy wrapper ``derivatives``, the CasADi function
  ``model().f`` called directly (VM and compiled), and ``model().f`` batched over N points;
* plant steps per second (a ``Plant.step`` loop and a ``Plant.stepper`` loop, 1 s and 10 s
  intervals);
* the time of a 9.7 h day of 1 s open-loop plant steps (34 895 steps, ``Plant.simulate``,
  inputs varying every second);
* the first-call time of a fresh process: import, build, C compilation (empty cache) and the
  first step; and the same with the compiled library already cached.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from truckcool.codegen import compiled
from truckcool.params import CircuitParams
from truckcool.thermal import N_U, N_X, Plant, derivatives, model

DAY_STEPS = 34_895  # the SeLv day: 9.7 h at 1 Hz


def _rate(fn, min_time_s: float) -> float:
    """Calls per second of ``fn()``, timed over at least ``min_time_s``."""
    fn()  # warm-up
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time_s:
            return n / elapsed


def _line(label: str, value: float, unit: str) -> None:
    print(f"  {label:<44}{value:12,.0f} {unit}")


def _secs(label: str, seconds: float) -> None:
    print(f"  {label:<44}{seconds:12.3f} s")


def day_inputs(n: int, seed: int = 0) -> np.ndarray:
    """A day of 1 Hz inputs that vary every second (bounded random walk around a highway run)."""
    rng = np.random.default_rng(seed)
    lo = np.array([0, 0, 0, 0, 30, 0, 1400.0])
    hi = np.array([2.5e4, 4e4, 90, 0.848, 30, 2570, 5600])
    scale = np.array([500, 500, 1.5, 0.02, 0, 100, 100])
    u = np.empty((n, N_U))
    u_k = np.array([4e3, 1.8e4, 60, 0.5, 30, 1000, 3000])
    for k, jump in enumerate(rng.normal(0, 1, (n, N_U)) * scale):
        u_k = np.clip(u_k + jump, lo, hi)
        u[k] = u_k
    return u


FIRST_CALL = """
import time, numpy as np
t0 = time.perf_counter()
from truckcool.thermal import Plant
x = Plant().step(np.full(5, 40.0), np.array([5e3, 1.5e4, 60, 0.5, 30, 1000, 3000.0]), 10.0)
print(time.perf_counter() - t0)
"""


def first_call_s(cache_dir: str) -> float:
    """Wall time of a fresh process from import to its first 10 s plant step."""
    env = {**os.environ, "TRUCKCOOL_CACHE_DIR": cache_dir}
    out = subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, check=True,
                         capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(min_time_s: float) -> None:
    p = CircuitParams().to_vector()
    m = model()
    rng = np.random.default_rng(1)
    x = np.array([70.0, 62.0, 68.0, 50.0, 45.0])
    u = np.array([5e3, 1.8e4, 80.0, 0.6, 35.0, 1500.0, 3000.0])
    f_native = compiled(m.f)

    print("derivative evaluations per second (single point)")
    _line("numpy wrapper derivatives(x, u)", _rate(lambda: derivatives(x, u), min_time_s), "/s")
    _line("model().f(x, u, p) (CasADi VM)", _rate(lambda: m.f(x, u, p), min_time_s), "/s")
    _line("compiled(model().f)(x, u, p)", _rate(lambda: f_native(x, u, p), min_time_s), "/s")
    print("derivative evaluations per second (batched over N points, one call)")
    for n in (100, 10_000):
        xs = rng.uniform(20, 90, (N_X, n))
        us = np.tile(u[:, None], (1, n))
        for label, fun in (("VM", m.f), ("compiled", f_native)):
            rate = _rate(lambda fun=fun, xs=xs, us=us: fun(xs, us, p), min_time_s) * n
            _line(f"model().f, N = {n}, {label}", rate, "points/s")
        rate = _rate(lambda xs=xs, us=us: derivatives(xs.T, us.T), min_time_s) * n
        _line(f"derivatives(xs, us), N = {n}", rate, "points/s")

    plant = Plant()
    print("plant steps per second (Plant.step loop, compiled Rosenbrock, 1 s substeps)")
    for dt in (1.0, 10.0):
        rate = _rate(lambda dt=dt: plant.step(x, u, dt), min_time_s)
        _line(f"Plant.step, dt = {dt:.0f} s ({plant.substeps(dt)} substeps)", rate, "steps/s")

    for dt in (1.0, 10.0):
        stepper = plant.stepper(dt)
        rate = _rate(lambda stepper=stepper: stepper(x, u), min_time_s)
        _line(f"Plant.stepper (buffers), dt = {dt:.0f} s", rate, "steps/s")

    print(f"a 9.7 h day of 1 s open-loop steps ({DAY_STEPS} steps, inputs varying every second)")
    inputs = day_inputs(DAY_STEPS)
    x0 = np.full(N_X, 30.0)
    times = []
    for _ in range(2):  # the first call builds the chunked mapaccum functions
        t0 = time.perf_counter()
        traj = plant.simulate(x0, inputs, 1.0)
        times.append(time.perf_counter() - t0)
    assert np.all(np.isfinite(traj))
    _secs("Plant.simulate, first call (with set-up)", times[0])
    _secs(f"Plant.simulate ({DAY_STEPS / times[1]:,.0f}x real time)", times[1])
    stepper = plant.stepper(1.0)
    t0 = time.perf_counter()
    x_k = x0
    for u_k in inputs:
        x_k = stepper(x_k, u_k)
    _secs("Plant.stepper loop", time.perf_counter() - t0)
    np.testing.assert_allclose(x_k, traj[-1], rtol=1e-10)
    t0 = time.perf_counter()
    x_k = x0
    for k in range(3000):
        x_k = plant.step(x_k, inputs[k], 1.0)
    _secs("Plant.step loop (3000 steps timed, scaled)",
          (time.perf_counter() - t0) / 3000 * DAY_STEPS)

    print("first call in a fresh process (import + build + first 10 s plant step)")
    with tempfile.TemporaryDirectory() as empty_cache:
        _secs("empty cache (includes the C compilation)", first_call_s(empty_cache))
        _secs("compiled library cached", first_call_s(empty_cache))

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-time", type=float, default=1.0,
                        help="seconds to time each figure over (default 1)")
    main(parser.parse_args().min_time)
