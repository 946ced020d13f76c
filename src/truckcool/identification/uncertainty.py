"""Uncertainty of an identification: intervals, identifiability, correlation (paper 3.8).

With the residual variance s^2 = 2 cost / (m - n), inflated by the residuals'
integrated autocorrelation time tau (1 Hz residuals of a thermal model are far from white:
sensor offsets and model error are slow), the covariance is tau s^2 (J^T J)^-1, J at the
solution (computed through the SVD of J with its columns scaled to
relative changes, no truncation: a flat direction shows as a huge interval, not as zero);
95 % intervals are +- 1.96 standard deviations. Intervals and the identifiability verdict
(:func:`identifiability`) use the effective noise level max(s sqrt(tau), SENSOR_SIGMA_REF_C),
so they stay meaningful for noise-free data. A constant sensor offset still biases the
estimates beyond these intervals (it is not noise that averages out).

The fit itself (SciPy ``least_squares``) is :mod:`truckcool.identification.estimation`'s; it calls
:func:`fit_uncertainty` at the solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SENSOR_SIGMA_REF_C = 0.3
"""Noise level (K) below which the identifiability verdict does not trust the residuals: the
white noise of a good bench sensor (the virtual bench's, :class:`.bench.SensorNoise`)."""
REL_CI_LIMIT = 0.10
"""A parameter is identifiable if its 95 % interval half-width is below this share of it."""
CORRELATION_LIMIT = 0.95
"""``|correlation|`` above which the reason names the partner (only a combination is fixed)."""
Z95 = 1.96
"""Half-width of a 95 % interval in standard deviations."""


@dataclass(frozen=True)
class FitUncertainty:
    """Uncertainty of the unknowns at a solution (in the unknowns' own, normalised units).

    Attributes
    ----------
    sigma_eff_c : float
        Effective noise level, K: max(s sqrt(tau), SENSOR_SIGMA_REF_C).
    std : numpy.ndarray
        Standard deviation of each unknown.
    correlation : numpy.ndarray
        Correlation matrix of the unknowns.
    verdicts : list of (bool, str)
        :func:`identifiability` of each unknown.
    """

    sigma_eff_c: float
    std: np.ndarray
    correlation: np.ndarray
    verdicts: list[tuple[bool, str]]


def fit_uncertainty(jac: np.ndarray, residuals: np.ndarray, cost: float, ref: np.ndarray,
                    names: tuple[str, ...], n_signals: int) -> FitUncertainty:
    """Intervals, correlation and identifiability at a least-squares solution (module doc).

    Parameters
    ----------
    jac : numpy.ndarray
        Residual Jacobian (m x n) at the solution, with respect to the unknowns.
    residuals : numpy.ndarray
        The m residuals, sample-major with ``n_signals`` signals per sample.
    cost : float
        Half the sum of squared residuals.
    ref : numpy.ndarray
        Magnitude each unknown is judged against (its value, or a scale for one near 0).
    names : tuple of str
        Names of the unknowns (for the verdicts' reasons).
    n_signals : int
        Signals per sample (the columns whose autocorrelation time is averaged).

    Returns
    -------
    FitUncertainty
        Effective noise level, standard deviations, correlation and identifiability verdicts.
    """
    m, n = jac.shape
    sigma = float(np.sqrt(2 * cost / max(m - n, 1)))
    tau = autocorrelation_time(np.asarray(residuals).reshape(-1, n_signals))
    sigma_eff = max(sigma * np.sqrt(tau), SENSOR_SIGMA_REF_C)
    cov_unit = unit_covariance(jac, ref)
    return FitUncertainty(sigma_eff_c=sigma_eff, std=sigma_eff * np.sqrt(np.diag(cov_unit)),
                          correlation=correlation(cov_unit),
                          verdicts=identifiability(cov_unit, ref, names, sigma_eff))


def autocorrelation_time(residuals: np.ndarray) -> float:
    """Integrated autocorrelation time (samples) of residual series, mean over the columns.

    tau = 1 + 2 sum_k rho_k, summed until rho first falls below zero; white residuals give 1.
    m correlated residuals carry about m / tau independent ones, so variances scale by tau.

    Parameters
    ----------
    residuals : numpy.ndarray
        Shape (m, k): k residual series of m samples.

    Returns
    -------
    float
        tau, samples (>= 1).
    """
    taus = []
    for r in np.atleast_2d(residuals.T):
        r = r - r.mean()
        n = r.size
        spec = np.fft.rfft(r, 2 * n)
        acf = np.fft.irfft(spec * np.conj(spec))[:n]
        if acf[0] <= 0:
            taus.append(1.0)
            continue
        rho = acf / acf[0]
        stop = np.flatnonzero(rho < 0)
        k = int(stop[0]) if stop.size else n
        taus.append(float(min(1 + 2 * rho[1:k].sum(), n / 10)))
    return max(1.0, float(np.mean(taus)))


def unit_covariance(jac: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(J^T J)^-1 for unit noise, through the SVD of J with columns scaled by ``|theta|``.

    ``theta``: the magnitudes of the unknowns (their values, or a scale for those near 0).
    Zero singular values (a parameter without any influence) give infinite variances.

    Parameters
    ----------
    jac : numpy.ndarray
        Residual Jacobian (m x n).
    theta : numpy.ndarray
        Magnitudes of the unknowns (n).

    Returns
    -------
    numpy.ndarray
        Covariance (n x n) for unit residual variance.
    """
    rel = np.where(np.abs(theta) > 0, np.abs(theta), 1.0)
    if not np.all(np.isfinite(jac)):
        return np.full((len(theta), len(theta)), np.inf)
    _, s, vt = np.linalg.svd(jac * rel, full_matrices=False)
    null = s <= 1e-14 * max(s.max(), 1e-300)
    cov_rel = (vt[~null].T / s[~null] ** 2) @ vt[~null]
    # A direction with no influence at all: every parameter taking part in it is unbounded.
    in_null = np.any(np.abs(vt[null]) > 1e-12, axis=0) if null.any() else np.zeros(len(s), bool)
    cov_rel[in_null, :] = np.inf
    cov_rel[:, in_null] = np.inf
    return cov_rel * np.outer(rel, rel)


def correlation(cov: np.ndarray) -> np.ndarray:
    """Correlation matrix of a covariance (NaN where a variance is not finite).

    Parameters
    ----------
    cov : numpy.ndarray
        Covariance matrix (n x n).

    Returns
    -------
    numpy.ndarray
        Correlation matrix (n x n).
    """
    d = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        return cov / np.outer(d, d)


def identifiability(cov_unit: np.ndarray, theta: np.ndarray, names: tuple[str, ...],
                    sigma_c: float) -> list[tuple[bool, str]]:
    """Per parameter: (identifiable, reason).

    Identifiable means: with residual noise ``sigma_c`` (K), the 95 % interval half-width
    1.96 sigma sqrt((J^T J)^-1_ii) is below ``REL_CI_LIMIT`` of the value. Otherwise the cost
    is too flat in that parameter, usually because another one compensates for it: the
    reason names the most correlated partner when ``|r| > CORRELATION_LIMIT``.

    Parameters
    ----------
    cov_unit : numpy.ndarray
        Covariance for unit noise (:func:`unit_covariance`).
    theta : numpy.ndarray
        The estimates.
    names : tuple of str
        Parameter names.
    sigma_c : float
        Residual noise level, K.

    Returns
    -------
    list of (bool, str)
        Per parameter.
    """
    corr = correlation(cov_unit)
    out = []
    for i in range(len(names)):
        half = Z95 * sigma_c * np.sqrt(cov_unit[i, i])
        rel = half / abs(theta[i]) if theta[i] != 0 else np.inf
        if not np.isfinite(cov_unit[i, i]):
            out.append((False, "flat cost: no influence on the measured temperatures"))
            continue
        partners = [(abs(corr[i, j]), names[j]) for j in range(len(names))
                    if j != i and np.isfinite(corr[i, j])]
        r_max, partner = max(partners) if partners else (0.0, "-")
        text = (f"95 % CI +-{100 * rel:.3g} % at {sigma_c:.2g} K effective noise; "
                f"max |r| {r_max:.3f} ({partner})")
        if rel < REL_CI_LIMIT:
            out.append((True, text))
        elif r_max > CORRELATION_LIMIT:
            out.append((False, f"correlated: {text}"))
        else:
            out.append((False, f"flat cost: {text}"))
    return out
