"""Identify on the first window, validate on the rest, write the results (paper 3.8-3.9).

Default split: t <= 280 min is the identification window (the paper's 40 degC part), the rest
the validation window. Outputs of :func:`write_outputs` in a directory:

* ``parameters.json``: per estimated parameter initial, final, bounds, std, 95 % interval,
  identifiable and why; the fit's provenance (data file, its SHA-256, windows, solver
  settings, evaluations, cost, wall time, truckcool version).
* ``metrics.json``: ``{signal: {window: {rmse_k, nrmse_pct, r2}}}`` for ``t_cl1``, ``t_m``,
  ``t_oil`` and ``identification``, ``validation``.
* ``validation.png``: measured vs simulated, both windows marked (Fig. 9).
* ``params.toml``: every parameter with the fitted values, for ``truckcool.params.load_params``;
* ``validation.csv``: the measured and simulated signals of both windows (for reports).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd

from truckcool.errors import InputError
from truckcool.fileio import write_json, write_text
from truckcool.identification.dataformat import Campaign
from truckcool.identification.estimation import SIGNALS, FitResult, FitSettings, fit_parameters
from truckcool.identification.parameters import TABLE4_PARAMETERS
from truckcool.identification.validation import (
    WINDOWS,
    ValidationResult,
    plot_validation,
    validate,
)
from truckcool.params import CircuitParams, Params, params_to_toml

SPLIT_MIN = 280.0
"""End of the identification window, min after the first sample (paper 3.9)."""


@dataclass
class IdentificationReport:
    """Fit and validation of one campaign."""

    campaign: Campaign
    split_index: int
    fit: FitResult
    validation: ValidationResult
    settings: FitSettings
    provenance: dict

    def parameters_json(self) -> dict:
        """The content of ``parameters.json``: every parameter's fit, the correlation matrix, provenance."""
        names = [e.name for e in self.fit.estimates]
        return {"parameters": {e.name: e.as_dict() for e in self.fit.estimates},
                "correlation": {"names": names, "matrix": self.fit.correlation.tolist()},
                "provenance": self.provenance}

    def metrics_json(self) -> dict:
        """The content of ``metrics.json``: ``{signal: {window: {rmse_k, nrmse_pct, r2}}}``."""
        return self.validation.metrics


def split_index(campaign: Campaign, split_min: float) -> int:
    """First sample of the validation window (t - t0 > split_min).

    Parameters
    ----------
    campaign : Campaign
        The campaign (readings in canonical units).
    split_min : float
        End of the identification window, min.

    Returns
    -------
    int
        Sample index.
    """
    idx = int(np.searchsorted(campaign.t_s - campaign.t_s[0], split_min * 60.0, side="right"))
    if idx < 10 or idx > campaign.n_samples - 10:
        raise InputError(f"split at {split_min:g} min leaves fewer than 10 samples in a window "
                         f"(record: {(campaign.t_s[-1] - campaign.t_s[0]) / 60:.1f} min); "
                         f"choose --split-min inside the record", path=campaign.source)
    return idx


def identify_and_validate(campaign: Campaign, *, split_min: float = SPLIT_MIN,
                          start: dict[str, float] | None = None,
                          settings: FitSettings | None = None,
                          progress: Callable[[int, float], None] | None = None,
                          source_note: str = "",
                          truth: CircuitParams | None = None) -> IdentificationReport:
    """Fit the Table 4 parameters on ``t <= split_min`` and validate on the rest.

    ``truth`` (known for synthetic data only) is recorded beside each estimate.

    Parameters
    ----------
    campaign : Campaign
        The campaign (readings in canonical units).
    split_min : float
        End of the identification window, min after the first sample.
    start : dict, optional
        Start values by parameter name (default: Table 4).
    settings : FitSettings, optional
        Fit options (tolerances, evaluations, sensor offsets).
    progress : callable, optional
        ``progress(evaluations, cost)`` after each evaluation.
    source_note : str
        Where the data came from, for the provenance.
    truth : CircuitParams, optional
        The true parameters (synthetic data).

    Returns
    -------
    IdentificationReport
        Fit, validation and provenance.
    """
    settings = settings or FitSettings()
    k = split_index(campaign, split_min)
    fit = fit_parameters(campaign.slice(0, k), start=start, settings=settings, progress=progress)
    val = validate(campaign, fit.params, k, x0=fit.x0, offsets_k=fit.offsets_k)
    provenance = {
        "data": campaign.source, "data_sha256": _sha256(campaign.source), "note": source_note,
        "samples": campaign.n_samples, "dt_s": campaign.dt_s,
        "identification_window_s": [float(campaign.t_s[0]), float(campaign.t_s[k - 1])],
        "validation_window_s": [float(campaign.t_s[k]), float(campaign.t_s[-1])],
        "validation_start": "identification window's final simulated state (free run)",
        "sensor_offsets_k": (dict(zip(("t_cl1", "t_m", "t_oil"), map(float, fit.offsets_k),
                                      strict=True)) if settings.estimate_offsets
                             else "not estimated (paper procedure)"),
        "initial_state_c": dict(zip(("t_m", "t_oil", "t_aux", "t_cl1", "t_cl2"),
                                    map(float, fit.x0), strict=True)),
        "method": "scipy.optimize.least_squares", "solver": asdict(settings),
        "residuals": "T_cl1, T_M, T_oil, equal weights, every sample",
        "n_residuals": fit.n_residuals, "nfev": fit.nfev, "njev": fit.njev,
        "status": fit.status, "message": fit.message, "initial_cost": fit.initial_cost,
        "final_cost": fit.cost, "rms_residual_c": fit.rms_c, "fit_wall_s": fit.wall_s,
        "start": "paper Table 4" if not start else {**{p.name: p.initial for p in
                                                       TABLE4_PARAMETERS}, **start},
        "truckcool": _version(),
    }
    if truth is not None:
        provenance["true_parameters"] = {e.name: float(getattr(truth, e.name))
                                         for e in fit.estimates}
    return IdentificationReport(campaign=campaign, split_index=k, fit=fit, validation=val,
                                settings=settings, provenance=provenance)


def identify_synthetic(out_dir: str | Path, *, seed: int = 0, hours: float = 6.0,
                       noise_free: bool = False, split_min: float | None = None,
                       settings: FitSettings | None = None,
                       progress: Callable[[int, float], None] | None = None
                       ) -> IdentificationReport:
    """The virtual test bench campaign, written to ``out_dir/campaign.csv``, read back and fitted.

    What ``truckcool identify --synthetic`` does (the fit sees exactly what a user would read
    from the file); the truth is Appendix A (``CircuitParams()``).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output folder.
    seed : int
        Seed of the bench's loads and sensor noise.
    hours : float
        Length of the campaign, h (its phases scale).
    noise_free : bool
        Perfect sensors.
    split_min : float, optional
        End of the identification window, min (default: scaled from 280 of 360).
    settings : FitSettings, optional
        Fit options.
    progress : callable, optional
        ``progress(evaluations, cost)``.

    Returns
    -------
    IdentificationReport
        Fit, validation and provenance.
    """
    from truckcool.identification.bench import BenchSettings, SensorNoise, run_bench
    from truckcool.identification.dataformat import read_campaign, write_campaign

    bench = BenchSettings(duration_h=hours)
    noise = SensorNoise.none() if noise_free else SensorNoise()
    campaign = run_bench(settings=bench, noise=noise, seed=seed)
    path = write_campaign(campaign, Path(out_dir) / "campaign.csv", comment=(
        f"truckcool virtual test bench, seed {seed}, {hours:g} h, sensors {noise}\n"
        "true parameters: CircuitParams() defaults (paper Appendix A)"))
    campaign = read_campaign(path)
    split = split_min if split_min is not None else bench.split_s / 60.0
    return identify_and_validate(campaign, split_min=split, settings=settings,
                                 progress=progress,
                                 source_note=f"virtual test bench, seed {seed}, truth = "
                                             "Appendix A", truth=CircuitParams())


def validation_frame(result: ValidationResult) -> pd.DataFrame:
    """The validation run as a table: ``t_s``, ``window`` and per signal (``t_cl1``, ``t_m``,
    ``t_oil``) ``<signal>_measured_c`` and ``<signal>_simulated_c``.

    Parameters
    ----------
    result : ValidationResult
        The validation run.

    Returns
    -------
    pandas.DataFrame
        One row per sample.
    """
    data: dict = {"t_s": result.t_s,
                  "window": np.where(np.arange(len(result.t_s)) < result.split_index,
                                     WINDOWS[0], WINDOWS[1])}
    for i, sig in enumerate(SIGNALS):
        data[f"{sig}_measured_c"] = result.measured[:, i]
        data[f"{sig}_simulated_c"] = result.simulated[:, i]
    return pd.DataFrame(data)


def write_outputs(report: IdentificationReport, out_dir: str | Path) -> dict[str, Path]:
    """Write the five result files into ``out_dir`` (each atomically).

    Parameters
    ----------
    report : IdentificationReport
        The fit and validation.
    out_dir : str or pathlib.Path
        Output folder (created).

    Returns
    -------
    dict
        ``{file kind: path}``.
    """
    out = Path(out_dir)
    files = {"parameters": out / "parameters.json", "metrics": out / "metrics.json",
             "plot": out / "validation.png", "params_toml": out / "params.toml",
             "validation_csv": out / "validation.csv"}
    write_json(files["parameters"], report.parameters_json())
    write_json(files["metrics"], report.metrics_json())
    write_text(files["validation_csv"], validation_frame(report.validation).to_csv(index=False))
    plot_validation(report.validation, files["plot"],
                    title=f"{Path(report.campaign.source).name}: identified on t <= "
                          f"{report.campaign.t_s[report.split_index - 1] / 60:.0f} min")
    header = (f"MT-circuit parameters identified by truckcool from {report.campaign.source}\n"
              f"Table 4 parameters fitted; all others as given (Appendix A)")
    write_text(files["params_toml"], params_to_toml(Params(circuit=report.fit.params),
                                                    header=header))
    return files


def _sha256(source: str) -> str | None:
    path = Path(source)
    if not path.is_file():
        return None
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _version() -> str:
    try:
        return version("truckcool")
    except PackageNotFoundError:
        return "unknown"
