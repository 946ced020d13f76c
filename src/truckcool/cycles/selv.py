"""A synthetic ``selv-like`` cycle built from the published statistics of the SeLv cycle.

The SeLv cycle (recorded on highway and rural roads in western Germany) is not public; the paper
quotes (sections 3.4, 4.2): 34 895 s (9.7 h), about 550 km, 95 % of acceleration events 24 s or
shorter and the longest 56 s, and the longest continuous climb above 2 % grade about 310 s with a
mean grade of 5.8 % and a maximum of 7.9 %. This module generates a distance-based cycle with
those properties, deterministically from a seed:

* a route of alternating highway (target 80-85 km/h, roadworks at 60 km/h) and rural sections
  (70 / 60 km/h, villages at 50 km/h with junctions at 30 km/h and traffic-light stops);
* rolling terrain (smooth random hills, highway grades within +-4 %, rural within +-6 %, every
  stretch above 2 % kept short) and one long climb whose grade rises to 7.9 % with a mean of
  5.8 % above 2 %, sized so that the truck needs about 310 s for it;
* a rest stop (the driver's break) whose length fills the cycle to exactly 34 895 s once the
  reference truck has been driven with the driver model; the cycle carries it as a stop to be
  sized (:data:`FILL_TO_S`), the driver model (:mod:`truckcool.vehicle.driver`) sizes it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from truckcool.cycles.model import Cycle
from truckcool.params import ParamsBase, quantity

PAPER = "paper 3.4 / 4.2 (SeLv statistics)"


class SelvLikeParams(ParamsBase):
    """Targets and shape parameters of the synthetic SeLv-like cycle."""

    seed: int = 20260613
    duration_s: float = quantity(34895.0, "s", PAPER, "Total duration to reach.", gt=0)
    distance_km: float = quantity(550.0, "km", PAPER, "Route length.", gt=0)
    highway_share: float = quantity(0.40, "-", "surrogate",
                                    "Share of the distance on highways.", ge=0, le=1)
    climb_max_pct: float = quantity(7.9, "%", PAPER, "Steepest grade of the long climb.", gt=0)
    climb_mean_pct: float = quantity(5.8, "%", PAPER, "Mean grade of the long climb above 2 %.",
                                     gt=0)
    climb_length_m: float = quantity(4950.0, "m", "surrogate (sized for about 310 s)",
                                     "Length of the long climb above 2 %.", gt=0)
    ds_m: float = quantity(25.0, "m", "surrogate", "Distance step of the generated rows.", gt=0)


def _hills(rng: np.random.Generator, n: int, ds: float, amp_pct: float,
           wavelength_m: float) -> np.ndarray:
    """Smooth random grade profile: filtered noise, scaled to ``amp_pct`` and clipped."""
    k = max(int(wavelength_m / ds), 3)
    noise = rng.standard_normal(n + 4 * k)
    kernel = np.hanning(2 * k + 1)
    g = np.convolve(noise, kernel / kernel.sum(), mode="same")[2 * k: 2 * k + n]
    g = g / (np.std(g) + 1e-12) * amp_pct * 0.45
    return np.clip(g, -amp_pct, amp_pct)


def _limit_climbs(grade: np.ndarray, ds: float, max_len_m: float) -> np.ndarray:
    """Flatten every stretch above 2 % that is longer than ``max_len_m`` down to 2 %."""
    from truckcool.cycles.stats import runs

    g = grade.copy()
    for a, b in runs(g > 2.0):
        if (b - a) * ds > max_len_m:
            keep = int(max_len_m / ds)
            mid = a + keep
            g[mid:b] = np.minimum(g[mid:b], 1.9)
    return g


def _long_climb(ds: float, sp: SelvLikeParams) -> np.ndarray:
    """Grade rows of the long climb: ramps in, a body averaging climb_mean, one peak, ramps out."""
    n = int(sp.climb_length_m / ds)
    x = np.linspace(0.0, 1.0, n)
    # a plateau with a peak at two thirds of the climb; the peak weight is fitted (bisection)
    # so that the grade spans 2.05 % .. climb_max with the published mean
    base = 1.0 - np.abs(2 * x - 1.0) ** 4
    peak = np.exp(-((x - 0.66) / 0.06) ** 2)
    lo, hi = 0.0, 20.0
    for _ in range(60):
        w = 0.5 * (lo + hi)
        shape = base + w * peak
        g = 2.05 + (shape - shape.min()) / (shape.max() - shape.min()) * (sp.climb_max_pct - 2.05)
        if g.mean() > sp.climb_mean_pct:
            lo = w
        else:
            hi = w
    ramp = np.linspace(0.0, 2.0, 12)
    return np.concatenate([ramp, g, ramp[::-1]])


def generate_rows(sp: SelvLikeParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows (s_m, v_kmh, grade_pct, stop_s) of the route, before the break is sized.

    Parameters
    ----------
    sp : SelvLikeParams
        The route's statistics and seed.

    Returns
    -------
    tuple of numpy.ndarray
        ``s_m`` (m), ``v_kmh`` (km/h), ``grade_pct`` (%), ``stop_s`` (s), one entry per row.
    """
    rng = np.random.default_rng(sp.seed)
    ds = sp.ds_m
    total = sp.distance_km * 1000.0
    speeds, grades, stops = [], [], []

    def add(length_m: float, v: float, amp: float) -> None:
        n = max(int(length_m / ds), 1)
        speeds.extend([v] * n)
        grades.extend(_limit_climbs(_hills(rng, n, ds, amp, 600.0), ds, 700.0).tolist())
        stops.extend([0.0] * n)

    def stop(seconds: float) -> None:
        speeds.append(0.0)
        grades.append(0.0)
        stops.append(float(seconds))

    stop(30.0)
    done, highway = 0.0, False
    climb_at = 0.38 * total
    climb_done = break_done = False
    while done < total:
        highway = not highway
        if highway:
            length = rng.uniform(25e3, 60e3)
            sub = 0.0
            while sub < length:
                piece = rng.uniform(3e3, 12e3)
                v = rng.choice([80.0, 82.0, 85.0], p=[0.35, 0.35, 0.30])
                if rng.random() < 0.06:
                    v = 60.0  # roadworks
                add(piece, v, 3.0)
                sub += piece
            done += sub
        else:
            mean_rural = 42.5e3 * (1.0 - sp.highway_share) / max(sp.highway_share, 1e-3)
            length = rng.uniform(0.4, 1.6) * mean_rural
            sub = 0.0
            while sub < length:
                kind = rng.random()
                if kind < 0.45:  # village: 50 km/h with a junction or a traffic light
                    add(rng.uniform(400, 1200), 50.0, 2.0)
                    if rng.random() < 0.5:
                        stop(float(rng.integers(10, 45)))
                    else:
                        add(60.0, 30.0, 0.5)
                    add(rng.uniform(300, 900), 50.0, 2.0)
                    sub += 1500.0
                else:
                    piece = rng.uniform(2e3, 7e3)
                    add(piece, float(rng.choice([60.0, 70.0], p=[0.7, 0.3])), 4.5)
                    sub += piece
            done += sub
        if not climb_done and done >= climb_at:
            add(800.0, 70.0, 0.5)
            g = _long_climb(ds, sp)
            speeds.extend([70.0] * len(g))
            grades.extend(g.tolist())
            stops.extend([0.0] * len(g))
            add(800.0, 70.0, 0.5)
            done += 1600.0 + len(g) * ds
            climb_done = True
        if not break_done and done >= 0.5 * total:
            stop(0.0)  # placeholder: the driver's break, sized in selv_like_cycle()
            # back onto the highway from the rest area: a long run-up on a slight rise
            speeds.extend([85.0] * int(2500.0 / ds))
            grades.extend([1.9] * int(2500.0 / ds))
            stops.extend([0.0] * int(2500.0 / ds))
            done += 2500.0
            break_done = True
    stop(10.0)
    v = np.asarray(speeds)
    s = np.arange(len(v)) * ds
    # scale to the exact route length
    s = s * (total / s[-1])
    return s, v, np.round(np.asarray(grades), 3), np.asarray(stops)


FILL_TO_S = "fill_to_s"
"""``Cycle.notes`` key: the duration (s) the stop at row ``notes[FILL_ROW]`` fills the cycle to,
once driven. Sizing it needs the driver model, which lives with the vehicle (this package is
below it): :func:`truckcool.vehicle.sized_cycle` does it, :func:`truckcool.vehicle.drive` calls
that."""
FILL_ROW = "fill_row"
"""``Cycle.notes`` key: the row of the stop that :data:`FILL_TO_S` sizes."""


@lru_cache(maxsize=4)
def _cached(sp: SelvLikeParams) -> Cycle:
    s, v, grade, stop = generate_rows(sp)
    # the break: the first zero-length stop placeholder after the start
    idx = [i for i in range(1, len(stop) - 1) if v[i] == 0 and stop[i] == 0][0]
    for arr in (s, v, grade, stop):
        arr.setflags(write=False)
    return Cycle(name="selv-like", kind="distance", s_m=s, v_kmh=v, grade_pct=grade,
                 stop_s=stop, source=f"generated by truckcool.cycles.selv (seed {sp.seed})",
                 notes={FILL_TO_S: sp.duration_s, FILL_ROW: idx})


def selv_like_cycle(params: SelvLikeParams | None = None) -> Cycle:
    """The synthetic SeLv-like cycle (deterministic for given parameters and seed).

    The driver's break is a stop of 0 s here, marked with :data:`FILL_TO_S` and :data:`FILL_ROW`:
    driving the cycle (:func:`truckcool.vehicle.drive`) sizes it so that the reference truck
    needs ``params.duration_s`` in all.

    Parameters
    ----------
    params : SelvLikeParams, optional
        Statistics and seed (default: the SeLv cycle's published figures).

    Returns
    -------
    Cycle
        The distance-based cycle (named ``selv-like``).
    """
    return _cached(params or SelvLikeParams())
