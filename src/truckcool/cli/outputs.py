"""What every output-writing command does around its run: ``run.json``, the overwrite guard,
the default ``simulate`` folder name and the HTML report.

The commands (``simulate``, ``compare``, ``study horizons|weights``, ``identify``) call these
helpers so the options ``--overwrite`` / ``--no-html`` mean the same everywhere; what
``run.json`` holds and when a folder is refused is defined in :mod:`truckcool.provenance`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Any

import click

from truckcool.fileio import write_bytes
from truckcool.provenance import (
    RUN_JSON,
    check_output_dir,
    config_dict,
    cycle_digest,
    file_sha256,
    identity_hash,
    run_record,
    short_hash,
    write_run_json,
)

SIMULATE_FILES = ("timeseries.parquet", "timeseries.csv", "estimates.parquet", "summary.json",
                  "run.json",
                  "t_cl1.png", "actuators.png", "cooling_power.png", "report.html")
"""Every file ``simulate`` may write; a replaced folder loses those the new run does not."""


def overwrite_option(f):
    """``--overwrite``: replace the results of a folder made with other inputs.

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the option added.
    """
    return click.option("--overwrite", is_flag=True,
                        help="Replace the results in --out even if they were made with another "
                             "configuration (see its run.json).")(f)


def no_html_option(f):
    """``--no-html``: skip ``report.html``.

    Parameters
    ----------
    f : callable
        The click command function.

    Returns
    -------
    callable
        ``f`` with the option added.
    """
    return click.option("--no-html", is_flag=True,
                        help="Do not write the HTML report (report.html).")(f)


def _options() -> dict[str, Any]:
    ctx = click.get_current_context(silent=True)
    return dict(ctx.params) if ctx is not None else {}


def simulate_identity(cycle: str, ambient_c: float | None, controller: str, config, *,
                      cycles_dir=None, duration_s: float | None = None, estimator: str = "none",
                      sensor_noise_k: float | None = None, seed: int = 0,
                      disturbances=None, weather=None, dialect=None,
                      mapping: dict | None = None) -> dict[str, Any]:
    """Everything a ``simulate`` result depends on (the effective config and the options).

    With ``disturbances`` (a logged disturbance file) its hash stands for the cycle's;
    ``weather``, ``dialect`` and ``mapping`` are recorded only when given.

    Parameters
    ----------
    cycle : str
        The cycle (name or path).
    ambient_c : float
        Ambient temperature, degC (None: the file's own).
    controller : str
        Controller kind.
    config : RunConfig
        The effective run configuration.
    cycles_dir : str or pathlib.Path, optional
        Folder of the VECTO files.
    duration_s : float, optional
        Simulated length, s.
    estimator : str
        ``none`` or ``ekf``.
    sensor_noise_k : float, optional
        Sensor noise, K.
    seed : int
        Seed of the run's random generator.
    disturbances, weather : str or pathlib.Path, optional
        A logged disturbance file, a weather file.
    dialect : truckcool.tabular.Dialect, optional
        The CSV dialect given on the command line.
    mapping : dict, optional
        Column mapping of a cycle file.

    Returns
    -------
    dict
        The identity (JSON-ready).
    """
    identity = {"cycle": cycle,
                "cycle_sha256": None if disturbances else cycle_digest(cycle, cycles_dir),
                "ambient_c": None if ambient_c is None else float(ambient_c),
                "controller": controller, "duration_s": duration_s, "estimator": estimator,
                "sensor_noise_k": sensor_noise_k, "seed": seed, "config": config_dict(config)}
    if disturbances is not None:
        identity["disturbances_sha256"] = _digest(disturbances, "disturbance file")
    if weather is not None:
        identity["weather_sha256"] = _digest(weather, "weather file")
    if dialect is not None:
        identity["dialect"] = asdict(dialect)
    if mapping:
        identity["mapping"] = dict(mapping)
    return identity


def _digest(path, what: str) -> str:
    from truckcool.errors import InputError

    if not Path(path).is_file():
        raise InputError(f"{what} not found", path=path)
    return file_sha256(path)


def prepare_simulate(cycle: str, name: str, ambient_c: float, controller: str, config, out,
                     overwrite: bool, **options) -> tuple[Path, dict[str, Any]]:
    """The output folder and ``run.json`` record of a ``simulate`` run; refuse a clash.

    Default folder ``out/<cycle>-<ambient>C-<controller>[-<estimator>]``, with ``-<hash>``
    (8 hex digits of the identity hash) appended whenever the run differs from the package's
    default run of that cycle, ambient and controller (a ``--config``, ``--duration``,
    ``--seed``, ``--forecast``...): the plain name always holds the default run.

    Parameters
    ----------
    cycle : str
        The cycle as given (name or path).
    name : str
        The cycle's name, for the folder.
    ambient_c : float
        Ambient temperature, degC.
    controller : str
        Controller kind.
    config : RunConfig
        The effective run configuration.
    out : pathlib.Path or None
        The folder given with ``--out`` (None: the default name).
    overwrite : bool
        Replace results made with another identity.
    **options
        The other options that define the run (:func:`simulate_identity`).

    Returns
    -------
    tuple
        (output folder, ``run.json`` record).
    """
    from truckcool.simulation.config import RunConfig

    identity = simulate_identity(cycle, ambient_c, controller, config, **options)
    record = run_record("simulate", identity, _options())
    if out is None:
        estimator = options.get("estimator", "none")
        amb = (f"{ambient_c:g}C" if ambient_c is not None
               else f"weather-{Path(options['weather']).stem}" if options.get("weather")
               else "logged" if options.get("disturbances") else "tamb")
        base = f"{name}-{amb}-{controller}" + (f"-{estimator}" if estimator != "none" else "")
        default = simulate_identity(cycle, ambient_c, controller, RunConfig(),
                                    cycles_dir=options.get("cycles_dir"),
                                    disturbances=options.get("disturbances"))
        is_default = identity_hash(default) == record["identity_sha256"]
        out = Path("out") / (base if is_default else f"{base}-{short_hash(record)}")
    check_output_dir(out, record, marker="summary.json", overwrite=overwrite)
    return Path(out), record


def finish_simulate(out: Path, record: dict[str, Any], written: list[str]) -> None:
    """Write ``run.json``; remove files of an earlier run in ``out`` this run did not write.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.
    record : dict
        The run's ``run.json`` record.
    written : list of str
        Names of the files this run wrote.
    """
    write_run_json(out, record)
    for fname in SIMULATE_FILES:
        if fname not in written and fname != "run.json":
            (out / fname).unlink(missing_ok=True)


def prepare_study(kind: str, scenarios, opts: dict[str, Any]) -> dict[str, Any]:
    """The ``run.json`` record of a study; refuse a folder made with another configuration.

    The identity is the study's run configuration and its cycle files: scenarios added later
    (another ambient, cycle or duration) have their own slots and extend the study, but a
    changed configuration would silently recompute and replace stored scenarios.

    Parameters
    ----------
    kind : str
        The study command (``compare``, ``horizons``, ``weights``, ...).
    scenarios : sequence of Scenario
        The study's scenarios.
    opts : dict
        The command's options (``out``, ``config``, ``cycles_dir``, ``overwrite``, ...).

    Returns
    -------
    dict
        The ``run.json`` record.
    """
    from truckcool.simulation import load_run_config

    cycles = list(dict.fromkeys(s.cycle for s in scenarios))
    identity = {"config": config_dict(load_run_config(opts["config"])),
                "cycle_sha256": {c: cycle_digest(c, opts["cycles_dir"]) for c in cycles}}
    record = run_record(kind, identity, {**_options(), **opts})
    check_output_dir(opts["out"], record, marker="study.json", overwrite=opts["overwrite"])
    return record


@contextmanager
def study_provenance(out: Path, record: dict[str, Any]) -> Iterator[None]:
    """Write ``run.json`` before the study's runner starts; undo it if the runner never did.

    Written first, ``run.json`` describes the scenarios from their first record on, even after
    a SIGKILL, so the rerun resumes. The runner validates its options before it writes the
    manifest (``study.json``): an error before that (``--jobs 0``, an unreachable scheduler)
    restores the folder as it was, so a refused option leaves nothing behind.

    Parameters
    ----------
    out : pathlib.Path
        The study folder.
    record : dict
        The ``run.json`` record (:func:`prepare_study`).

    Yields
    ------
    None
        While the study runs.
    """
    out = Path(out)
    path, manifest = out / RUN_JSON, out / "study.json"
    existed = out.exists()
    old = path.read_bytes() if path.exists() else None

    def stamp() -> int | None:
        return manifest.stat().st_mtime_ns if manifest.exists() else None

    before = stamp()
    write_run_json(out, record)
    try:
        yield
    except BaseException:
        if stamp() == before:  # the runner never started on the folder
            if old is not None:
                write_bytes(path, old)
            else:
                path.unlink(missing_ok=True)
                if not existed and not any(out.iterdir()):
                    out.rmdir()
        raise


def identify_identity(*, data: Path | None, synthetic: bool, seed: int, hours: float,
                      noise_free: bool, mapping: dict[str, str], split_min: float | None,
                      fit_settings) -> dict[str, Any]:
    """Everything an ``identify`` result depends on: the data (or the virtual bench), the
    column mapping, the split and the fit settings.

    Parameters
    ----------
    data : pathlib.Path or None
        The campaign file (None with ``synthetic``).
    synthetic : bool
        The virtual bench instead of a file.
    seed : int
        Seed of the virtual bench.
    hours : float
        Length of the virtual campaign, h.
    noise_free : bool
        Virtual bench with perfect sensors.
    mapping : dict
        Column mapping ``{source: canonical}``.
    split_min : float or None
        End of the identification window, min.
    fit_settings : FitSettings
        The fit's options.

    Returns
    -------
    dict
        The identity (JSON-ready).
    """
    return {"data_sha256": file_sha256(data) if data and Path(data).is_file() else None,
            "synthetic": ({"seed": seed, "hours": hours, "noise_free": noise_free}
                          if synthetic else None),
            "mapping": mapping, "split_min": split_min, "fit": asdict(fit_settings)}


def prepare_identify(out: Path, identity: dict[str, Any], overwrite: bool) -> dict[str, Any]:
    """The ``run.json`` record of an ``identify`` run; refuse a clash in ``out``.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.
    identity : dict
        :func:`identify_identity`.
    overwrite : bool
        Replace results made with another identity.

    Returns
    -------
    dict
        The ``run.json`` record.
    """
    record = run_record("identify", identity, _options())
    check_output_dir(out, record, marker="parameters.json", overwrite=overwrite)
    return record


def write_html(out: Path, enabled: bool) -> Path | None:
    """Write ``out/report.html`` (:func:`truckcool.report.html.build_html_report`) if enabled.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.
    enabled : bool
        False for ``--no-html``.

    Returns
    -------
    pathlib.Path or None
        The report, or None when disabled.
    """
    if not enabled:
        return None
    from truckcool.report.html import build_html_report

    return build_html_report(out)
