"""Nonlinear least-squares identification of the Table 4 parameters (paper 3.8, SPEC 8).

The cost is the sum of squared residuals of T_cl1, T_M and T_oil together, equal weights, at
every raw sample of the identification window; SciPy ``least_squares`` with the
trust-region-reflective method ("trf"), xtol = ftol = 1e-3, at most 100 function evaluations,
the residual Jacobian from the exact forward sensitivities of :mod:`.trajectory`. Unknowns are
normalised by their Table 4 initial values.

Initial state of the simulation: T_M, T_oil and T_cl1 (and T_aux, T_cl2 if the file has
``t_aux_c``/``t_cl2_c``) are read at t0 from a straight line fitted to the first
``INITIAL_FIT_SAMPLES`` samples of each sensor (less white noise than one sample, and no lag
when the record does not start at rest); without those sensors T_aux and T_cl2 equal the
initial T_cl1 (the campaign starts from a soak; the paper's bench had neither sensor).

Uncertainty (intervals, identifiability, correlation) is :mod:`.uncertainty`'s, computed at the
solution from the residuals and their Jacobian.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from truckcool.errors import InputError
from truckcool.identification.dataformat import Campaign
from truckcool.identification.parameters import TABLE4_PARAMETERS, EstimatedParameter
from truckcool.identification.trajectory import TrajectoryModel
from truckcool.identification.uncertainty import Z95, FitUncertainty, fit_uncertainty
from truckcool.params import CircuitParams

MEASURED_STATE_INDEX = (3, 0, 1)
"""Rows of the state measured by the three sensors: T_cl1, T_M, T_oil."""
SIGNALS = ("t_cl1", "t_m", "t_oil")
OFFSET_NAMES = ("offset_t_cl1_k", "offset_t_m_k", "offset_t_oil_k")
"""Names of the optional sensor-offset unknowns (FitSettings.estimate_offsets)."""

@dataclass(frozen=True)
class FitSettings:
    """Solver settings of the identification (paper 3.8)."""

    method: Literal["trf", "dogbox"] = "trf"
    """Bounded SciPy least-squares method (the paper: trust-region-reflective)."""
    xtol: float = 1e-3
    ftol: float = 1e-3
    gtol: float = 1e-8
    max_nfev: int = 100
    estimate_offsets: bool = False
    """Extension, not in the paper: also estimate a constant offset of each of the three
    sensors (K, within +- ``offset_bound_k``); residual = simulated + offset - measured and
    the initial state is corrected by the offsets."""
    offset_bound_k: float = 3.29


@dataclass
class ParameterEstimate:
    """Result for one parameter, physical units."""

    name: str
    unit: str
    initial: float
    final: float
    lower: float
    upper: float
    std: float
    ci95: tuple[float, float]
    identifiable: bool
    reason: str

    def as_dict(self) -> dict:
        """This estimate as a JSON-ready dict (unit, initial, final, bounds, std, ci95, identifiable, reason)."""
        return {"unit": self.unit, "initial": self.initial, "final": self.final,
                "bounds": [self.lower, self.upper], "std": self.std, "ci95": list(self.ci95),
                "identifiable": self.identifiable, "reason": self.reason}


@dataclass
class FitResult:
    """What :func:`fit_parameters` returns."""

    estimates: list[ParameterEstimate]
    params: CircuitParams
    cost: float
    initial_cost: float
    rms_c: float
    n_residuals: int
    nfev: int
    njev: int
    status: int
    message: str
    wall_s: float
    correlation: np.ndarray
    x0: np.ndarray
    offsets_k: np.ndarray = field(default_factory=lambda: np.zeros(3))
    history: list[tuple[int, float]] = field(default_factory=list)


INITIAL_FIT_SAMPLES = 10
"""Samples at the start of a record whose straight-line fit gives the initial state."""


def _at_start(t_s: np.ndarray, y: np.ndarray) -> float:
    n = min(INITIAL_FIT_SAMPLES, y.size)
    if n < 3:
        return float(y[0])
    slope, intercept = np.polyfit(t_s[:n] - t_s[0], y[:n], 1)
    return float(intercept)


def initial_state(campaign: Campaign) -> np.ndarray:
    """Initial state [T_M, T_oil, T_aux, T_cl1, T_cl2] at the first sample (module doc).

    Parameters
    ----------
    campaign : Campaign
        The campaign (readings in canonical units).

    Returns
    -------
    numpy.ndarray
        Shape (5,), degC.
    """
    t = campaign.t_s
    t_cl1 = _at_start(t, campaign.t_cl1_c)
    t_aux = t_cl1 if campaign.t_aux_c is None else _at_start(t, campaign.t_aux_c)
    t_cl2 = t_cl1 if campaign.t_cl2_c is None else _at_start(t, campaign.t_cl2_c)
    return np.array([_at_start(t, campaign.t_m_c), _at_start(t, campaign.t_oil_c), t_aux, t_cl1,
                     t_cl2], float)


def fit_parameters(campaign: Campaign, *, parameters: tuple[EstimatedParameter, ...] = TABLE4_PARAMETERS,
                   start: dict[str, float] | None = None, base: CircuitParams | None = None,
                   settings: FitSettings | None = None,
                   progress: Callable[[int, float], None] | None = None) -> FitResult:
    """Estimate ``parameters`` from a campaign (the whole campaign is the fit window).

    Parameters
    ----------
    campaign : Campaign
        The identification window.
    parameters : tuple of EstimatedParameter
        Unknowns with start and bounds (default Table 4).
    start : dict, optional
        Start values overriding the ``initial`` of some parameters (physical units).
    base : CircuitParams, optional
        Values of the fields that are not estimated (default Appendix A).
    settings : FitSettings, optional
    progress : callable, optional
        Called as ``progress(evaluation, cost)`` after each residual evaluation.

    Returns
    -------
    FitResult
    """
    base = base or CircuitParams()
    settings = settings or FitSettings()
    if settings.method not in ("trf", "dogbox"):
        raise ValueError(f"method must be 'trf' or 'dogbox' (bounded), got {settings.method!r}")
    names = tuple(p.name for p in parameters)
    n_p = len(names)
    n_b = len(OFFSET_NAMES) if settings.estimate_offsets else 0
    bound_b = settings.offset_bound_k
    scale = np.array([abs(p.initial) for p in parameters])
    start_phys = np.array([(start or {}).get(p.name, p.initial) for p in parameters])
    lower = np.concatenate([[p.lower for p in parameters] / scale, np.full(n_b, -bound_b)])
    upper = np.concatenate([[p.upper for p in parameters] / scale, np.full(n_b, bound_b)])
    theta0 = np.clip(np.concatenate([start_phys / scale, np.zeros(n_b)]), lower, upper)
    model = TrajectoryModel(names, scale, base, campaign.dt_s, x0_sensitivities=n_b > 0)
    x0_meas = initial_state(campaign)
    d_x0_d_b = offset_map(campaign)[:, :n_b]
    u = campaign.inputs()
    y = campaign.measured()
    idx = list(MEASURED_STATE_INDEX)
    cache: dict[str, np.ndarray] = {}
    history: list[tuple[int, float]] = []

    def evaluate(theta):
        key = theta.tobytes()
        if cache.get("key") != key:
            b = theta[n_p:]
            if n_b:
                states, sens, sens_x0 = model.simulate(theta[:n_p], x0_meas - d_x0_d_b @ b, u,
                                                       sensitivities=True, x0_sensitivities=True)
                # d(sim + b)/db = -(d sim / d x0) (d x0 / d b) + I
                j_b = np.eye(n_b)[None] - sens_x0[:, idx, :] @ d_x0_d_b
                jac = np.concatenate([sens[:, idx, :], j_b], axis=2)
                resid = states[:, idx] + b - y
            else:
                states, sens = model.simulate(theta, x0_meas, u, sensitivities=True)
                jac, resid = sens[:, idx, :], states[:, idx] - y
            cache.update(key=key, r=resid.ravel(), J=jac.reshape(-1, n_p + n_b))
            cost = 0.5 * float(cache["r"] @ cache["r"])
            history.append((len(history) + 1, cost))
            if progress is not None:
                progress(len(history), cost)
        return cache

    t0 = time.perf_counter()
    # The trust-region SVDs of a (3N x 12) Jacobian are slower multi-threaded on a busy
    # machine than on one core; limit BLAS threads for the fit only.
    with threadpool_limits(limits=1, user_api="blas"):
        initial_cost = 0.5 * float(evaluate(theta0)["r"] @ evaluate(theta0)["r"])
        if not np.isfinite(initial_cost):
            raise InputError("the model with the start parameters gives non-finite "
                             "temperatures on this record; check the inputs and their units",
                             path=campaign.source)
        sol = least_squares(lambda th: evaluate(th)["r"], theta0,
                            jac=lambda th: evaluate(th)["J"], bounds=(lower, upper),
                            method=settings.method, xtol=settings.xtol, ftol=settings.ftol,
                            gtol=settings.gtol, max_nfev=settings.max_nfev, x_scale=1.0)
    wall = time.perf_counter() - t0
    jac = evaluate(sol.x)["J"]
    m = jac.shape[0]
    # Magnitude each unknown is judged against: its value; an offset, its bound.
    ref = np.concatenate([np.abs(sol.x[:n_p]), np.full(n_b, bound_b)])
    unc = fit_uncertainty(jac, evaluate(sol.x)["r"], float(sol.cost), ref,
                          names + OFFSET_NAMES[:n_b], n_signals=len(idx))
    final = sol.x * np.concatenate([scale, np.ones(n_b)])
    estimates = _estimates(parameters, start_phys, final, scale, unc, n_b, bound_b)
    fitted = CircuitParams.from_vector(final[:n_p], base=base, names=names)
    offsets = np.zeros(len(idx))
    offsets[:n_b] = final[n_p:]
    return FitResult(estimates=estimates, params=fitted, cost=float(sol.cost),
                     initial_cost=initial_cost, rms_c=float(np.sqrt(2 * sol.cost / m)),
                     n_residuals=m, nfev=int(sol.nfev), njev=int(sol.njev or 0),
                     status=int(sol.status), message=str(sol.message), wall_s=wall,
                     correlation=unc.correlation, x0=x0_meas - d_x0_d_b @ final[n_p:],
                     offsets_k=offsets, history=history)


def _estimates(parameters: tuple[EstimatedParameter, ...], start_phys: np.ndarray,
               final: np.ndarray, scale: np.ndarray, unc: FitUncertainty, n_b: int,
               bound_b: float) -> list[ParameterEstimate]:
    """One :class:`ParameterEstimate` per unknown (the parameters, then the offsets), physical
    units: ``final`` the solution, ``scale`` the parameters' normalisation."""
    n_p = len(parameters)
    rows = [(p.name, p.unit, float(start_phys[i]), p.lower, p.upper, p.strictly_positive)
            for i, p in enumerate(parameters)]
    rows += [(name, "K", 0.0, -bound_b, bound_b, False) for name in OFFSET_NAMES[:n_b]]
    estimates = []
    for i, (name, unit, initial, lo, hi, positive) in enumerate(rows):
        std = float(unc.std[i] * (scale[i] if i < n_p else 1.0))
        ok, reason = unc.verdicts[i]
        estimates.append(ParameterEstimate(
            name=name, unit=unit, initial=initial, final=float(final[i]), lower=lo, upper=hi,
            std=std, ci95=interval95(float(final[i]), std, positive, (lo, hi)),
            identifiable=ok, reason=reason))
    return estimates


def interval95(value: float, std: float, positive: bool,
               bounds: tuple[float, float] = (-np.inf, np.inf)) -> tuple[float, float]:
    """95 % interval of an estimate, within the parameter's physical ``bounds``.

    On the log scale for a strictly positive parameter (``value exp(+-1.96 std / value)``,
    the delta method on ``ln value``: never below zero, as a mass or a resistance cannot be);
    else ``value +- 1.96 std`` clipped to the bounds (an exponent or a heat-transfer
    coefficient is not negative either).

    Parameters
    ----------
    value : float
        The estimate.
    std : float
        Its standard deviation, same unit.
    positive : bool
        Whether the parameter is strictly positive (log-scale interval).
    bounds : tuple of float
        Physical bounds of the parameter.

    Returns
    -------
    tuple of float
        (lower, upper).
    """
    if positive and value > 0:
        with np.errstate(over="ignore"):
            factor = float(np.exp(Z95 * std / value))
        return (value / factor, value * factor)
    lo, hi = bounds
    return (max(value - Z95 * std, lo), min(value + Z95 * std, hi))


def offset_map(campaign: Campaign) -> np.ndarray:
    """d x0 / d offsets (5 x 3): how the three sensor offsets enter the initial state.

    T_cl1, T_M, T_oil start at their (offset-corrected) readings; T_aux and T_cl2 follow the
    T_cl1 reading when they have no sensor of their own.

    Parameters
    ----------
    campaign : Campaign
        The campaign (readings in canonical units).

    Returns
    -------
    numpy.ndarray
        Shape (5, 3).
    """
    d = np.zeros((5, 3))
    d[3, 0] = d[0, 1] = d[1, 2] = 1.0
    if campaign.t_aux_c is None:
        d[2, 0] = 1.0
    if campaign.t_cl2_c is None:
        d[4, 0] = 1.0
    return d
