"""Validation of an identified model: free-run simulation, metrics, the Fig. 9-style plot.

The model with the fitted parameters is simulated over the whole record from the initial
state of :func:`.estimation.initial_state`, in one open-loop run: the validation window
therefore starts from the identification window's final *simulated* state (no re-start from
measurements, so nothing of the validation data enters the prediction). Metrics per signal
and window (paper Eqs. 2-4): RMSE; NRMSE = RMSE / (max - min of the measured signal in the
window); R^2 = 1 - SS_res / SS_tot about the window's measured mean.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from truckcool.identification.dataformat import Campaign
from truckcool.identification.estimation import MEASURED_STATE_INDEX, SIGNALS, initial_state
from truckcool.params import CircuitParams
from truckcool.thermal import Plant

WINDOWS = ("identification", "validation")


def signal_metrics(measured: np.ndarray, simulated: np.ndarray) -> dict[str, float]:
    """RMSE (K), NRMSE (% of the measured range) and R^2 of one signal.

    >>> m = signal_metrics(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0]))
    >>> m["rmse_k"], m["r2"]
    (0.0, 1.0)

    Parameters
    ----------
    measured, simulated : numpy.ndarray
        The signal, degC, same length.

    Returns
    -------
    dict
        ``rmse_k`` (K), ``nrmse_pct`` (%), ``r2``.
    """
    measured = np.asarray(measured, float)
    err = np.asarray(simulated, float) - measured
    rmse = float(np.sqrt(np.mean(err**2)))
    span = float(measured.max() - measured.min())
    ss_tot = float(np.sum((measured - measured.mean()) ** 2))
    return {"rmse_k": rmse,
            "nrmse_pct": 100.0 * rmse / span if span > 0 else float("inf"),
            "r2": 1.0 - float(np.sum(err**2)) / ss_tot if ss_tot > 0 else float("-inf")}


@dataclass
class ValidationResult:
    """Simulated record and metrics ``{signal: {window: {rmse_k, nrmse_pct, r2}}}``."""

    t_s: np.ndarray
    measured: np.ndarray
    simulated: np.ndarray
    split_index: int
    metrics: dict[str, dict[str, dict[str, float]]]


def validate(campaign: Campaign, params: CircuitParams, split_index: int, *, x0=None,
             offsets_k=None) -> ValidationResult:
    """Free-run the model with ``params`` over ``campaign``; metrics on both windows.

    ``split_index`` is the first sample of the validation window; ``x0`` the initial state
    (default :func:`.estimation.initial_state`); ``offsets_k`` estimated sensor offsets
    [T_cl1, T_M, T_oil] (K) added to the simulation to predict the readings (default none).

    Parameters
    ----------
    campaign : Campaign
        The campaign (readings in canonical units).
    params : CircuitParams
        The model's parameters.
    split_index : int
        First sample of the validation window (both windows need at least two samples).
    x0 : array_like, optional
        Initial state, degC.
    offsets_k : array_like, optional
        Estimated sensor offsets [T_cl1, T_M, T_oil], K, added to the simulated
        temperatures (default: none).

    Returns
    -------
    ValidationResult
        Simulated signals and metrics per window.
    """
    if not 1 < split_index < campaign.n_samples - 1:
        raise ValueError("both windows need at least two samples")
    x0 = initial_state(campaign) if x0 is None else np.asarray(x0, float)
    states = Plant(params).simulate(x0, campaign.inputs()[:-1], campaign.dt_s)
    sim = states[:, list(MEASURED_STATE_INDEX)]
    if offsets_k is not None:
        sim = sim + np.asarray(offsets_k, float)
    meas = campaign.measured()
    windows = {"identification": slice(0, split_index),
               "validation": slice(split_index, None)}
    metrics = {s: {w: signal_metrics(meas[sl, i], sim[sl, i]) for w, sl in windows.items()}
               for i, s in enumerate(SIGNALS)}
    return ValidationResult(t_s=campaign.t_s, measured=meas, simulated=sim,
                            split_index=split_index, metrics=metrics)


def plot_validation(result: ValidationResult, path: str | Path, *, title: str = "") -> None:
    """Measured vs simulated T_M, T_oil, T_cl1 with both windows marked (paper Fig. 9).

    Written atomically (temporary file, then rename); a pyplot-free Figure (no backend chosen).

    Parameters
    ----------
    result : ValidationResult
        The validation run.
    path : str or pathlib.Path
        PNG file to write.
    title : str
        Figure title.
    """
    from matplotlib.figure import Figure

    from truckcool.fileio import atomic_path

    t_min = (result.t_s - result.t_s[0]) / 60.0
    split_min = t_min[result.split_index]
    labels = {"t_m": "T_M (motor winding)", "t_oil": "T_oil", "t_cl1": "T_cl1 (coolant)"}
    fig = Figure(figsize=(10, 8.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, sig in zip(axes, ("t_m", "t_oil", "t_cl1"), strict=True):
        i = SIGNALS.index(sig)
        ax.plot(t_min, result.measured[:, i], color="0.55", lw=0.6, label="measured")
        ax.plot(t_min, result.simulated[:, i], color="tab:red", lw=1.2, label="simulated")
        ax.axvspan(split_min, t_min[-1], color="tab:blue", alpha=0.07)
        ax.axvline(split_min, color="tab:blue", lw=0.8, ls="--")
        m = result.metrics[sig]
        ax.set_ylabel(f"{labels[sig]} / degC")
        ax.set_title("   ".join(
            f"{w}: R2 {m[w]['r2']:.3f}, RMSE {m[w]['rmse_k']:.2f} K, NRMSE {m[w]['nrmse_pct']:.2f} %"
            for w in WINDOWS), fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[0].text(0.01, 0.95, "identification", transform=axes[0].transAxes, va="top", fontsize=8)
    axes[0].text(split_min + 1, axes[0].get_ylim()[1], "validation", va="top", fontsize=8,
                 color="tab:blue")
    axes[-1].set_xlabel("time / min")
    if title:
        fig.suptitle(title, fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
