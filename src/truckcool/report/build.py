"""Rebuild a study directory's ``results.csv``, ``tables.md`` and figures from its files.

Reads only ``study.json`` and the per-scenario records and time series, so it works on a
finished, an interrupted or a partly failed study alike, and redraws without simulating.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from truckcool.provenance import recorded_config
from truckcool.report.figures import energy_vs_compute, tcl1_over_distance
from truckcool.report.robustness import robustness_figure, robustness_markdown
from truckcool.report.tables import (
    compare_markdown,
    horizons_markdown,
    results_frame,
    scenarios_markdown,
    weights_markdown,
)
from truckcool.studies.store import StudyStore, write_atomic


@dataclass
class ReportFiles:
    """Paths written by :func:`build_report`."""

    results_csv: Path
    tables_md: Path
    figures: list[Path] = field(default_factory=list)
    n_ok: int = 0
    n_failed: int = 0
    n_missing: int = 0


def _axis(manifest: dict, key: str, scenarios: list[dict]) -> list:
    if key in manifest:
        return list(manifest[key])
    field_name = {"cycles": "cycle", "ambients_c": "ambient_c", "controllers": "controller"}[key]
    return list(dict.fromkeys(s[field_name] for s in scenarios))


def build_report(out_dir: Path, *, figures: bool = True) -> ReportFiles:
    """Write ``results.csv``, ``tables.md`` and (optionally) figures for the study in ``out_dir``.

    Tables list the manifest's scenarios in manifest order; scenarios without a record appear
    as "not run", failed ones with their error.

    Parameters
    ----------
    out_dir : pathlib.Path
        A study folder (``study.json`` and ``scenarios/``).
    figures : bool
        Also draw the figures.

    Returns
    -------
    ReportFiles
        The paths written.
    """
    store = StudyStore(Path(out_dir))
    manifest = store.read_manifest()
    scenarios = manifest["scenarios"]
    records = [store.read_record(s["scenario_id"]) for s in scenarios]
    for rec, s in zip(records, scenarios, strict=True):
        if rec is not None:
            rec["label"] = s.get("label", rec.get("label", ""))  # the manifest names rows
    df = results_frame(records)
    files = ReportFiles(results_csv=store.root / "results.csv", tables_md=store.root / "tables.md")
    files.n_missing = sum(r is None for r in records)
    files.n_ok = int((df["status"] == "ok").sum()) if not df.empty else 0
    files.n_failed = len(df) - files.n_ok
    write_atomic(files.results_csv, df.to_csv(index=False).encode())
    kind = manifest.get("kind", "")
    cycles = _axis(manifest, "cycles", scenarios)
    ambients = _axis(manifest, "ambients_c", scenarios)
    controllers = _axis(manifest, "controllers", scenarios)
    if df.empty:
        text = f"# {kind}\n\nNo scenario has finished yet.\n"
    elif kind == "horizons":
        text = horizons_markdown(df)
    elif kind == "weights":
        text = weights_markdown(df)
    elif kind == "compare":
        text = compare_markdown(df, cycles, ambients, controllers)
    elif kind == "robustness":
        text = robustness_markdown(df)
    elif kind == "pareto":
        from truckcool.report.pareto import pareto_markdown

        text = pareto_markdown(df)
    elif kind == "gap":
        from truckcool.report.pareto import gap_markdown

        text = gap_markdown(df)
    else:
        text = scenarios_markdown(df, f"Study '{kind}'")
    write_atomic(files.tables_md, text.encode())
    if figures and not df.empty:
        fig_dir = store.root / "figures"
        if kind == "compare":
            config = recorded_config(store.root)  # the guides' reference and switch points
            for cycle in cycles:
                p = tcl1_over_distance(records, cycle, ambients, controllers,
                                       store.read_timeseries, fig_dir / f"tcl1_{cycle}.png",
                                       config=config)
                if p:
                    files.figures.append(p)
        elif kind == "horizons":
            p = energy_vs_compute(df, fig_dir / "energy_vs_compute.png")
            if p:
                files.figures.append(p)
        elif kind == "robustness":
            p = robustness_figure(df, fig_dir / "robustness.png")
            if p:
                files.figures.append(p)
        elif kind == "pareto":
            from truckcool.report.pareto import pareto_figure

            p = pareto_figure(df, fig_dir / "pareto.png")
            if p:
                files.figures.append(p)
        elif kind == "gap":
            from truckcool.report.pareto import gap_figure

            p = gap_figure(df, fig_dir / "gap_vs_compute.png")
            if p:
                files.figures.append(p)
    return files
